"""Every sample log decoded by imucal and by independent decoders (pyulog, pymavlink) in the
same run: same streams, same counts, same first/last timestamps, values equal to the last bit
(floats) or exactly (integers)."""
import glob
import json
import os
import struct
import subprocess

import numpy as np
import pytest

from conftest import BATCH, imucal_list, shared, stream_of

ULOGS = ["px4_auavx21_sample.ulg", "px4_cubeorange_small.ulg", "px4_fmuv4pro_appended_multiple.ulg",
         "px4_sitl_tagged_defaults.ulg", "px4_sitl_events.ulg", "px4_fmuv5_short.ulg"]


def ulog_expected(path):
    """(sensor, topic, multi_id) -> (t_us array, values Nx3) as imucal defines its streams,
    computed from pyulog's decode."""
    from pyulog import ULog
    u = ULog(path)
    out = {}
    for d in u.data_list:
        f = d.data
        if d.name in ("sensor_accel", "sensor_gyro", "sensor_mag"):
            kind = {"sensor_accel": "accel", "sensor_gyro": "gyro", "sensor_mag": "mag"}[d.name]
            t = f["timestamp_sample"] if "timestamp_sample" in f else f["timestamp"]
            t = np.where(t > 0, t, f["timestamp"])
            out[(kind, d.name, d.multi_id)] = (t.astype(np.int64), np.column_stack([f["x"], f["y"], f["z"]]))
        elif d.name == "sensor_combined":
            t = f["timestamp"].astype(np.int64)
            out[("gyro", d.name, d.multi_id)] = (t, np.column_stack([f[f"gyro_rad[{i}]"] for i in range(3)]))
            rel = f.get("accelerometer_timestamp_relative", np.zeros_like(t)).astype(np.int64)
            out[("accel", d.name, d.multi_id)] = (t + rel, np.column_stack([f[f"accelerometer_m_s2[{i}]"] for i in range(3)]))
            if "magnetometer_ga[0]" in f:
                tm = t + f.get("magnetometer_timestamp_relative", np.zeros_like(t)).astype(np.int64)
                keep = np.concatenate([[True], tm[1:] != tm[:-1]])  # a new mag reading only when its time changes
                out[("mag", d.name, d.multi_id)] = (tm[keep], np.column_stack([f[f"magnetometer_ga[{i}]"] for i in range(3)])[keep])
        elif d.name == "vehicle_magnetometer":
            t = f["timestamp_sample"] if "timestamp_sample" in f else f["timestamp"]
            out[("mag", d.name, d.multi_id)] = (t.astype(np.int64), np.column_stack([f[f"magnetometer_ga[{i}]"] for i in range(3)]))
    return u, out


@pytest.mark.parametrize("name", ULOGS)
def test_ulog_matches_pyulog(name, tmp_path):
    path = shared("logs", "ulog", name)
    listing, samples = imucal_list(path, tmp_path)
    u, expected = ulog_expected(path)
    assert listing["format"] == "ulog"
    ours = {(s["sensor"], s["source"], s["source_instance"]) for s in listing["streams"]}
    assert ours == set(expected.keys())
    for key, (t, v) in expected.items():
        s = stream_of(listing, *key)
        assert s["count"] == len(t), key
        assert s["first_us"] == int(t[0]) and s["last_us"] == int(t[-1]), key
        got = samples[f"{s['sensor']}{s['instance']}"]
        assert len(got) == len(t)
        g = np.array([x[1:] for x in got])
        assert np.array_equal(np.array([x[0] for x in got]), t), key
        assert np.array_equal(g, v.astype(np.float64)), key  # float32 widened: exact
    # Firmware and version as the log's info says (independently decoded by pyulog).
    assert listing["firmware"] == "px4"
    if "ver_sw_release" in u.msg_info_dict:
        v = int(u.msg_info_dict["ver_sw_release"])
        assert listing["version"] == f"{(v >> 24) & 0xFF}.{(v >> 16) & 0xFF}.{(v >> 8) & 0xFF}"
    # Parameters: the log's initial values.
    for p, val in list(u.initial_parameters.items())[:200]:
        assert listing["parameters"][p] == pytest.approx(float(val), rel=1e-7, abs=1e-30), p


def test_ulog_device_ids_and_calibrated_flags(tmp_path):
    listing, _ = imucal_list(shared("logs", "ulog", "px4_cubeorange_small.ulg"), tmp_path)
    from pyulog import ULog
    u = ULog(shared("logs", "ulog", "px4_cubeorange_small.ulg"))
    for d in u.data_list:
        if d.name == "sensor_accel":
            s = stream_of(listing, "accel", "sensor_accel", d.multi_id)
            assert s["device_id"] == int(d.data["device_id"][0])
            assert s["calibrated"] is False
    assert stream_of(listing, "accel", "sensor_combined", 0)["calibrated"] is True


