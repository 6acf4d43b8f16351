"""The compass check through imucal-batch on imucal-sim's flights: two compasses, the second
mounted turned by a known ArduPilot rotation (the log keeps COMPASS_ORIENT2 = 0); the JSON names
the wrong one and the rotation that --truth says, and the report carries the flight figures and
the compass section."""
import json
import subprocess

import pytest

from log_append import SIM
from conftest import BATCH


@pytest.mark.parametrize("seed,rotation", [(21, 4), (22, 10), (23, 6)])
def test_rotated_compass_found_and_reported(tmp_path, seed, rotation):
    log, truth, out, html = tmp_path / "f.bin", tmp_path / "t.json", tmp_path / "r.json", tmp_path / "r.html"
    subprocess.run([SIM, "--flight", "120", "--flight-compasses", "2", "--flight-rotate", str(rotation), "--seed", str(seed),
                    "-o", str(log), "--truth", str(truth)], check=True, capture_output=True)
    t = json.load(open(truth))
    assert [c["rotation_id"] for c in t["compasses"]] == [0, rotation]
    text = subprocess.run([BATCH, "--sensors", "mag", "--json", str(out), "--report", str(html), str(log)], capture_output=True,
                          text=True).stdout
    # A flight fit prints its heading against the log's yaw, not the sphere judge's worst case.
    assert "worst-case heading error" not in text and "heading against the log's yaw" in text
    assert "WRONG ROTATION" in text and f"COMPASS_ORIENT2 = {rotation} " in text
    r = json.load(open(out))
    comp = r["compasses"]
    rot = {x["sensor"]: x for x in comp["rotations"]}
    assert not rot["mag0"]["wrong"]
    assert rot["mag1"]["wrong"] and rot["mag1"]["suggested_orient"] == t["compasses"][1]["rotation_id"]
    assert f"COMPASS_ORIENT2 = {rotation} " in rot["mag1"]["suggestion"]
    rank = {x["sensor"]: x for x in comp["ranking"]}
    assert rank["mag0"]["trusted"] and rank["mag0"]["priority"] == 1
    assert not rank["mag1"]["trusted"] and rank["mag1"]["priority"] == 0
    # Judged (calibrated here) and wrongly mounted: disable it; not calibrated here: no verdict,
    # nothing disabled (the rotation to set is suggested either way).
    assert ("COMPASS_USE2 = 0" in comp["suggestions"]) == rank["mag1"]["judged"]
    mag0 = next(c for c in r["calibrations"] if c["instance"] == 0)
    assert mag0["heading"]["after"]["rms_deg"] < mag0["heading"]["before"]["rms_deg"]
    assert mag0["method"] == "flight" and mag0["quality"]["heading_error_deg"] is None
    page = html.read_text()
    for fig in ("mag0-flight-residual", "mag0-heading", "mag0-interference"):
        assert f'data-figure="{fig}-' in page
    assert "<h2>Compasses</h2>" in page and "COMPASS_ORIENT2 = " in page


def test_rotate_needs_a_second_compass(tmp_path):
    r = subprocess.run([SIM, "--flight", "60", "--flight-rotate", "2", "-o", str(tmp_path / "f.bin")], capture_output=True, text=True)
    assert r.returncode == 2 and "--flight-compasses 2" in r.stderr
