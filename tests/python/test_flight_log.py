"""The flight calibration of the compass on a real ArduPilot flight (Copter 3.3, Canberra 2015),
checked independently: pymavlink reads MAG/MAG2/MAG3, ATT and CURR, pygeomag gives the WMM2015
vector; each compass calibrated from the flight agrees better with the WMM vector turned into the
body frame by the log's attitude than the log's own calibration does (in-sample: the same flight)."""
import json
import math
import subprocess

import numpy as np
import pytest

from conftest import BATCH, shared

mavutil = pytest.importorskip("pymavlink.mavutil")
pygeomag = pytest.importorskip("pygeomag")


def rot(roll, pitch, yaw):  # body to NED, ZYX Euler angles in degrees
    r, p, y = map(math.radians, (roll, pitch, yaw))
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy],
                     [cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy],
                     [-sp, sr * cp, cr * cp]])


def read_log(path):
    m = mavutil.mavlink_connection(path)
    att, cur, gps, mags = [], [], [], {"MAG": [], "MAG2": [], "MAG3": []}
    while True:
        x = m.recv_match(type=["ATT", "CURR", "MAG", "MAG2", "MAG3", "GPS"])
        if x is None:
            return np.array(att), np.array(cur), np.array(gps), mags
        t = x.get_type()
        if t == "ATT":
            att.append((x.TimeMS * 1e-3, x.Roll, x.Pitch, x.Yaw))
        elif t == "CURR":
            cur.append((x.TimeMS * 1e-3, x.Curr * 0.01))  # centiamperes in Copter 3.3
        elif t == "GPS" and x.Status >= 3:
            gps.append((x.Lat, x.Lng, x.Alt))
        elif t in mags:
            mags[t].append((x.TimeMS * 1e-3, np.array([x.MagX, x.MagY, x.MagZ], float), np.array([x.OfsX, x.OfsY, x.OfsZ], float)))


def test_flight_calibration_beats_the_logs_own(tmp_path):
    path = shared("logs", "dataflash", "apm_copter_log171.bin")
    out = tmp_path / "r.json"
    subprocess.run([BATCH, "--sensors", "mag", "--json", str(out), path], check=True, capture_output=True)
    res = json.load(open(out))
    att, cur, gps, mags = read_log(path)
    lat, lon, alt = np.median(gps, axis=0)
    g = pygeomag.GeoMag(coefficients_file="wmm/WMM_2015v2.COF").calculate(glat=lat, glon=lon, alt=alt / 1000, time=2015.89)
    B = np.array([g.x, g.y, g.z]) * 1e-5

    def expected(t):  # the attitude interpolated, None while turning faster than 1 rad/s
        i = np.searchsorted(att[:, 0], t)
        if i == 0 or i >= len(att):
            return None
        a, b = att[i - 1], att[i]
        dt = b[0] - a[0]
        if dt <= 0 or abs(b[3] - a[3]) > 180 or max(abs(b[1:] - a[1:])) / dt > 57:
            return None
        v = a + (t - a[0]) / dt * (b - a)
        return rot(v[1], v[2], v[3]).T @ B

    for msg, inst in [("MAG", 0), ("MAG2", 1), ("MAG3", 2)]:
        cal = next(c for c in res["calibrations"] if c["sensor"] == "mag" and c["instance"] == inst)
        assert cal["method"] == "flight" and "only part of the sphere" in cal["method_reason"]
        M, b, lag = np.array(cal["M"]), np.array(cal["b"]), cal["lag_s"]
        k = np.array(cal["interference"]["per_unit"])
        e_log, e_new = [], []
        for t, mg, ofs in mags[msg]:
            e0, e1 = expected(t), expected(t - lag)
            if e0 is None or e1 is None:
                continue
            e_log.append(np.linalg.norm(mg / 1000 - e0))
            raw = (mg - ofs) / 1000  # no COMPASS_DIA/ODI and no motor offsets in this log
            e_new.append(np.linalg.norm(M @ (raw + b) + k * np.interp(t - lag, cur[:, 0], cur[:, 1]) - e1))
        rms_log, rms_new = (1000 * math.sqrt(np.mean(np.square(e))) for e in (e_log, e_new))
        print(f"{msg}: |field - WMM in body| RMS {rms_log:.1f} mG (log's calibration) -> {rms_new:.1f} mG (flight), {len(e_new)} samples")
        assert rms_new < rms_log


def test_exports_carry_the_logs_compass_device_ids(tmp_path):
    # COMPASS_DEV_ID* as the log's PARM messages give them (pymavlink), one per compass slot.
    path = shared("logs", "dataflash", "apm_copter_log171.bin")
    subprocess.run([BATCH, "-q", "--sensors", "mag", "--export", "ardupilot", "--out", str(tmp_path), path], check=True,
                   capture_output=True)
    m = mavutil.mavlink_connection(path)
    want = {}
    while True:
        x = m.recv_match(type=["PARM"])
        if x is None:
            break
        if x.Name.startswith("COMPASS_DEV_ID") and x.Value > 0:
            want[x.Name] = int(x.Value)
    assert len(want) == 3, want
    got = {}
    for line in open(tmp_path / "apm_copter_log171.param"):
        if line.startswith("COMPASS_DEV_ID"):
            k, v = line.strip().split(",")
            got[k] = int(float(v))
    assert got == want
