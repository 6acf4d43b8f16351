"""examples/fleet/calibrate_fleet.py on a LocalCluster of 2 workers: its table equals imucal-batch
--json run on each file (parameters per input and sensor, failures, refusals), over the real logs
in ../shared/data/logs and over simulated logs beside files that are not logs."""
import json
import os
import subprocess
import sys

import pytest

import imucal
from conftest import BATCH, SHARED
from test_module import SIM

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
EXAMPLE = os.path.join(ROOT, "examples", "fleet", "calibrate_fleet.py")


def run_example(*args):
    return subprocess.run([sys.executable, EXAMPLE, *map(str, args)], capture_output=True, text=True, timeout=600)


def every_file(folder):
    """The files the example should take: every one under folder, hidden ones aside."""
    out = []
    for base, dirs, files in os.walk(folder):
        dirs[:] = [d for d in dirs if not d.startswith(".")]
        out += [os.path.join(base, f) for f in files if not f.startswith(".")]
    return sorted(out)


def batch_doc(path, tmp_path, *args):
    out = tmp_path / "batch.json"
    if out.exists():
        out.unlink()
    p = subprocess.run([BATCH, "--json", str(out), *args, path], capture_output=True, text=True)
    return (json.load(open(out)) if out.exists() else None), p


def close(a, b):
    return a == b or (a is not None and b is not None and abs(a - b) <= 1e-12 * (1 + abs(a)))


def compare_with_batch(rows, folder, tmp_path, *batch_args):
    """Per input, the table's rows against imucal-batch's document; returns the statuses seen."""
    by_input = {}
    for r in rows:
        by_input.setdefault(r["input"], []).append(r)
    files = every_file(folder)
    assert sorted(by_input) == files
    seen = []
    for path in files:
        doc, proc = batch_doc(path, tmp_path, *batch_args)
        mine = by_input[path]
        seen += [r["status"] for r in mine]
        if doc is None:  # batch refused the input
            assert [r["status"] for r in mine] == ["refused"], (path, proc.stderr)
            assert mine[0]["message"] and f"FAILED: {mine[0]['message']}" in proc.stdout, (mine[0]["message"], proc.stdout)
            continue
        cals = {(r["sensor"], r["instance"]): r for r in mine if r["status"] == "calibrated"}
        assert sorted(cals) == sorted((c["sensor"], c["instance"]) for c in doc["calibrations"]), path
        for c in doc["calibrations"]:
            r = cals[(c["sensor"], c["instance"])]
            mine_mb = [r[f"M_{i}{j}_cal_per_raw"] for i in (1, 2, 3) for j in (1, 2, 3)] + [r[f"b_{a}_raw"] for a in "xyz"]
            assert all(close(x, y) for x, y in zip(mine_mb, sum(c["M"], []) + c["b"])), (path, c["sensor"])
            assert close(r["residual_after_rms_target"], c["residual"]["after"]["rms"]), path
            assert r["verdict"] == c["quality"]["verdict"] and r["model"] == c["model"], path
        failed = [(r["sensor"], r["instance"], r["error"], r["message"]) for r in mine if r["status"] == "failed"]
        assert failed == [(f["sensor"], f["instance"], f["error"], f["message"]) for f in doc["failures"]], path
        if not doc["calibrations"] and not doc["failures"]:
            assert [r["status"] for r in mine] == ["no_sensor"], path
    return seen


def test_real_logs_table_equals_batch(tmp_path):
    logs = os.path.join(SHARED, "logs")
    if not os.path.isdir(logs):
        pytest.skip(f"{logs} is absent: the fleet test over real logs needs ../shared/data/logs")
    p = run_example(logs, "--workers", 2, "--out", tmp_path / "fleet.parquet", "--out", tmp_path / "fleet.csv")
    assert p.returncode == 0, p.stderr
    assert "logs/s" in p.stdout
    rows = imucal.read_table(tmp_path / "fleet.parquet")
    seen = compare_with_batch(rows, logs, tmp_path)
    assert "refused" in seen or "failed" in seen  # the real logs hold both kinds (README.md, thin streams)
    assert len(imucal.read_table(tmp_path / "fleet.csv")) == len(rows)


def test_simulated_fleet_with_bad_files_equals_batch(tmp_path):
    folder = tmp_path / "logs"
    (folder / "day2").mkdir(parents=True)
    for seed, name in ((1, "a.tlog"), (2, "day2/b.tlog")):
        subprocess.run([SIM, "--tlog", "--seed", str(seed), "-o", str(folder / name)], check=True, capture_output=True)
    subprocess.run([SIM, "--seed", "3", "--out", str(folder / "c.csv")], check=True, capture_output=True)
    (folder / "notes.txt").write_text("flight notes, not a log\n")
    (folder / "empty.ulg").write_bytes(b"")
    (folder / ".hidden.ulg").write_bytes(b"skipped")
    p = run_example(folder, "--workers", 2, "--out", tmp_path / "fleet.csv", "--options", '{"lat_deg": 47.4, "lon_deg": 8.5}')
    assert p.returncode == 0, p.stderr
    rows = imucal.read_table(tmp_path / "fleet.csv")
    for r in rows:  # CSV gives text: numbers back to numbers for the comparison
        for k, v in r.items():
            if v is not None and (k.endswith(("_raw", "_target", "_per_raw")) or k == "instance"):
                r[k] = int(v) if k == "instance" else float(v)
    seen = compare_with_batch(rows, folder, tmp_path, "--lat", "47.4", "--lon", "8.5")
    assert seen.count("calibrated") >= 6 and seen.count("refused") == 2, seen


def test_bad_arguments_are_clear_messages(tmp_path):
    p = run_example(tmp_path / "nowhere", "--workers", 1)
    assert p.returncode == 2 and "nowhere: no such folder of logs" in p.stderr, p.stderr
    (tmp_path / "a.tlog").write_bytes(b"")
    p = run_example(tmp_path, "--out", tmp_path / "t.xlsx")
    assert p.returncode == 2 and ".csv or .parquet" in p.stderr, p.stderr
    p = run_example(tmp_path, "--pattern", "*.ulg")
    assert p.returncode == 2 and "no file matches '*.ulg'" in p.stderr, p.stderr
    p = run_example(tmp_path, "--options", "{sensors")
    assert p.returncode == 2 and "error:" in p.stderr, p.stderr


def test_scheduler_address_sends_the_tasks_to_that_cluster(tmp_path):
    """--scheduler: the same code on a running cluster (here a LocalCluster started by the test)
    gives the rows calibrate_file gives in this process."""
    from dask.distributed import Client, LocalCluster

    folder = tmp_path / "logs"
    folder.mkdir()
    subprocess.run([SIM, "--tlog", "--seed", "4", "-o", str(folder / "a.tlog")], check=True, capture_output=True)
    (folder / "b.bin").write_bytes(b"\x00" * 64)
    with LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster, \
            Client(cluster) as client:
        p = run_example(folder, "--scheduler", cluster.scheduler_address, "--out", tmp_path / "t.parquet")
        assert p.returncode == 0, p.stderr
        prefixes = client.run_on_scheduler(lambda dask_scheduler: sorted(dask_scheduler.task_prefixes))
    expected = []
    for path in sorted(str(x) for x in folder.iterdir()):
        try:
            expected.append(imucal.calibrate_file(path))
        except imucal.Error as e:
            expected.append(imucal.refusal(path, e))
    assert imucal.read_table(tmp_path / "t.parquet") == imucal.results_table(expected)
    assert "calibrate_one" in prefixes  # the tasks ran on that cluster, not on one of the example's own
