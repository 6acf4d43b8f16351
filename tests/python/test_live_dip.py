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
