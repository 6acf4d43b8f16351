"""Real logs with calibration motion appended: imucal-sim's poses and tumble written after the
log's own data, in the log's own message formats (ULog 'D' messages packed from the formats
pyulog reads, tlog frames encoded by pymavlink). The log's parameters and device ids stay as
recorded, so exports can be checked against what pyulog and pymavlink read from the file."""
import os
import struct
import subprocess

import numpy as np

SIM = os.environ.get("IMUCAL_SIM", os.path.join(os.path.dirname(__file__), "..", "..", "build", "tools", "imucal-sim", "imucal-sim"))
G = 9.80665

_PACK = {"int8_t": "b", "uint8_t": "B", "bool": "?", "char": "c", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
         "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d"}


def sim_recording(tmp_path, seed=3, rate=100):
    """imucal-sim's CSV (poses, then a tumble): t_s, accel m/s^2, gyro rad/s, mag gauss."""
    out = tmp_path / f"sim{seed}.csv"
    subprocess.run([SIM, "-o", str(out), "--seed", str(seed), "--rate", str(rate), "--tumble", "40"], check=True,
                   capture_output=True)
    d = np.loadtxt(out, delimiter=",", skiprows=1)
    return d[:, 0], d[:, 1:4], d[:, 4:7], d[:, 7:10]


def _ulog_payload(fields, values):
    out = b""
    for typ, n, name in fields:
        v = values.get(name, 0)
        if n == 0:
            out += struct.pack("<" + _PACK[typ], v)
        else:
            out += struct.pack("<" + _PACK[typ] * n, *([0] * n))
    return out


def append_ulog(src, dst, rec, accel_multi=0, mag_multi=0):
    """`src` with the recording appended to sensor_accel/sensor_gyro/sensor_mag of the given
    multi ids, each with the device id that stream carries in the log."""
    from pyulog import ULog
    u = ULog(str(src))
    streams = {(d.name, d.multi_id): d for d in u.data_list}
    t0 = u.last_timestamp + 1_000_000
    t, acc, gyr, mag = rec
    topics = [("sensor_accel", accel_multi, acc), ("sensor_gyro", accel_multi, gyr), ("sensor_mag", mag_multi, mag)]
    body = b""
    for i in range(len(t)):
        ts = int(t0 + t[i] * 1e6)
        for name, multi, v in topics:
            d = streams[(name, multi)]
            dev = int(d.data["device_id"][0])
            payload = struct.pack("<H", d.msg_id) + _ulog_payload(
                u.message_formats[name].fields,
                {"timestamp": ts, "timestamp_sample": ts, "device_id": dev, "x": v[i, 0], "y": v[i, 1], "z": v[i, 2]})
            body += struct.pack("<HB", len(payload), ord("D")) + payload
    with open(src, "rb") as f:
        data = f.read()
    with open(dst, "wb") as f:
        f.write(data + body)
    return u


def append_tlog(src, dst, rec):
    """`src` with the recording appended as RAW_IMU frames (mG, mrad/s, mgauss) of the system
    and component that sent the log's RAW_IMU, 8-byte big-endian µs timestamps before each."""
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import ardupilotmega as mav2
    m = mavutil.mavlink_connection(str(src))
    last_t, sys_id, comp_id = 0, 1, 1
    while True:
        x = m.recv_match()
        if x is None:
            break
        last_t = max(last_t, int(x._timestamp * 1e6))
        if x.get_type() == "RAW_IMU":
            sys_id, comp_id = x.get_srcSystem(), x.get_srcComponent()
    enc = mav2.MAVLink(None, srcSystem=sys_id, srcComponent=comp_id)
    t, acc, gyr, mag = rec
    t0 = last_t + 1_000_000
    body = b""
    i16 = lambda v: int(np.clip(np.round(v), -32768, 32767))
    for i in range(len(t)):
        ts = int(t0 + t[i] * 1e6)
        a, g, mg = acc[i] / G * 1000, gyr[i] * 1000, mag[i] * 1000
        msg = enc.raw_imu_encode(ts, *(i16(v) for v in a), *(i16(v) for v in g), *(i16(v) for v in mg), 0, 0)
        body += struct.pack(">Q", ts) + msg.pack(enc)
    with open(src, "rb") as f:
        data = f.read()
    with open(dst, "wb") as f:
        f.write(data + body)
