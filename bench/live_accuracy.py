#!/usr/bin/env python3
"""Runs imucal-tui --auto against the simulated board N times per firmware (different seeds) and
prints, per parameter, the error in units of the reported sigma and the wall time per session.

    .venv/bin/python bench/live_accuracy.py [N]      (after building into build/)
"""
import json
import os
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "python"))
sys.path.insert(0, os.path.join(HERE, "..", "tests", "live"))  # first: its conftest
from conftest import Board, run_tui  # noqa: E402
from test_live import native_truth  # noqa: E402

n = int(sys.argv[1]) if len(sys.argv) > 1 else 3
for fw in ("px4", "ardupilot"):
    z = {}
    walls = []
    for seed in range(1, n + 1):
        with tempfile.TemporaryDirectory() as d:
            from pathlib import Path
            b = Board(Path(d), "--firmware", fw, "--seed", str(seed))
            t0 = time.time()
            p = run_tui(b.link, "--auto", "--out", f"{d}/r.json", "--timeout", "150", "-q")
            walls.append(time.time() - t0)
            b.stop()
            if p.returncode != 0:
                print(fw, seed, "FAILED", p.stderr[-500:])
                continue
            r = json.load(open(f"{d}/r.json"))
            for c in r["calibrations"]:
                for k, v in native_truth(b.truth, c["sensor"]).items():
                    z.setdefault(f'{c["sensor"]}.{k}', []).append((c["params"][k] - v) / c["sigma"][k])
    print(f"{fw}: {n} sessions, {min(walls):.1f}-{max(walls):.1f} s wall each (board at 6x real time)")
    for k, v in z.items():
        print(f"  {k:12s} error/sigma: " + " ".join(f"{x:+.2f}" for x in v))