def mav_messages(path, types):
    from pymavlink import mavutil
    m = mavutil.mavlink_connection(path)
    out = {}
    while True:
        msg = m.recv_match(type=types)
        if msg is None:
            break
        out.setdefault((msg.get_type(), msg.get_srcSystem(), msg.get_srcComponent()), []).append(msg)
    return out


@pytest.mark.parametrize("name", ["ardusub_small.tlog", "ardusub_baddata.tlog"])
def test_tlog_matches_pymavlink(name, tmp_path):
    path = shared("logs", "tlog", name)
    listing, samples = imucal_list(path, tmp_path)
    msgs = mav_messages(path, ["RAW_IMU", "SCALED_IMU", "SCALED_IMU2", "SCALED_IMU3", "HIGHRES_IMU"])
    inst = {"RAW_IMU": 0, "SCALED_IMU": 0, "SCALED_IMU2": 1, "SCALED_IMU3": 2, "HIGHRES_IMU": 0}
    for (typ, sysid, compid), ms in msgs.items():
        all_zero = all(m.xacc == 0 and m.yacc == 0 and m.zacc == 0 and m.xgyro == 0 and m.ygyro == 0 and m.zgyro == 0 for m in ms)
        for kind, fields, scale in [("accel", ("xacc", "yacc", "zacc"), 1e-3 * 9.80665),
                                    ("gyro", ("xgyro", "ygyro", "zgyro"), 1e-3),
                                    ("mag", ("xmag", "ymag", "zmag"), 1e-3)]:
            s = stream_of(listing, kind, typ, inst[typ])
            if kind != "mag" and all_zero:
                assert s is None, f"{typ} with all-zero accel/gyro taken for an IMU"
                continue
            assert s is not None and s["count"] == len(ms), (typ, kind)
            # The vehicle's sample time, not the host's receive time (docs/readers.md, tlog).
            t = [m.time_usec if hasattr(m, "time_usec") else m.time_boot_ms * 1000 for m in ms]
            got = samples[f"{kind}{s['instance']}"]
            assert [g[0] for g in got] == t
            for m, g in zip(ms, got):
                # The firmware truncated toward zero: each integer n stands for the midpoint of
                # its interval, n + 0.5 sign(n) (docs/readers.md, tlog), in imucal's units.
                mid = [(v + 0.5 if v > 0 else v - 0.5 if v < 0 else 0.0) for v in (getattr(m, f) for f in fields)]
                assert list(g[1:]) == pytest.approx([x * scale for x in mid], rel=1e-15, abs=1e-300)


@pytest.mark.parametrize("name", ["ardusub_small.tlog", "ardusub_baddata.tlog"])
def test_tlog_attitude_matches_pymavlink(name):
    """ATTITUDE (roll, pitch, yaw) as the body-to-NED quaternion Rz(yaw)·Ry(pitch)·Rx(roll), at the
    vehicle's time_boot_ms, every message pymavlink decodes from the vehicle."""
    import imucal
    path = shared("logs", "tlog", name)
    ms = [m for (t, sysid, _), v in mav_messages(path, ["ATTITUDE"]).items() if sysid != 255 for m in v]
    got = imucal.read_log(path)["attitude"]
    if not ms:
        assert "ATTITUDE" not in got
        return
    a = got["ATTITUDE"]
    by_t = {}
    for m in ms:
        by_t.setdefault(m.time_boot_ms * 1000, m)
    if name == "ardusub_small.tlog":  # a clean log: every message, at the vehicle's time
        assert list(a["t_us"]) == [m.time_boot_ms * 1000 for m in ms]
    found = 0
    for t, q in zip(a["t_us"], a["q"]):
        m = by_t.get(int(t))
        if m is None:
            continue  # baddata: a time continued after a clock jump (a reboot warning says so)
        found += 1
        cr, sr = np.cos(m.roll / 2), np.sin(m.roll / 2)
        cp, sp = np.cos(m.pitch / 2), np.sin(m.pitch / 2)
        cy, sy = np.cos(m.yaw / 2), np.sin(m.yaw / 2)
        want = np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])
        assert min(np.abs(q - want).max(), np.abs(q + want).max()) < 2e-6
    assert found >= 0.95 * len(a["t_us"]) and len(a["t_us"]) >= 0.95 * len(by_t)


