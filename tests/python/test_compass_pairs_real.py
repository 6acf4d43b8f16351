"""The compass check on the real ArduPilot flight (Copter 3.3, three compasses), recomputed
independently: pymavlink reads MAG/MAG2/MAG3, CURR; each compass's calibration from imucal's JSON
is applied to the raw readings (the logged field with ArduPilot's correction, COMPASS_DIA*/ODI* and
the logged offsets, undone), and ArduPilot's three
figures (3-D angle, XY angle, XY length difference) between every pair of compasses, at the
nearest-in-time samples, must match the `compasses.pairs` imucal reports."""
import json
import math
import subprocess

import numpy as np
import pytest

from conftest import BATCH, shared

mavutil = pytest.importorskip("pymavlink.mavutil")


def soft_iron(params, sfx):  # ArduPilot's COMPASS_DIA*/ODI* matrix (all-zero diagonal counts as 1)
    d = [params.get(f"COMPASS_DIA{sfx}_{a}", 1.0) for a in "XYZ"]
    if not any(d):
        d = [1.0, 1.0, 1.0]
    o = [params.get(f"COMPASS_ODI{sfx}_{a}", 0.0) for a in "XYZ"]
    return np.array([[d[0], o[0], o[1]], [o[0], d[1], o[2]], [o[1], o[2], d[2]]])


def read_log(path):
    """Raw readings by ArduPilot's formula m = M·(raw + Ofs) + MOfs, so raw = M⁻¹(m − MOfs) − Ofs
    (COMPASS_SCALE is not in this log), with M from the log's PARM messages."""
    m = mavutil.mavlink_connection(path)
    cur, params, mags = [], {}, {"MAG": [], "MAG2": [], "MAG3": []}
    while True:
        x = m.recv_match(type=["PARM", "CURR", "MAG", "MAG2", "MAG3"])
        if x is None:
            return np.array(cur), {k: (np.array([t for t, _ in v]), np.array([r for _, r in v])) for k, v in mags.items()}
        t = x.get_type()
        if t == "PARM":
            params[x.Name] = x.Value
        elif t == "CURR":
            cur.append((x.TimeMS * 1e-3, x.Curr * 0.01))  # centiamperes in Copter 3.3
        else:
            M = soft_iron(params, t[3:])
            mo = np.array([getattr(x, f"MOfs{a}", 0) for a in "XYZ"], float)
            raw = np.linalg.solve(M, np.array([x.MagX, x.MagY, x.MagZ], float) - mo) - np.array([x.OfsX, x.OfsY, x.OfsZ], float)
            mags[t].append((x.TimeMS * 1e-3, raw / 1000))


def figures(a, b):
    xyz = np.degrees(np.arccos(np.clip(np.sum(a * b, 1) / np.linalg.norm(a, axis=1) / np.linalg.norm(b, axis=1), -1, 1)))
    a2, b2 = a[:, :2], b[:, :2]
    xy = np.degrees(np.arccos(np.clip(np.sum(a2 * b2, 1) / np.linalg.norm(a2, axis=1) / np.linalg.norm(b2, axis=1), -1, 1)))
    return xyz, xy, np.linalg.norm(a2 - b2, axis=1)


def test_pairwise_angles_match_an_independent_computation(tmp_path):
    path = shared("logs", "dataflash", "apm_copter_log171.bin")
    out = tmp_path / "r.json"
    subprocess.run([BATCH, "--sensors", "mag", "--json", str(out), path], check=True, capture_output=True)
    res = json.load(open(out))
    comp = res["compasses"]
    assert comp["reference"] == "wmm"
    assert comp["thresholds"]["max_xyz_angle_deg"] == 90 and comp["thresholds"]["max_xy_angle_deg"] == 60
    cur, mags = read_log(path)
    cal = {}
    for msg, inst in [("MAG", 0), ("MAG2", 1), ("MAG3", 2)]:
        c = next(c for c in res["calibrations"] if c["sensor"] == "mag" and c["instance"] == inst)
        M, b, lag = np.array(c["M"]), np.array(c["b"]), c["lag_s"]
        k = np.array(c["interference"]["per_unit"]) if c["interference"] else np.zeros(3)
        t, raw = mags[msg]
        cal[f"mag{inst}"] = (t, (raw + b) @ M.T + np.outer(np.interp(t - lag, cur[:, 0], cur[:, 1]), k))
    assert len(comp["pairs"]) == 3
    for p in comp["pairs"]:
        (ta, va), (tb, vb) = cal[p["a"]], cal[p["b"]]
        j = np.clip(np.searchsorted(tb, ta), 1, len(tb) - 1)
        j = np.where(np.abs(tb[j - 1] - ta) <= np.abs(tb[j] - ta), j - 1, j)
        keep = np.abs(tb[j] - ta) <= 0.05
        xyz, xy, dl = figures(va[keep], vb[j[keep]])
        fail = np.mean((xyz > 90) | (xy > 60) | (dl > 0.2))
        print(f"{p['a']} vs {p['b']}: angle median {np.median(xyz):.2f} (imucal {p['xyz_angle_deg']['median']:.2f}), "
              f"XY {np.median(xy):.2f} ({p['xy_angle_deg']['median']:.2f}), XY length {1000 * np.median(dl):.1f} mG "
              f"({1000 * p['xy_length_diff_gauss']['median']:.1f}), over a limit {100 * fail:.2f} % ({100 * p['fail_fraction']:.2f} %)")
        # imucal subsamples to at most 5000 pairs; medians and 95 % points agree to a tenth of a degree or so.
        assert p["xyz_angle_deg"]["median"] == pytest.approx(np.median(xyz), abs=0.2 + 0.03 * np.median(xyz))
        assert p["xy_angle_deg"]["median"] == pytest.approx(np.median(xy), abs=0.2 + 0.03 * np.median(xy))
        assert p["xyz_angle_deg"]["p95"] == pytest.approx(np.percentile(xyz, 95), abs=0.5 + 0.05 * np.percentile(xyz, 95))
        assert p["xy_length_diff_gauss"]["median"] == pytest.approx(np.median(dl), abs=0.002 + 0.05 * np.median(dl))
        assert p["fail_fraction"] == pytest.approx(fail, abs=0.01)
        assert p["consistent"] == (fail <= 0.05)
    # Every compass is ranked, the priorities are a permutation of 1..trusted.
    ranks = sorted(r["priority"] for r in comp["ranking"] if r["trusted"])
    assert ranks == list(range(1, len(ranks) + 1))
