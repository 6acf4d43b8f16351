"""A simulated flight whose compass interference follows the throttle (no current logged), as
ArduPilot and PX4 log it, calibrated and exported by imucal, then checked independently: pymavlink
and pyulog read the logs (raw field, the EKF's attitude, the throttle), and the exported parameters
go through each firmware's own correction with its motor/power compensation (from the parameter
references: ArduPilot m = M·(s·(raw + OFS)) + MOT·throttle in mGauss; PX4 m = S·(raw + p·c − off),
p the throttle). The corrected field matches the WMM vector turned into the body frame far better
than the raw one, and the exported MOT matches the simulator's truth within 3 sigma."""
import json
import math
import os
import subprocess

import numpy as np
import pytest

from conftest import BATCH

SIM = os.environ.get("IMUCAL_SIM", "")
mavutil = pytest.importorskip("pymavlink.mavutil")
pyulog = pytest.importorskip("pyulog")


def quat_to_dcm(w, x, y, z):  # body to NED
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def params_of(path):
    p = {}
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        c = line.replace(",", "\t").split("\t")
        name, value = (c[2], c[3]) if len(c) >= 5 else (c[0], c[1])
        p[name] = float(value)
    return p


def run_flight(tmp_path, name, seed):
    if not SIM:
        pytest.skip("IMUCAL_SIM is not set")
    log, truth = tmp_path / name, tmp_path / "truth.json"
    # A ULog flight logs vehicle_attitude only (imucal-sim refuses --flight-attitude for it).
    att = [] if name.endswith(".ulg") else ["--flight-attitude", "XKQ,ATT,AHR2"]
    subprocess.run([SIM, "--flight", "300", "--seed", str(seed), "--flight-interference", "throttle", *att,
                    "-o", str(log), "--truth", str(truth)], check=True, capture_output=True)
    out = tmp_path / "out"
    subprocess.run([BATCH, "--sensors", "mag", "--export", "px4,ardupilot", "--out", str(out), str(log)], check=True, capture_output=True)
    stem = name.rsplit(".", 1)[0]
    res = json.load(open(out / f"{stem}.json"))
    return log, json.load(open(truth)), res, out / stem


def field_ned(res):
    f = res["field"]
    return np.array([f["X_nT"], f["Y_nT"], f["Z_nT"]]) * 1e-5


def interp(ts, vs, t):
    return np.array([np.interp(t, ts, vs[:, k]) for k in range(vs.shape[1])]).T


def check(raw_g, corrected_g, att_q_at, t_s, B, truth, cal, what):
    e_raw, e_cor = [], []
    for t, r, c in zip(t_s, raw_g, corrected_g):
        q = att_q_at(t - cal["lag_s"])
        body = quat_to_dcm(*q).T @ B
        e_raw.append(np.linalg.norm(r - body))
        e_cor.append(np.linalg.norm(c - body))
    rms_raw, rms_cor = math.sqrt(np.mean(np.square(e_raw))), math.sqrt(np.mean(np.square(e_cor)))
    print(f"{what}: |field - WMM in body| RMS {1e3 * rms_raw:.1f} mG raw -> {1e3 * rms_cor:.1f} mG with the exported parameters")
    assert rms_cor < 0.05 * rms_raw
    assert rms_cor < 0.008  # noise 3 mG per axis, about 5 mG as a vector, and the attitude's noise
    return rms_cor


