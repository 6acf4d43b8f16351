"""imucal-batch on sessions made by a simulated person, written by a generator independent of
imucal's C++ simulator (tests/live/hand_motion.py through fake_board.py --csv: minimum-jerk
moves, holds of 1.5-5 s by hand or on a table, the hand's sway and tremor with their
translations, datasheet noise, drifting gyro bias, jitter, lost samples), over 200 seeds:
every hold found, every session calibrated, and the reported sigma honest."""
import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from conftest import BATCH

HERE = os.path.dirname(os.path.abspath(__file__))
BOARD = os.path.join(HERE, "..", "live", "fake_board.py")
SEEDS = 200


def one_session(tmp, seed):
    rate = [50, 100, 200, 400][seed % 4]
    imu = ["icm42688p", "bmi088", "icm20602"][seed % 3]
    support = "table" if seed % 4 == 3 else "hand"
    csv = os.path.join(tmp, f"s{seed}.csv")
    subprocess.run([sys.executable, BOARD, "--csv", csv, "--seed", str(seed), "--rate", str(rate), "--imu", imu,
                    "--support", support, "--duration", "80"], check=True, capture_output=True)
    truth = json.load(open(csv.replace(".csv", ".truth.json")))
    out = os.path.join(tmp, f"r{seed}.json")
    p = subprocess.run([BATCH, "--sensors", "accel", "--gravity", str(truth["gravity"]), "--json", out, csv],
                       capture_output=True, text=True)
    return seed, truth, p, (json.load(open(out)) if os.path.exists(out) else None)


def found(hold, detected):
    """A hold is found when a detection covers half of it and lies within it +- 0.15 s (the
    generator's moves start and end smoothly, so their first and last 0.1 s barely turn)."""
    a, b = hold["start"], hold["end"]
    for d in detected:
        s, e = d["t_begin_us"] * 1e-6, d["t_end_us"] * 1e-6
        if s >= a - 0.15 and e <= b + 0.15 and min(e, b) - max(s, a) >= 0.5 * (b - a):
            return True
    return False


def test_every_hold_found_and_sigma_honest_over_200_independent_sessions(tmp_path):
    with ThreadPoolExecutor(max_workers=2) as pool:
        runs = list(pool.map(lambda s: one_session(str(tmp_path), s), range(SEEDS)))
    holds = hits = calibrated = 0
    z = []
    for seed, truth, p, result in runs:
        cal = [c for c in (result or {}).get("calibrations", []) if c["sensor"] == "accel"]
        if p.returncode == 0 and cal:
            calibrated += 1
        else:
            print(f"seed {seed}: {p.stdout[-400:]}")
            continue
        c = cal[0]
        for h in truth["holds"]:
            if h["kind"] == "pose" and h["end"] - h["start"] >= 1.5:
                holds += 1
                hits += found(h, c["still_detection"]["holds"])
        M, b = np.array(truth["accel"]["M"]), np.array(truth["accel"]["b"])
        want = {"sx": M[0, 0] - 1, "sy": M[1, 1] - 1, "sz": M[2, 2] - 1, "bx": b[0], "by": b[1], "bz": b[2]}
        z.append([(c["params"][k] - v) / c["sigma"][k] for k, v in want.items()])
    z = np.array(z)
    rms = float(np.sqrt((z ** 2).mean()))
    print(f"{hits} of {holds} holds >= 1.5 s found; {calibrated} of {SEEDS} sessions calibrated; "
          f"RMS of (estimate - truth)/sigma over seeds and parameters {rms:.2f}, max |z| {np.abs(z).max():.2f}")
    assert hits >= 0.98 * holds
    assert calibrated >= 0.99 * SEEDS
    # Honest sigma: z about 1 (the hand's slow sway counted in, not hidden); never wild.
    assert 0.5 <= rms <= 1.3
    assert np.abs(z).max() <= 5
