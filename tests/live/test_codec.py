"""imucal's MAVLink codec both ways against pymavlink, for every message the session reads or
sends, in MAVLink 1 and 2."""
import json
import struct
import subprocess

import pytest
from pymavlink.dialects.v10 import common as mav1
from pymavlink.dialects.v20 import common as mav2

from conftest import CODEC


def vehicle_messages(m):
    """What a vehicle sends that imucal reads, with awkward values (negatives, extremes,
    a 16-character parameter name, a bytewise INT32 that is a denormal float)."""
    bytewise = struct.unpack("<f", struct.pack("<i", 2818058))[0]
    out = [
        m.heartbeat_encode(2, 12, 0x81, 65536 + 7, 4),
        m.param_value_encode(b"CAL_ACC0_XOFF", -0.0625, 9, 812, 17),
        m.param_value_encode(b"CAL_ACC0_ID", bytewise, 6, 812, 18),
        m.param_value_encode(b"ABCDEFGHIJKLMNOP", 1.5, 9, 812, 65535),
        m.scaled_imu_encode(4000000000, -32768, 32767, -1, 0, 1, -2, 481, -12, 399),
        m.raw_imu_encode(2 ** 40 + 5, 1, -2, 3, -4, 5, -6, 7, -8, 9),
        m.highres_imu_encode(123456789, 0.5, -9.81, 1e-3, 0.01, -0.02, 0.03, 0.21, -0.05, 0.42, 1013.25, 0, 480, 21.5, 0x1FF),
        m.gps_raw_int_encode(1700000000000000, 3, 473977420, 85455940, 488000, 80, 120, 0, 0, 12),
        m.command_ack_encode(511, 3),
        m.autopilot_version_encode(8192 | 16, (1 << 24) | (15 << 16) | (2 << 8) | 255, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x32, 7),
        m.statustext_encode(4, b"[cal] orientation detected: down"),
    ]
    return out


@pytest.mark.parametrize("dialect", [mav1, mav2], ids=["v1", "v2"])
def test_frames_pymavlink_writes_decode_here(dialect):
    mav = dialect.MAVLink(None, srcSystem=1, srcComponent=1)
    msgs = vehicle_messages(mav)
    blob = b""
    for k, msg in enumerate(msgs):
        blob += msg.pack(mav)
        mav.seq = (mav.seq + 1) % 256
    p = subprocess.run([CODEC, "decode"], input=blob, capture_output=True)
    assert p.returncode == 0
    stats = json.loads(p.stderr.decode().splitlines()[-1])
    assert stats["bad_crc"] == 0 and stats["frames"] == len(msgs)
    got = [json.loads(l) for l in p.stdout.decode().splitlines()]
    assert len(got) == len(msgs)
    for k, (g, msg) in enumerate(zip(got, msgs)):
        assert g["msgid"] == msg.get_msgId() and g["seq"] == k and g["sysid"] == 1 and g["compid"] == 1
        assert g["version"] == (1 if dialect is mav1 else 2)
        f = g["fields"]
        t = msg.get_type()
        if t == "HEARTBEAT":
            assert (f["type"], f["autopilot"], f["custom_mode"], f["system_status"]) == (msg.type, msg.autopilot, msg.custom_mode, msg.system_status)
        elif t == "PARAM_VALUE":
            pid = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
            assert f["param_id"] == pid
            assert f["bits"] == struct.unpack("<I", struct.pack("<f", msg.param_value))[0]
            assert (f["param_type"], f["param_count"], f["param_index"]) == (msg.param_type, msg.param_count, msg.param_index)
        elif t == "SCALED_IMU":
            assert f["time_boot_ms"] == msg.time_boot_ms
            assert f["v"] == [msg.xacc, msg.yacc, msg.zacc, msg.xgyro, msg.ygyro, msg.zgyro, msg.xmag, msg.ymag, msg.zmag]
        elif t == "RAW_IMU":
            assert f["time_usec"] == msg.time_usec
            assert f["v"] == [msg.xacc, msg.yacc, msg.zacc, msg.xgyro, msg.ygyro, msg.zgyro, msg.xmag, msg.ymag, msg.zmag]
        elif t == "HIGHRES_IMU":
            want = [msg.xacc, msg.yacc, msg.zacc, msg.xgyro, msg.ygyro, msg.zgyro, msg.xmag, msg.ymag, msg.zmag,
                    msg.abs_pressure, msg.diff_pressure, msg.pressure_alt, msg.temperature]
            assert f["f"] == [struct.unpack("<f", struct.pack("<f", w))[0] for w in want]
            assert f["fields_updated"] == msg.fields_updated and f["time_usec"] == msg.time_usec
        elif t == "GPS_RAW_INT":
            assert (f["lat"], f["lon"], f["alt"], f["fix_type"], f["satellites_visible"]) == (msg.lat, msg.lon, msg.alt, msg.fix_type, msg.satellites_visible)
        elif t == "COMMAND_ACK":
            assert (f["command"], f["result"]) == (msg.command, msg.result)
        elif t == "AUTOPILOT_VERSION":
            assert (f["capabilities"], f["flight_sw_version"]) == (msg.capabilities, msg.flight_sw_version)
        elif t == "STATUSTEXT":
            text = msg.text if isinstance(msg.text, str) else msg.text.decode()
            assert f["text"] == text.rstrip("\x00") and f["severity"] == msg.severity
        else:
            raise AssertionError(t)


def test_frames_written_here_decode_in_pymavlink():
    p = subprocess.run([CODEC, "encode"], capture_output=True)
    assert p.returncode == 0
    expect = [json.loads(l) for l in p.stderr.decode().splitlines()]
    mav = mav2.MAVLink(None)  # a v2 dialect parses v1 and v2 frames
    msgs = mav.parse_buffer(p.stdout) or []
    assert len(msgs) == len(expect) == 22
    assert mav.total_receive_errors == 0
    for msg, e in zip(msgs, expect):
        assert msg.get_type() != "BAD_DATA", msg
        assert msg.get_msgId() == e["msgid"]
        assert msg.get_srcSystem() == 255 and msg.get_srcComponent() == 190
        assert msg.get_msgbuf()[0] == (0xFD if e["version"] == 2 else 0xFE)
        for k, v in e.items():
            if k in ("msgid", "version"):
                continue
            if k == "int_bits":
                assert struct.unpack("<i", struct.pack("<f", msg.param_value))[0] == v
                continue
            got = getattr(msg, k)
            if isinstance(got, bytes):
                got = got.decode()
            assert got == pytest.approx(v) if isinstance(v, float) else got == v, (msg.get_type(), k, got, v)
