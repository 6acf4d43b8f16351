"""Thermal compensation checked outside imucal: simulated warm-ups (imucal-sim --warmup) read with
pyulog and pymavlink, the exported TC_*/INS_TCAL1_* parameters applied with the firmwares'
correction formulas written out here (PX4 TemperatureCompensation::calc_thermal_offsets_3D/_1D,
ArduPilot AP_InertialSensor_TCal::correct_sensor), and the result compared with the simulator's
truth and with numpy's own polynomial fit of the same data."""
import json
import subprocess

import numpy as np
import pytest

from conftest import BATCH
from log_append import SIM


def params_of(path):
    """QGroundControl .params (vehicle, component, name, value, type) or NAME,VALUE lines."""
    out = {}
    for line in open(path):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        f = line.split("\t") if "\t" in line else line.split(",")
        name, value = (f[2], f[3]) if len(f) == 5 else (f[0], f[1])
        out[name] = float(value)
    return out


def px4_offsets(p, pre, temp, n_axes=3, order=3):
    """PX4: offset = sum X_k (clamp(T) - TREF)^k per axis."""
    dt = np.clip(temp, p[pre + "TMIN"], p[pre + "TMAX"]) - p[pre + "TREF"]
    out = []
    for a in range(n_axes):
        suffix = f"_{a}" if n_axes == 3 else ""
        out.append(sum(p[f"{pre}X{k}{suffix}"] * dt ** k for k in range(order + 1)))
    return np.array(out)


def ap_correction(p, which, temp, cal_temp):
    """ArduPilot: v -= poly(T - tmid) - poly(cal_temp - tmid), poly without constant, x 1e-6."""
    tmin, tmax = p["INS_TCAL1_TMIN"], p["INS_TCAL1_TMAX"]
    tmid = 0.5 * (tmin + tmax)

    def poly(x):
        return np.array([(p[f"INS_TCAL1_{which}1_{ax}"] + (p[f"INS_TCAL1_{which}2_{ax}"] + p[f"INS_TCAL1_{which}3_{ax}"] * x) * x) * x * 1e-6
                         for ax in "XYZ"])

    t = np.clip(temp, tmin, tmax)
    c = np.atleast_1d(np.clip(cal_temp, tmin, tmax))
    return poly(np.atleast_1d(t) - tmid) - poly(c - tmid)


def truth_poly(c, tref, temp):
    c = np.asarray(c)
    return np.array([sum(c[a][k] * (temp - tref) ** k for k in range(c.shape[1])) for a in range(c.shape[0])])


def block_means(t_s, temp, v, block_s=5.0):
    """Means over blocks of block_s seconds: (temperature, value per axis)."""
    idx = np.floor((t_s - t_s[0]) / block_s).astype(int)
    n = idx.max() + 1
    count = np.bincount(idx, minlength=n)
    keep = count > 0.8 * np.median(count)
    tm = np.bincount(idx, temp, n)[keep] / count[keep]
    vm = np.column_stack([np.bincount(idx, v[:, a], n)[keep] / count[keep] for a in range(v.shape[1])])
    return tm, vm


