#!/usr/bin/env python3
"""A 10^6-row magnetometer CSV read and fitted with an ellipsoid: imucal-batch beside a scipy
Levenberg-Marquardt fit written here, both whole processes (start to exit), best of N, in the
same run so that the ratio never mixes machines or loads. Prints figures only.

    .venv/bin/python bench/csv_ellipsoid_vs_scipy.py [--build build] [--runs 3] [--rows 1000000]

imucal:    imucal-batch -q --sensors mag --solver ellipsoid_lsq FILE (reads every row, fits,
           judges coverage and residuals: the whole calibration).
reference: `python3 THIS --scipy FILE`: numpy.loadtxt of the t,mx,my,mz columns, then
           scipy.optimize.least_squares(method='lm') of |M (x + b)| - 1 over every sample, M
           symmetric (9 parameters, as imucal's ellipsoid model), from the centroid start.
The CSV is imucal-sim's (t,ax..az,gx..gz,mx..mz); needs numpy and scipy (bench/requirements.txt).
"""
import argparse
import os
import resource
import subprocess
import sys
import time

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def scipy_fit(path):
    import numpy as np
    from scipy.optimize import least_squares

    x = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(7, 8, 9))
    scale = np.linalg.norm(x, axis=1).mean()  # normalised as imucal does without a WMM target
    x = x / scale

    def residual(p):
        m = np.array([[1 + p[0], p[3], p[4]], [p[3], 1 + p[1], p[5]], [p[4], p[5], 1 + p[2]]])
        return np.linalg.norm((x + p[6:9]) @ m.T, axis=1) - 1.0

    def jacobian(p):
        m = np.array([[1 + p[0], p[3], p[4]], [p[3], 1 + p[1], p[5]], [p[4], p[5], 1 + p[2]]])
        xb = x + p[6:9]
        y = xb @ m.T
        u = y / np.linalg.norm(y, axis=1)[:, None]
        j = np.empty((len(x), 9))
        j[:, 0], j[:, 1], j[:, 2] = u[:, 0] * xb[:, 0], u[:, 1] * xb[:, 1], u[:, 2] * xb[:, 2]
        j[:, 3] = u[:, 0] * xb[:, 1] + u[:, 1] * xb[:, 0]
        j[:, 4] = u[:, 0] * xb[:, 2] + u[:, 2] * xb[:, 0]
        j[:, 5] = u[:, 1] * xb[:, 2] + u[:, 2] * xb[:, 1]
        j[:, 6:9] = u @ m
        return j

    p0 = np.zeros(9)
    p0[6:9] = -x.mean(axis=0)
    r = least_squares(residual, p0, jac=jacobian, method="lm")
    print("scipy lm: %d samples, %d evaluations, cost %.6g, b = %s gauss" % (len(x), r.nfev, r.cost, r.x[6:9] * scale))


def best_ms(cmd, runs):
    """Best wall time and the CPU time (user + sys) of that run, ms: under load the wall time of a
    two-threaded process suffers more than a one-threaded one's, the CPU time much less."""
    best = None
    for _ in range(runs):
        r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
        dt = (time.perf_counter() - t0) * 1000
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime) * 1000
        best = (dt, cpu) if best is None or dt < best[0] else best
    return best


def main():
    if len(sys.argv) == 3 and sys.argv[1] == "--scipy":
        scipy_fit(sys.argv[2])
        return
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--rows", type=int, default=1000000)
    a = ap.parse_args()
    batch = os.path.join(a.build, "tools", "imucal-batch", "imucal-batch")
    data = os.path.join(a.build, "bench-data")
    os.makedirs(data, exist_ok=True)
    csv = os.path.join(data, "rows1e6.csv" if a.rows == 1000000 else f"rows{a.rows}.csv")
    if not os.path.exists(csv):
        subprocess.run([os.path.join(a.build, "tools", "imucal-sim", "imucal-sim"), "-o", csv, "--rows", str(a.rows),
                        "--seed", "3"], check=True, capture_output=True)
    mb = os.path.getsize(csv) / 1e6
    ours = best_ms([batch, "-q", "--sensors", "mag", "--solver", "ellipsoid_lsq", csv], a.runs)
    theirs = best_ms([sys.executable, os.path.abspath(__file__), "--scipy", csv], max(1, min(a.runs, 2)))
    load = os.getloadavg()
    print(f"{os.path.basename(csv)} ({mb:.0f} MB, {a.rows} rows), best of {a.runs} (scipy best of {max(1, min(a.runs, 2))}), "
          f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"  imucal-batch --sensors mag --solver ellipsoid_lsq  {ours[0]:8.0f} ms wall {ours[1]:8.0f} ms CPU")
    print(f"  numpy.loadtxt + scipy least_squares(method='lm')   {theirs[0]:8.0f} ms wall {theirs[1]:8.0f} ms CPU")
    print(f"  ratio {theirs[0] / ours[0]:.1f}x wall, {theirs[1] / ours[1]:.1f}x CPU")


if __name__ == "__main__":
    main()
