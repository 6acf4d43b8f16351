#!/usr/bin/env python3
"""Calibrate a folder of logs with Dask: one task per log on the workers, one table of results.

    PYTHONPATH=<prefix>/lib/python3.11/site-packages \\
    python3 calibrate_fleet.py LOGS/ --workers 2 --out fleet.parquet --out fleet.csv
    python3 calibrate_fleet.py LOGS/ --scheduler tcp://scheduler:8786 --out fleet.parquet

Without --scheduler a LocalCluster of --workers processes runs on this machine; with it the same
tasks go to that cluster's workers, which need the imucal module and the logs at the same path.
Every file under LOGS (matching --pattern) gets rows: a log that is not one, or that imucal
refuses, gets a 'refused' row with the reason instead of stopping the run.
"""
import argparse
import fnmatch
import json
import os
import sys
import time


def find_logs(folder, pattern="*"):
    """Every regular file under folder (recursively, hidden files skipped) whose name matches."""
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{folder}: no such folder of logs")
    found = []
    for base, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        found += [os.path.join(base, f) for f in sorted(files) if not f.startswith(".") and fnmatch.fnmatch(f, pattern)]
    return found


def calibrate_one(path, options):
    """Runs on a worker: the table rows of one log. Never raises, so one bad file cannot stop a
    fleet; the rows are small (the whole result document stays on the worker)."""
    import imucal

    try:
        result = imucal.calibrate_file(path, **options)
    except imucal.Error as e:  # not a log, unreadable, bad option: imucal's own message
        result = imucal.refusal(path, e)
    except Exception as e:  # anything else still becomes a row, named by its type
        result = imucal.refusal(path, f"{type(e).__name__}: {e}")
    return imucal.result_rows(result)


def calibrate_fleet(client, paths, options=None):
    """The rows of every log, in the order of paths, calibrated by the client's workers."""
    # pure=False: a log rewritten under the same name is calibrated again, not taken from cache.
    futures = client.map(calibrate_one, paths, options=options or {}, pure=False)
    return [row for rows in client.gather(futures) for row in rows]


def local_client(workers, threads):
    """A LocalCluster on this machine: processes (the module also releases the GIL, so threads
    per worker scale too), only on the loopback. The scheduler's HTTP server (dashboard, with
    bokeh) always starts: on a free port, not on 8787, which another cluster may hold."""
    import logging

    from dask.distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.WARNING)  # no INFO line per worker start and stop
    cluster = LocalCluster(n_workers=workers, threads_per_worker=threads, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0")
    return Client(cluster)


def connect(args):
    from dask.distributed import Client

    return Client(args.scheduler) if args.scheduler else local_client(args.workers, args.threads)


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", help="folder of logs (searched recursively)")
    p.add_argument("--out", action="append", default=[], help="table to write: .csv or .parquet (repeatable)")
    p.add_argument("--scheduler", help="address of a running Dask scheduler (tcp://host:8786); default: a LocalCluster")
    p.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes (default 2)")
    p.add_argument("--threads", type=int, default=1, help="LocalCluster threads per worker (default 1)")
    p.add_argument("--pattern", default="*", help="file names to take, a glob (default '*': every file)")
    p.add_argument("--options", default="{}", help='calibrate_file options as JSON, e.g. \'{"sensors": ["mag"]}\'')
    return p.parse_args(argv)


def summary(rows, seconds, logs):
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    status = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    return f"{logs} logs, {len(rows)} rows ({status}) in {seconds:.2f} s: {logs / seconds:.2f} logs/s"


def main(argv=None):
    args = parse_args(argv)
    import imucal  # fails here, before a cluster starts, when the module is not on the path

    try:
        paths = find_logs(args.folder, args.pattern)
        options = json.loads(args.options)
        for out in args.out:
            imucal.table_format(out)
    except (OSError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if not paths:
        print(f"error: {args.folder}: no file matches '{args.pattern}'", file=sys.stderr)
        return 2
    with connect(args) as client:
        start = time.perf_counter()
        rows = calibrate_fleet(client, paths, options)
        seconds = time.perf_counter() - start
    for out in args.out:
        imucal.write_table(out, rows)
    print(summary(rows, seconds, len(paths)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
