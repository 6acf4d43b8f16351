#!/usr/bin/env python3
"""Calibrate the magnetometer of any log imucal-batch reads, from Python.

    PYTHONPATH=<prefix>/lib/python3.11/site-packages python3 calibrate_log.py LOG [LAT LON]
"""
import sys

import imucal

log = imucal.read_log(sys.argv[1])
mag = [s for s in log["streams"] if s["sensor"] == "mag" and not s["calibrated"]][0]
field = imucal.expected_field(float(sys.argv[2]), float(sys.argv[3]))["F_nT"] * 1e-5 if len(sys.argv) > 3 else None
result = imucal.calibrate_mag(mag["values"], field_gauss=field)
cal = result["calibrations"][0]
print("M =", cal["M"])
print("b =", cal["b"], "gauss")
print("residual rms", cal["residual"]["before"]["rms"], "->", cal["residual"]["after"]["rms"])