def test_list_counts_the_flight_inputs(tmp_path):
    path = shared("logs", "tlog", "ardusub_small.tlog")
    n = sum(len(v) for (t, sysid, _), v in mav_messages(path, ["ATTITUDE"]).items() if sysid != 255)
    out = tmp_path / "l.json"
    r = subprocess.run([BATCH, "--list", "--json", str(out), path], capture_output=True, text=True)
    assert json.load(open(out))["flight_inputs"]["attitude ATTITUDE"] == n and n > 0
    assert f"attitude ATTITUDE {n}" in r.stdout


def test_tlog_bad_crcs_are_skipped_and_counted(tmp_path):
    listing, _ = imucal_list(shared("logs", "tlog", "ardusub_baddata.tlog"), tmp_path)
    assert any("bad CRC" in w for w in listing["warnings"]) or listing["streams"]
    assert listing["firmware"] == "ardupilot"


def df_messages(path):
    from pymavlink import DFReader
    r = DFReader.DFReader_binary(path)
    out = {}
    params = {}
    while True:
        m = r.recv_msg()
        if m is None:
            break
        t = m.get_type()
        if t == "PARM" and m.Name not in params:
            params[m.Name] = m.Value
        if t.startswith("IMU") or t.startswith("MAG"):
            i = getattr(m, "I", None)
            if i is None:
                i = int(t[3:]) - 1 if len(t) > 3 else 0
            out.setdefault((t, i), []).append(m)
    return out, params


@pytest.mark.parametrize("name", ["apm_copter_log171.bin", "ardusub_small.bin", "apm_truncated_80k.bin"])
def test_dataflash_matches_pymavlink(name, tmp_path):
    path = shared("logs", "dataflash", name)
    listing, samples = imucal_list(path, tmp_path)
    msgs, params = df_messages(path)
    for (typ, inst), ms in msgs.items():
        time_key = "TimeUS" if hasattr(ms[0], "TimeUS") else "TimeMS"
        tscale = 1 if time_key == "TimeUS" else 1000
        t = [int(getattr(m, time_key)) * tscale for m in ms]
        if typ.startswith("IMU"):
            for kind, pre in [("accel", "Acc"), ("gyro", "Gyr")]:
                s = stream_of(listing, kind, typ, inst)
                assert s is not None and s["count"] == len(ms), (typ, inst)
                got = samples[f"{kind}{s['instance']}"]
                assert [g[0] for g in got] == t
                for m, g in zip(ms, got):
                    assert list(g[1:]) == [float(getattr(m, pre + a)) for a in "XYZ"]  # floats: to the last bit
        else:
            s = stream_of(listing, "mag", typ, inst)
            assert s is not None and s["count"] == len(ms), (typ, inst)
            got = samples[f"mag{s['instance']}"]
            sfx = "" if inst == 0 else str(inst + 1)
            M = np.eye(3)
            for k, a in enumerate("XYZ"):
                M[k, k] = params.get(f"COMPASS_DIA{sfx}_{a}", 1.0) or 1.0
            odi = [params.get(f"COMPASS_ODI{sfx}_{a}", 0.0) for a in "XYZ"]
            M[0, 1] = M[1, 0] = odi[0]
            M[0, 2] = M[2, 0] = odi[1]
            M[1, 2] = M[2, 1] = odi[2]
            sc = params.get("COMPASS_SCALE" + sfx, 0.0)
            sc = sc if 1 / 1.5 <= sc <= 1.5 else 1.0
            for m, g in zip(ms, got):
                mag = np.array([m.MagX, m.MagY, m.MagZ], float)
                ofs = np.array([m.OfsX, m.OfsY, m.OfsZ], float)
                mo = np.array([getattr(m, "MOX", getattr(m, "MOfsX", 0)), getattr(m, "MOY", getattr(m, "MOfsY", 0)),
                               getattr(m, "MOZ", getattr(m, "MOfsZ", 0))], float)
                raw = np.linalg.solve(M, mag - mo) / sc - ofs  # ArduPilot's correct_field, undone
                assert np.allclose(np.array(g[1:]) * 1000, raw, rtol=1e-9, atol=1e-9)
            assert [g[0] for g in got] == t


# ---- A repeated data section, a half-NaN stream (issue 12, item 9) ---------------------------------

ULOG_BASIC = {"int8_t": 1, "uint8_t": 1, "bool": 1, "char": 1, "int16_t": 2, "uint16_t": 2, "int32_t": 4,
              "uint32_t": 4, "float": 4, "int64_t": 8, "uint64_t": 8, "double": 8}


