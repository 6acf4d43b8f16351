"""--export-samples writes raw samples: the firmware's calibration undone (checked against
PX4's formulas of docs/models.md ("Undoing the autopilot's calibration"), written here with numpy, on pyulog's
decode), one file per sensor instance that imucal reads back without losing a row, exit 0."""
import json
import os
import subprocess

import numpy as np

from conftest import BATCH, shared
from log_append import SIM

LOG = ("logs", "ulog", "px4_cubeorange_small.ulg")


def read_csv(path):
    rows = {}
    with open(path) as f:
        assert f.readline().strip() == "t,ax,ay,az,gx,gy,gz,mx,my,mz,stream"
        for line in f:
            c = line.rstrip("\n").split(",")
            kind = c[-1].rstrip("0123456789")
            off = {"accel": 1, "gyro": 4, "mag": 7}[kind]
            rows.setdefault(c[-1], []).append([float(c[0])] + [float(x) for x in c[off:off + 3]])
    return {k: np.array(v) for k, v in rows.items()}


def px4_board_rotation(p):
    """Euler(SENS_BOARD_X/Y/Z_OFF, deg) · Rot(SENS_BOARD_ROT) for an internal sensor."""
    r, pi, y = np.radians([p["SENS_BOARD_X_OFF"], p["SENS_BOARD_Y_OFF"], p["SENS_BOARD_Z_OFF"]])
    Rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    Ry = np.array([[np.cos(pi), 0, np.sin(pi)], [0, 1, 0], [-np.sin(pi), 0, np.cos(pi)]])
    Rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    rot = {0: np.eye(3), 4: np.diag([-1.0, -1.0, 1.0])}[int(p["SENS_BOARD_ROT"])]  # 4: yaw 180
    return Rz @ Ry @ Rx @ rot


def test_export_samples_undoes_the_calibration_per_instance(tmp_path):
    from pyulog import ULog
    path = shared(*LOG)
    out = tmp_path / "s.csv"
    r = subprocess.run([BATCH, "--export-samples", str(out), path], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "FAILED" not in r.stdout + r.stderr and "1 of 1 input exported" in r.stderr
    # gyro0 is sensor_combined's calibrated gyro, written as logged: said so, not passed off as raw.
    assert "gyro0 (sensor_combined, as logged: calibrated by the firmware" in r.stdout + r.stderr, r.stdout + r.stderr
    u = ULog(path)
    p = u.initial_parameters
    d = {(x.name, x.multi_id): x.data for x in u.data_list}
    R = px4_board_rotation(p)
    got = read_csv(out)
    # accel0 is sensor_combined, calibrated by PX4 with slot 0: a = R·((raw − b) ⊙ k).
    f = d[("sensor_combined", 0)]
    a = np.column_stack([f[f"accelerometer_m_s2[{i}]"] for i in range(3)]).astype(np.float64)
    k = np.array([p[f"CAL_ACC0_{c}SCALE"] for c in "XYZ"])
    b = np.array([p[f"CAL_ACC0_{c}OFF"] for c in "XYZ"])
    raw = (a @ R) / k + b  # rows: Rᵀ·a
    assert got["accel0"].shape == (len(a), 4)
    assert np.allclose(got["accel0"][:, 1:], raw, rtol=1e-6, atol=1e-6)
    assert not np.allclose(got["accel0"][:, 1:], a, atol=1e-3)  # not the calibrated values
    # mag0 is vehicle_magnetometer: m = R·S·(raw − b), slot 0's S and b.
    f = d[("vehicle_magnetometer", 0)]
    m = np.column_stack([f[f"magnetometer_ga[{i}]"] for i in range(3)]).astype(np.float64)
    S = np.diag([p[f"CAL_MAG0_{c}SCALE"] for c in "XYZ"])
    for (i, j), n in {(0, 1): "XODIAG", (0, 2): "YODIAG", (1, 2): "ZODIAG"}.items():
        S[i, j] = S[j, i] = p.get(f"CAL_MAG0_{n}", 0.0)
    raw_m = np.linalg.solve(S, (m @ R).T).T + np.array([p[f"CAL_MAG0_{c}OFF"] for c in "XYZ"])
    assert np.allclose(got["mag0"][:, 1:], raw_m, rtol=1e-6, atol=1e-6)
    # The raw streams (sensor_accel multi_id 0, ...) go to s.1.csv as decoded, bit for bit.
    one = read_csv(tmp_path / "s.1.csv")
    sa = d[("sensor_accel", 0)]
    assert np.array_equal(one["accel1"][:, 1:], np.column_stack([sa["x"], sa["y"], sa["z"]]).astype(np.float64))
    # Every file reads back without a row lost and without time going backwards.
    for n, streams in ((0, ("sensor_combined", "vehicle_magnetometer")), (1, ("sensor_accel", "sensor_mag")),
                       (2, ("sensor_accel", "sensor_mag")), (3, ("sensor_accel",))):
        f = tmp_path / ("s.csv" if n == 0 else f"s.{n}.csv")
        j = tmp_path / f"back{n}.json"
        rr = subprocess.run([BATCH, "--list", "--json", str(j), str(f)], capture_output=True, text=True)
        assert rr.returncode == 0, rr.stdout + rr.stderr
        back = json.load(open(j))
        assert not [w for w in back["warnings"] if "backwards" in w or "repeats" in w], back["warnings"]
        counts = {s["sensor"]: s["count"] for s in back["streams"]}
        multi = 0 if n == 0 else n - 1
        assert counts["accel"] == len(d[(streams[0], 0 if n == 0 else multi)]["timestamp"])
        if len(streams) > 1:
            assert counts["mag"] == len(d[(streams[1], 0 if n == 0 else multi)]["timestamp"])


def test_export_samples_as_logged_and_refusals(tmp_path):
    path = shared(*LOG)
    out = tmp_path / "l.csv"
    r = subprocess.run([BATCH, "--export-samples", str(out), "--export-samples-as", "logged", path], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    from pyulog import ULog
    f = [x for x in ULog(path).data_list if x.name == "sensor_combined"][0].data
    a = np.column_stack([f[f"accelerometer_m_s2[{i}]"] for i in range(3)]).astype(np.float64)
    assert np.array_equal(read_csv(out)["accel0"][:, 1:], a)
    # Several instances cannot share standard output; export and report need a calibration.
    assert subprocess.run([BATCH, "--export-samples", "-", path], capture_output=True).returncode == 1
    for extra in (["--export", "px4"], ["--report", str(tmp_path / "r.html")]):
        assert subprocess.run([BATCH, "--export-samples", str(out), *extra, path], capture_output=True).returncode == 2


def test_several_instances_beside_a_fifo_are_refused(tmp_path):
    """One file per instance (NAME.1.csv) is derived from the path: beside a FIFO or a device
    node (/dev/null) that would create files there, so it is refused and nothing is written."""
    log, fifo = tmp_path / "f3.bin", tmp_path / "pipe"
    subprocess.run([SIM, "--flight", "30", "--flight-compasses", "3", "-o", str(log)], check=True, capture_output=True)
    os.mkfifo(fifo)
    r = subprocess.run([BATCH, "--export-samples", str(fifo), str(log)], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "not a regular file" in r.stdout + r.stderr
    assert sorted(os.listdir(tmp_path)) == ["f3.bin", "pipe"]
