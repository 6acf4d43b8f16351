"""imucal.calibrate_file: the library's pipeline from Python gives imucal-batch's result for the
same file (real logs when ../shared/data is there, a simulated session always), and threads
calibrate files in parallel (the GIL is released)."""
import glob
import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor

import pytest

import imucal
from conftest import BATCH, SHARED
from test_module import SIM


def batch_json(path, tmp_path, *args):
    out = tmp_path / (os.path.basename(path) + ".json")
    subprocess.run([BATCH, "--json", str(out), *args, path], capture_output=True)
    return json.load(open(out)) if out.exists() else None


def affines(doc):
    return {(c["sensor"], c["instance"]): (c["M"], c["b"]) for c in doc["calibrations"]}


def same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        for x, y in zip(sum(a[k][0], []) + a[k][1], sum(b[k][0], []) + b[k][1]):
            assert abs(x - y) <= 1e-12 * (1 + abs(x)), k


def test_simulated_session_matches_batch(tmp_path):
    csv = tmp_path / "s.csv"
    subprocess.run([SIM, "--out", str(csv), "--seed", "4"], check=True, capture_output=True)
    py = imucal.calibrate_file(str(csv), lat_deg=47.4, lon_deg=8.5, date="2024-03-01")
    same(affines(py), affines(batch_json(str(csv), tmp_path, "--lat", "47.4", "--lon", "8.5", "--date", "2024-03-01")))
    assert py["dip"] is not None
    assert all("quality" in c for c in py["calibrations"])
    only = imucal.calibrate_file(str(csv), sensors=["mag"])
    assert [c["sensor"] for c in only["calibrations"]] == ["mag"]
    with pytest.raises(Exception, match="option lat: unknown"):
        imucal.calibrate_file(str(csv), lat=47)


def real_logs():
    logs = sorted(glob.glob(os.path.join(SHARED, "logs", "*", "*")))
    return [p for p in logs if p.endswith((".ulg", ".bin", ".tlog")) and os.path.getsize(p) < 30e6][:12]


def test_real_logs_match_batch_from_threads(tmp_path):
    logs = real_logs()
    if not logs:
        pytest.skip(f"no logs under {SHARED}/logs: the real-log tests need ../shared/data")

    def calibrate(p):
        try:
            return imucal.calibrate_file(p)
        except Exception as e:  # an input batch refuses too
            return str(e)

    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(calibrate, logs))
    compared = 0
    for p, r in zip(logs, results):
        b = batch_json(p, tmp_path)
        if isinstance(r, str):
            assert b is None or not b["calibrations"], p
            continue
        same(affines(r), affines(b))
        assert [(f["sensor"], f["message"]) for f in r["failures"]] == [(f["sensor"], f["message"]) for f in b["failures"]], p
        compared += 1
    assert compared > 0