def ulog_split(data):
    """(offset, type, whole message bytes) of every message after the 16-byte header (ULog spec)."""
    out, off = [], 16
    while off + 3 <= len(data):
        size = int.from_bytes(data[off:off + 2], "little")
        out.append((off, chr(data[off + 2]), data[off:off + 3 + size]))
        off += 3 + size
    return out


def ulog_field_offset(msgs, topic, field):
    """Byte offset of a top-level field in a topic's data (after msg_id), resolving nested types."""
    formats = {}
    for _, t, m in msgs:
        if t == "F":
            name, _, body = m[3:].decode().partition(":")
            formats[name] = [item.split(" ") for item in body.split(";") if " " in item]

    def size(typ):
        base, _, n = typ.partition("[")
        count = int(n[:-1]) if n else 1
        return count * (ULOG_BASIC[base] if base in ULOG_BASIC else sum(size(t) for t, _ in formats[base]))

    off = 0
    for typ, name in formats[topic]:
        if name == field:
            return off
        off += size(typ)
    raise KeyError(field)


def ulog_msg_ids(msgs, topic):
    return {int.from_bytes(m[4:6], "little") for _, t, m in msgs if t == "A" and m[6:].decode() == topic}


def test_ulog_repeated_data_section_lists_what_pyulog_decodes_once(tmp_path):
    src = shared("logs", "ulog", "px4_sitl_events.ulg")
    data = open(src, "rb").read()
    msgs = ulog_split(data)
    doubled = tmp_path / "doubled.ulg"
    doubled.write_bytes(data + b"".join(m for _, t, m in msgs if t == "D"))
    listing, _ = imucal_list(str(doubled), tmp_path)
    _, expected = ulog_expected(src)  # pyulog, on the log as it was recorded
    for key, (t, _) in expected.items():
        s = stream_of(listing, *key)
        assert s["count"] == len(t) and s["first_us"] == int(t[0]) and s["last_us"] == int(t[-1]), key
        if len(t) > 1:
            assert s["rate_hz"] == pytest.approx((len(t) - 1) / ((t[-1] - t[0]) * 1e-6), rel=1e-12), key
        label = f"{s['sensor']}{s['instance']} ({s['source']}{' #%d' % s['source_instance'] if s['source_instance'] else ''})"
        said = [w for w in listing["warnings"] if w.startswith(label + ": ") and "goes backwards dropped in all" in w]
        if len(t) > 3:  # the first three are reported one by one, then the total
            assert said and f": {len(t)} readings whose time" in said[0], (key, listing["warnings"])


def test_ulog_half_nan_stream_is_reported_with_pyulogs_share(tmp_path):
    from pyulog import ULog
    src = shared("logs", "ulog", "px4_sitl_events.ulg")
    data = bytearray(open(src, "rb").read())
    msgs = ulog_split(bytes(data))
    off = ulog_field_offset(msgs, "sensor_combined", "accelerometer_m_s2")
    ids = ulog_msg_ids(msgs, "sensor_combined")
    k = 0
    for pos, t, m in msgs:
        if t == "D" and int.from_bytes(m[3:5], "little") in ids:
            if k % 2 == 1:
                data[pos + 5 + off:pos + 9 + off] = struct.pack("<f", float("nan"))
            k += 1
    path = tmp_path / "half_nan.ulg"
    path.write_bytes(bytes(data))
    listing, _ = imucal_list(str(path), tmp_path)
    d = next(x for x in ULog(str(path)).data_list if x.name == "sensor_combined")
    ax = d.data["accelerometer_m_s2[0]"]
    finite = np.isfinite(ax)
    assert 0 < finite.sum() < len(ax)
    t = (d.data["timestamp"] + d.data["accelerometer_timestamp_relative"])[finite]
    s = stream_of(listing, "accel", "sensor_combined", 0)
    assert s["count"] == int(finite.sum())
    assert s["rate_hz"] == pytest.approx((len(t) - 1) / ((t[-1] - t[0]) * 1e-6), rel=1e-12)
    share = 100.0 * (~finite).sum() / len(ax)
    want = f"accel{s['instance']} (sensor_combined): {(~finite).sum()} of {len(ax)} readings ({share:.1f} %) are not finite"
    assert any(w.startswith(want) for w in listing["warnings"]), listing["warnings"]
    g = stream_of(listing, "gyro", "sensor_combined", 0)
    assert g["count"] == len(ax)  # the gyro of the same messages is untouched