def test_ardupilot_export_corrects_the_dataflash_flight(tmp_path):
    log, truth, res, stem = run_flight(tmp_path, "thr.bin", 41)
    cal = res["calibrations"][0]
    assert cal["interference"]["source"] == "throttle" and cal["interference"]["unit"] == "gauss/throttle"
    assert cal["attitude_source"] == "XKQ"
    p = params_of(str(stem) + ".param")
    assert p["COMPASS_MOTCT"] == 1
    m = mavutil.mavlink_connection(str(log))
    mag, thr, q = [], [], []
    while True:
        x = m.recv_match(type=["MAG", "CTUN", "XKQ"])
        if x is None:
            break
        t = x.get_type()
        if t == "MAG":
            mag.append((x.TimeUS * 1e-6, x.MagX, x.MagY, x.MagZ))
        elif t == "CTUN":
            thr.append((x.TimeUS * 1e-6, x.ThO))
        elif x.C == 0:
            q.append((x.TimeUS * 1e-6, x.Q1, x.Q2, x.Q3, x.Q4))
    mag, thr, q = np.array(mag), np.array(thr), np.array(q)
    M = np.array([[p["COMPASS_DIA_X"], p["COMPASS_ODI_X"], p["COMPASS_ODI_Y"]],
                  [p["COMPASS_ODI_X"], p["COMPASS_DIA_Y"], p["COMPASS_ODI_Z"]],
                  [p["COMPASS_ODI_Y"], p["COMPASS_ODI_Z"], p["COMPASS_DIA_Z"]]])
    s = p["COMPASS_SCALE"] if 1 / 1.5 <= p["COMPASS_SCALE"] <= 1.5 else 1.0
    ofs = np.array([p["COMPASS_OFS_X"], p["COMPASS_OFS_Y"], p["COMPASS_OFS_Z"]])
    mot = np.array([p["COMPASS_MOT_X"], p["COMPASS_MOT_Y"], p["COMPASS_MOT_Z"]])
    raw_mg = mag[:, 1:4]  # the simulated board has no onboard calibration: MAG is raw
    u = np.interp(mag[:, 0], thr[:, 0], thr[:, 1])
    corrected_mg = (M @ (s * (raw_mg + ofs)).T).T + np.outer(u, mot)
    att = lambda t: interp(q[:, 0], q[:, 1:5], t)
    check(raw_mg * 1e-3, corrected_mg * 1e-3, att, mag[:, 0], field_ned(res), truth, cal, "ArduPilot")
    # The exported MOT against the truth (gauss per unit throttle x 1000), within 3 sigma.
    for a, axis in enumerate("xyz"):
        k = f"k_{axis}"
        assert cal["sigma"][k] > 0
        assert abs(mot[a] - 1e3 * truth["params"][k]) < 3 * 1e3 * cal["sigma"][k], axis


def test_px4_export_corrects_the_ulog_flight(tmp_path):
    log, truth, res, stem = run_flight(tmp_path, "thr.ulg", 42)
    cal = res["calibrations"][0]
    assert cal["interference"]["source"] == "throttle"
    assert cal["attitude_source"] == "vehicle_attitude"
    p = params_of(str(stem) + ".params")
    assert p["CAL_MAG_COMP_TYP"] == 1
    u = pyulog.ULog(str(log))
    d = {x.name: x.data for x in u.data_list}
    mag = d["sensor_mag"]
    t_mag = mag["timestamp"] * 1e-6
    raw = np.vstack([mag["x"], mag["y"], mag["z"]]).T
    mot = d["actuator_motors"]
    controls = np.vstack([mot[f"control[{i}]"] for i in range(12)]).T
    throttle = np.nanmean(controls, axis=1)  # the unused motors are NaN
    att = d["vehicle_attitude"]
    q = np.vstack([att["timestamp"] * 1e-6] + [att[f"q[{i}]"] for i in range(4)]).T
    pre = "CAL_MAG0_"
    S = np.array([[p[pre + "XSCALE"], p[pre + "XODIAG"], p[pre + "YODIAG"]],
                  [p[pre + "XODIAG"], p[pre + "YSCALE"], p[pre + "ZODIAG"]],
                  [p[pre + "YODIAG"], p[pre + "ZODIAG"], p[pre + "ZSCALE"]]])
    off = np.array([p[pre + "XOFF"], p[pre + "YOFF"], p[pre + "ZOFF"]])
    c = np.array([p[pre + "XCOMP"], p[pre + "YCOMP"], p[pre + "ZCOMP"]])
    power = np.interp(t_mag, mot["timestamp"] * 1e-6, throttle)
    corrected = (S @ (raw + np.outer(power, c) - off).T).T
    check(raw, corrected, lambda t: interp(q[:, 0], q[:, 1:5], t), t_mag, field_ned(res), truth, cal, "PX4")
