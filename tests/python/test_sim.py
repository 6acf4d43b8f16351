"""imucal-sim: --ulog-mb writes a PX4 ULog with calibration motion (poses, then a tumble) that
pyulog reads and imucal calibrates back to the simulator's truth; bad sizes and rates refused."""
import json
import subprocess

import numpy as np
import pytest

from conftest import BATCH
from log_append import SIM


def test_ulog_has_calibration_motion(tmp_path):
    from pyulog import ULog
    log, truth = tmp_path / "sim.ulg", tmp_path / "truth.json"
    r = subprocess.run([SIM, "--ulog-mb", "16", "-o", str(log), "--truth", str(truth), "--seed", "4"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    u = ULog(str(log))
    acc = [d for d in u.data_list if d.name == "sensor_accel"][0].data
    a = np.column_stack([acc["x"], acc["y"], acc["z"]])
    t = acc["timestamp"].astype(np.float64) * 1e-6
    assert abs(1 / np.median(np.diff(t)) - 1000) < 1  # 1 kHz
    # Gravity seen from all sides: the readings' directions span the sphere, not one constant.
    u_dir = a / np.linalg.norm(a, axis=1, keepdims=True)
    assert np.min(u_dir @ u_dir[0]) < -0.9 and np.ptp(a, axis=0).min() > 15
    mag = [d for d in u.data_list if d.name == "sensor_mag"][0].data
    m = np.column_stack([mag["x"], mag["y"], mag["z"]])
    assert np.ptp(m, axis=0).min() > 0.5  # tumbled: each axis sees the field both ways
    out = tmp_path / "r.json"
    r = subprocess.run([BATCH, "--json", str(out), str(log)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    res = {c["sensor"]: c for c in json.load(open(out))["calibrations"]}
    want = json.load(open(truth))
    for kind, tol in (("accel", 0.05), ("mag", 0.005)):
        assert np.allclose(res[kind]["b"], want[kind]["b"], atol=tol), (kind, res[kind]["b"], want[kind]["b"])


def test_ulog_too_small_for_a_pass_says_so(tmp_path):
    """--ulog-mb 2 once said "1 pass of the recording (109 s each)" with only 15 s of it."""
    r = subprocess.run([SIM, "--ulog-mb", "2", "-o", str(tmp_path / "s.ulg")], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "rows, only the first 1" in r.stderr and "s of the 1" in r.stderr and "1 pass" not in r.stderr, r.stderr
    assert "--ulog-mb 2 is too small for one whole pass" in r.stderr, r.stderr
    need = float(r.stderr.split("; --ulog-mb ")[1].split()[0])
    r = subprocess.run([SIM, "--ulog-mb", str(need), "-o", str(tmp_path / "w.ulg")], capture_output=True, text=True)
    assert " 1 whole pass of the recording" in r.stderr and "too small" not in r.stderr, r.stderr


@pytest.mark.parametrize("bad", [["--rate", "0"], ["--rows", "-1"], ["--ulog-mb", "-1"], ["--rate", "nan"]])
def test_bad_sizes_refused(bad, tmp_path):
    r = subprocess.run([SIM, *bad, "-o", str(tmp_path / "x.csv")], capture_output=True, text=True)
    assert r.returncode == 2 and "must" in r.stderr, r.stderr
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("seconds", ["0", "-5"])
def test_flight_out_of_range_is_refused(tmp_path, seconds):
    out = tmp_path / "neg.bin"
    r = subprocess.run([SIM, "--flight", seconds, "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "--flight" in r.stderr and "out of range" in r.stderr
    assert not out.exists()


def test_flight_summary_counts_what_the_file_holds(tmp_path):
    from pymavlink import DFReader
    log = tmp_path / "f3.bin"
    r = subprocess.run([SIM, "--flight", "60", "--flight-compasses", "3", "-o", str(log)], capture_output=True, text=True, check=True)
    d = DFReader.DFReader_binary(str(log))
    n = {}
    while (m := d.recv_msg()) is not None:
        n[m.get_type()] = n.get(m.get_type(), 0) + 1
    mags = sum(v for k, v in n.items() if k.startswith("MAG"))
    assert f"({mags} MAG from 3 compasses, {n['ATT']} ATT)" in r.stderr, (r.stderr, n)


@pytest.mark.parametrize("option", [["--flight-compasses", "2"], ["--flight-attitude", "AHR2"], ["--flight-compasses", "2", "--flight-rotate", "2"]])
def test_ulog_flight_refuses_what_it_would_ignore(tmp_path, option):
    out = tmp_path / "x.ulg"
    r = subprocess.run([SIM, "--flight", "30", *option, "-o", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "DataFlash" in r.stderr and not out.exists(), r.stderr


def test_help_names_every_output_format():
    h = subprocess.run([SIM, "--help"], capture_output=True, text=True).stdout
    assert "CSV file to write" not in h and "DataFlash" in h and "ULog" in h