def simulate(tmp_path, name, seed, *extra):
    log, truth = tmp_path / name, tmp_path / (name + ".truth.json")
    r = subprocess.run([SIM, "--warmup", "1200", "--rate", "50", "--seed", str(seed), "-o", str(log), "--truth", str(truth), *extra],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return log, json.load(open(truth))


def calibrate(tmp_path, log, firmware):
    out = tmp_path / (log.stem + ".json")
    r = subprocess.run([BATCH, "--json", str(out), "--export", firmware, "--out", str(tmp_path), str(log)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "a still warm-up" in r.stdout, r.stdout
    ext = ".params" if firmware == "px4" else ".param"
    return json.load(open(out)), params_of(tmp_path / (log.stem + ext))


@pytest.mark.parametrize("seed", [3, 8])
def test_px4_parameters_flatten_the_ulog_warmup(tmp_path, seed):
    from pyulog import ULog
    log, truth = simulate(tmp_path, f"w{seed}.ulg", seed)
    result, p = calibrate(tmp_path, log, "px4")
    u = ULog(str(log))
    topic = {d.name: d.data for d in u.data_list}
    for name, pre, key in (("sensor_gyro", "TC_G0_", "gyro_rps"), ("sensor_accel", "TC_A0_", "accel_mps2")):
        d = topic[name]
        t_s = d["timestamp"] * 1e-6
        temp = d["temperature"].astype(np.float64)
        raw = np.column_stack([d["x"], d["y"], d["z"]]).astype(np.float64)
        corrected = raw - px4_offsets(p, pre, temp).T   # what PX4 passes on
        tm, vm = block_means(t_s, temp, corrected)
        _, raw_m = block_means(t_s, temp, raw)
        noise = np.std(np.diff(vm, axis=0), axis=0) / np.sqrt(2)  # block-to-block scatter
        # numpy's cubic of the corrected data moves less than a few block scatters over the range,
        # where the raw data moved by many.
        for a in range(3):
            fit = np.polyval(np.polyfit(tm, vm[:, a], 3), tm)
            raw_fit = np.polyval(np.polyfit(tm, raw_m[:, a], 3), tm)
            assert np.ptp(fit) < 6 * noise[a], (name, a, np.ptp(fit), noise[a])
            assert np.ptp(raw_fit) > 10 * np.ptp(fit) or np.ptp(raw_fit) < 6 * noise[a], (name, a, np.ptp(raw_fit), np.ptp(fit))
        # Against the truth: the fitted offset's shape over the range.
        grid = np.linspace(p[pre + "TMIN"], p[pre + "TMAX"], 25)
        fitted = px4_offsets(p, pre, grid)
        want = truth_poly(truth[key], truth["tref_degc"], grid)
        if key == "gyro_rps":
            want = want + np.array(truth["earth_rate_rps"])[:, None]   # the gyro's constant reading at rest
        else:
            z = result["thermal"]["fits"][0]["zero_at_degc"]
            want = want - truth_poly(truth[key], truth["tref_degc"], np.array([z]))   # zero where CAL_ACC0_TEMP says
        assert np.max(np.abs(fitted - want)) < 8 * noise.max(), (name, np.max(np.abs(fitted - want)), noise)
    # The barometer (TC_B0, 5th order): flat after the correction, within its noise.
    b = topic["sensor_baro"]
    temp = b["temperature"].astype(np.float64)
    corrected = b["pressure"] - px4_offsets(p, "TC_B0_", temp, n_axes=1, order=5)[0]
    tm, vm = block_means(b["timestamp"] * 1e-6, temp, corrected[:, None])
    noise = np.std(np.diff(vm[:, 0])) / np.sqrt(2)
    assert np.ptp(np.polyval(np.polyfit(tm, vm[:, 0], 3), tm)) < 6 * noise
    assert p["TC_A0_ID"] == p["TC_G0_ID"] == 2490378 and p["TC_B0_ID"] == 6620172


@pytest.mark.parametrize("active", [False, True])
def test_ardupilot_parameters_flatten_the_dataflash_warmup(tmp_path, active):
    from pymavlink import mavutil
    log, truth = simulate(tmp_path, "w.bin", 5, *(["--tcal-active"] if active else []))
    result, p = calibrate(tmp_path, log, "ardupilot")
    mlog = mavutil.mavlink_connection(str(log))
    logged_params, rows = {}, []
    while True:
        m = mlog.recv_match(type=["PARM", "IMU"])
        if m is None:
            break
        if m.get_type() == "PARM":
            logged_params[m.Name] = m.Value
        else:
            rows.append((m.TimeUS, m.T, m.AccX, m.AccY, m.AccZ, m.GyrX, m.GyrY, m.GyrZ))
    a = np.array(rows)
    t_s, temp = a[:, 0] * 1e-6, a[:, 1]
    lp = logged_params
    offs = np.array([lp[f"INS_ACCOFFS_{x}"] for x in "XYZ"])
    scal = np.array([lp[f"INS_ACCSCAL_{x}"] for x in "XYZ"])
    gofs = np.array([lp[f"INS_GYROFFS_{x}"] for x in "XYZ"])
    # The sensor-frame readings the firmware started from (AHRS_ORIENTATION 0): its offsets and
    # scales undone, and its own INS_TCAL1 correction (when it applied one) added back.
    acc = a[:, 2:5] / scal + offs
    gyr = a[:, 5:8] + gofs
    if lp.get("INS_TCAL1_ENABLE", 0) == 1:
        acc = acc + ap_correction(lp, "ACC", temp, lp["INS_ACC1_CALTEMP"]).T
        gyr = gyr + ap_correction(lp, "GYR", temp, lp["INS_GYR1_CALTEMP"]).T
    assert p["INS_TCAL1_ENABLE"] == 1
    for name, v, which, cal in (("accel", acc, "ACC", lp["INS_ACC1_CALTEMP"]), ("gyro", gyr, "GYR", lp["INS_GYR1_CALTEMP"])):
        corrected = v - ap_correction(p, which, temp, cal).T   # the new parameters applied
        tm, vm = block_means(t_s, temp, corrected)
        noise = np.std(np.diff(vm, axis=0), axis=0) / np.sqrt(2)
        for ax in range(3):
            assert np.ptp(np.polyval(np.polyfit(tm, vm[:, ax], 3), tm)) < 6 * noise[ax], (name, ax, active)
        # Against the truth: the change of offset since the calibration temperature.
        key = "accel_mps2" if name == "accel" else "gyro_rps"
        grid = np.linspace(p["INS_TCAL1_TMIN"], p["INS_TCAL1_TMAX"], 25)
        want = truth_poly(truth[key], truth["tref_degc"], grid) - truth_poly(truth[key], truth["tref_degc"], np.array([cal]))
        got = ap_correction(p, which, grid, cal)
        assert np.max(np.abs(got - want)) < 8 * noise.max(), (name, active, np.max(np.abs(got - want)), noise)
    if active:
        assert any("INS_TCAL1 temperature correction" in w for w in result["warnings"]), result["warnings"]
