#!/usr/bin/env python3
"""Throughput of the fleet example (examples/fleet): logs per second on 1 and 2 Dask workers,
beside 1 and 2 threads in one process and imucal-batch --jobs 1 and 2, on the same files in the
same run. Prints figures only.

    PYTHONPATH=build/python .venv/bin/python bench/fleet_throughput.py [FOLDER] [--repeat 4] [--sim 8]

FOLDER defaults to ../shared/data/logs; --sim N (or no shared data) takes N simulated tlogs of a
whole calibration session (imucal-sim) instead, which calibrate. Every log is taken
--repeat times (as links under distinct names, so imucal-batch writes one result each); the
clusters are started and their workers have imported imucal before the clock starts.
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
sys.path.insert(0, os.path.join(ROOT, "examples", "fleet"))
import calibrate_fleet  # noqa: E402

LOG_ENDINGS = (".ulg", ".bin", ".tlog", ".csv", ".mat")


def tool(env, name):
    return os.environ.get(env) or os.path.join(ROOT, "build", "tools", name, name)


def inputs(folder, repeat, sim, tmp):
    if folder is None and not sim and os.path.isdir(os.path.join(ROOT, "..", "shared", "data", "logs")):
        folder = os.path.join(ROOT, "..", "shared", "data", "logs")
    if folder is None:
        folder = os.path.join(tmp, "sim")
        os.makedirs(folder)
        for seed in range(sim or 8):
            subprocess.run([tool("IMUCAL_SIM", "imucal-sim"), "--tlog", "--seed", str(seed), "-o",
                            os.path.join(folder, f"sim{seed}.tlog")], check=True, capture_output=True)
    logs = [p for p in calibrate_fleet.find_logs(folder) if p.lower().endswith(LOG_ENDINGS)]
    links = os.path.join(tmp, "links")
    os.makedirs(links)
    out = []
    for k in range(repeat):
        for i, p in enumerate(logs):
            link = os.path.join(links, f"r{k}_{i}_{os.path.basename(p)}")
            os.symlink(os.path.abspath(p), link)
            out.append(link)
    return folder, len(logs), out


def dask_rate(paths, workers):
    with calibrate_fleet.local_client(workers, 1) as client:
        client.wait_for_workers(workers)
        client.run(lambda: __import__("imucal").expected_field(47.4, 8.5))  # import and load the WMM
        start = time.perf_counter()
        rows = calibrate_fleet.calibrate_fleet(client, paths)
        seconds = time.perf_counter() - start
    return len(paths) / seconds, seconds, len(rows)


def thread_rate(paths, threads):
    """The same calibrations from a thread pool in this process (they scale only because the
    module releases the GIL)."""
    from concurrent.futures import ThreadPoolExecutor

    start = time.perf_counter()
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(lambda p: calibrate_fleet.calibrate_one(p, {}), paths))
    return len(paths) / (time.perf_counter() - start)


def batch_rate(paths, jobs, tmp):
    out = tempfile.mkdtemp(dir=tmp)
    start = time.perf_counter()
    # Exit 1 (some sensor failed) is expected on real logs; only the time matters here.
    subprocess.run([tool("IMUCAL_BATCH", "imucal-batch"), "--out", out, "--jobs", str(jobs), *paths], capture_output=True)
    seconds = time.perf_counter() - start
    return len(paths) / seconds, seconds


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", nargs="?")
    p.add_argument("--repeat", type=int, default=4)
    p.add_argument("--sim", type=int, default=0, help="N simulated tlogs instead of FOLDER")
    p.add_argument("--workers", default="1,2", help="worker counts to measure (default 1,2)")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder, unique, paths = inputs(args.folder, args.repeat, args.sim, tmp)
        # The load shows whether the cores were free: on a shared machine 2 workers cannot scale.
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
        print(f"{len(paths)} logs ({unique} distinct from {folder}, each {args.repeat} times), {os.cpu_count()} cores, load {load}")
        print(f"{'workers':>7} {'dask logs/s':>12} {'dask s':>8} {'threads logs/s':>15} {'batch --jobs logs/s':>20} {'batch s':>8}")
        for n in (int(x) for x in args.workers.split(",")):
            d_rate, d_s, _ = dask_rate(paths, n)
            t_rate = thread_rate(paths, n)
            b_rate, b_s = batch_rate(paths, n, tmp)
            print(f"{n:>7} {d_rate:>12.2f} {d_s:>8.2f} {t_rate:>15.2f} {b_rate:>20.2f} {b_s:>8.2f}")


if __name__ == "__main__":
    main()
