"""The live session without a position: the heading error uses the inclination the session
measured (the dip between calibrated gravity and field), as imucal-batch does. The sample
session was simulated with the field (0.2, 0, 0.45) gauss NED: inclination 66.04 deg."""
import json
import math
import os
import subprocess

TUI = os.environ.get("IMUCAL_TUI", os.path.join(os.path.dirname(__file__), "..", "..", "build", "tools", "imucal-tui", "imucal-tui"))
SAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "data", "sample_session.csv")


def test_replay_measures_the_dip(tmp_path):
    out = tmp_path / "r.json"
    r = subprocess.run([TUI, SAMPLE, "--auto", "--speed", "50", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    d = json.load(open(out))
    truth = math.degrees(math.atan2(0.45, 0.2))
    assert abs(d["dip"]["mean_deg"] - 90 - truth) < 0.5, d["dip"]
    mag = [c for c in d["calibrations"] if c["sensor"] == "mag"][0]["quality"]
    assert mag["inclination_source"] == "measured"
    assert abs(mag["inclination_deg"] - truth) < 0.5


def test_auto_names_only_the_goals_not_met(tmp_path):
    """--auto ending short of a goal names that goal, not the ones met (the sample session's
    coverage is complete: gaps about 10 %, 72 sections)."""
    out = tmp_path / "r.json"
    r = subprocess.run([TUI, SAMPLE, "--auto", "--speed", "50", "--heading-goal", "0.0001", "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    line = [l for l in r.stderr.splitlines() if "magnetometer phase not complete" in l]
    assert line, r.stderr
    assert "heading error" in line[0] and "goal 0.0001" in line[0], line[0]
    assert "gaps" not in line[0] and "sections" not in line[0], line[0]


def test_accelerometer_progress_counts_the_poses_held(tmp_path):
    """What the screen says is still needed counts the same poses as the point counter (it
    once said 'got 1' with 4 poses held)."""
    import struct
    import imucal
    sim = os.environ.get("IMUCAL_SIM", os.path.join(os.path.dirname(__file__), "..", "..", "build", "tools", "imucal-sim", "imucal-sim"))
    tlog = tmp_path / "h.tlog"
    subprocess.run([sim, "--tlog", "-o", str(tlog), "--seed", "3"], check=True, capture_output=True)
    data = tlog.read_bytes()
    s = imucal.Session(talk=False)
    pos, seen = 0, set()
    while pos + 10 < len(data):
        t = struct.unpack(">Q", data[pos:pos + 8])[0]
        n = data[pos + 9] + (12 + (13 if data[pos + 10] & 1 else 0) if data[pos + 8] == 0xFD else 8)
        s.feed(data[pos + 8:pos + 8 + n], t)
        s.poll(t)
        pos += 8 + n
        snap = s.snapshot()
        if snap["phase"] == "magnetometer":
            break
        err = snap["accel_fit"]["error"]
        if "distinct orientations, got" in err:
            # The library's own requirement: "diag_k needs at least 7 points in at least 6
            # distinct orientations, got 4 points in 4 (...)".
            assert "needs at least 7 points in at least 6 distinct orientations" in err, err
            got = err.split(", got ")[1].split()
            held, distinct = int(got[0]), int(got[3])
            assert held == snap["accel_points"], (err, snap["accel_points"])
            assert distinct <= held, err
            seen.add(held)
    assert {1, 4, 6} <= seen, seen
