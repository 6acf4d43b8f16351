"""imucal.calibrate_combined (imucal-batch --combine) on flights imucal-sim writes for one vehicle
(--flight-vehicle): the simulator's truth is the same in each flight's truth file, a level flight
and a steady banked one each leave a term undetermined, and the pooled fit determines every term
and meets the truth within 3 sigma."""
import json
import os
import subprocess

import pytest

import imucal

SIM = os.environ.get("IMUCAL_SIM", "")


def flight(tmp_path, name, *args):
    out, truth = tmp_path / name, tmp_path / (name + ".truth.json")
    subprocess.run([SIM, "--flight", "240", "--flight-vehicle", "42", "-o", str(out), "--truth", str(truth), *args], check=True,
                   capture_output=True)
    return str(out), json.load(open(truth))


def test_two_flights_of_one_vehicle(tmp_path):
    if not SIM:
        pytest.skip("IMUCAL_SIM is not set")
    a, ta = flight(tmp_path, "level.bin", "--seed", "1")
    b, tb = flight(tmp_path, "banked.bin", "--seed", "2", "--flight-bank", "35", "--flight-load", "steady")
    assert ta["params"] == tb["params"]
    r = imucal.calibrate_combined([a, b], sensors=["mag"])
    assert r["combined_inputs"] == [a, b]
    (c,) = r["calibrations"]
    assert c["undetermined"] == []
    parts = c["combined"]
    assert [p["input"] for p in parts] == [a, b]
    assert "s_zz" not in parts[0]["determined_alone"] and "k_x" not in parts[1]["determined_alone"]
    for k, v in ta["params"].items():
        assert abs(c["params"][k] - v) < 3 * c["sigma"][k], k
    with pytest.raises(Exception, match="two or more"):
        imucal.calibrate_combined([a], sensors=["mag"])
