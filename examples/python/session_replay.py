#!/usr/bin/env python3
"""Feed a recorded tlog to imucal.Session as a ground station would feed its live link, print
the snapshot once per second of log time, then the PX4 parameters.

    python3 session_replay.py RECORDING.tlog
"""
import sys

import imucal

data = open(sys.argv[1], "rb").read()
session = imucal.Session(talk=False)  # a recording: nobody to send requests to
pos, next_print = 0, 0
while pos + 10 <= len(data):
    t_us = int.from_bytes(data[pos:pos + 8], "big")
    n = 12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0) if data[pos + 8] == 0xFD else 8 + data[pos + 9]
    session.feed(data[pos + 8:pos + 8 + n], t_us)
    session.poll(t_us)  # a live host sends what this returns
    pos += 8 + n
    if t_us >= next_print:
        s = session.snapshot()
        done = sum(p["done"] for p in s["poses"])
        print(f"[{s['phase']}] poses {done}/10, gaps {s['mag_gaps_pct']:.1f} %: {s['instruction']}")
        next_print = t_us + 1_000_000
result = session.finish()
for c in result["calibrations"]:
    # The gyro gives its bias from the holds (no quality: nothing to judge it against but the holds).
    verdict = c["quality"]["verdict"] if "quality" in c else f'bias from {c["residual"]["n"]} holds'
    print(c["sensor"], "b =", [round(x, 4) for x in c["b"]], "verdict:", verdict)
print(session.export("px4"))
