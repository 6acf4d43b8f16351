"""The Python module `imucal` (pybind11): synthetic data with known errors, logs against
pyulog, the field against pygeomag, and a session fed a recording / talking MAVLink that
pymavlink decodes."""
import os
import subprocess

import numpy as np
import pytest

import imucal
from conftest import shared
from geo_truth import normal_gravity
from test_logs import ulog_expected

SIM = os.environ.get("IMUCAL_SIM", os.path.join(os.path.dirname(__file__), "..", "..", "build", "tools", "imucal-sim", "imucal-sim"))


def random_rotations(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
                     np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
                     np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)


def test_calibrate_mag_recovers_known_errors():
    rng = np.random.default_rng(7)
    E = np.array([[0.05, 0.02, -0.01], [0.02, -0.03, 0.015], [-0.01, 0.015, 0.04]])
    b = np.array([0.1, -0.2, 0.05])
    F = 0.48
    field = np.einsum("nij,j->ni", random_rotations(rng, 4000), np.array([0.2, 0.0, 0.436]) * F / np.hypot(0.2, 0.436))
    raw = np.linalg.solve(np.eye(3) + E, field.T).T - b + rng.normal(0, 0.002, field.shape)
    r = imucal.calibrate_mag(raw, field_gauss=F)
    c = r["calibrations"][0]
    truth = {"exx": E[0, 0], "eyy": E[1, 1], "ezz": E[2, 2], "exy": E[0, 1], "exz": E[0, 2], "eyz": E[1, 2],
             "bx": b[0], "by": b[1], "bz": b[2]}
    for k, v in truth.items():
        assert abs(c["params"][k] - v) <= 4 * c["sigma"][k], k
    assert np.allclose(np.array(c["M"]), np.eye(3) + E, atol=1e-3)
    assert c["target"]["value"] == F and c["target"]["source"] == "user"


def test_calibrate_accel_points_recovers_known_errors():
    rng = np.random.default_rng(3)
    s, b = np.array([0.01, -0.02, 0.015]), np.array([0.2, -0.1, 0.3])
    dirs = rng.normal(size=(24, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    g = 9.80665
    pts = dirs * g / (1 + s) - b + rng.normal(0, 1e-3, dirs.shape)
    c = imucal.calibrate_accel_points(pts)["calibrations"][0]
    for k, v in {"sx": s[0], "sy": s[1], "sz": s[2], "bx": b[0], "by": b[1], "bz": b[2]}.items():
        assert abs(c["params"][k] - v) <= 4 * c["sigma"][k] + 1e-12, k


def test_bad_arrays_raise_imucal_error():
    with pytest.raises(imucal.Error, match=r"\(N, 3\)"):
        imucal.calibrate_mag(np.zeros((10, 2)))
    with pytest.raises(imucal.Error):
        imucal.calibrate_accel_points(np.zeros((3, 3)))  # three points cannot determine six parameters
    with pytest.raises(imucal.Error, match="t_us"):
        imucal.calibrate_accel(np.arange(5, dtype=np.int64), np.zeros((6, 3)))
    with pytest.raises(imucal.Error):
        imucal.read_log("/nonexistent.ulg")


def test_read_log_matches_pyulog():
    path = shared("logs", "ulog", "px4_cubeorange_small.ulg")
    log = imucal.read_log(path)
    _, expected = ulog_expected(path)
    assert log["format"] == "ulog"
    matched = 0
    for st in log["streams"]:
        key = (st["sensor"], st["source"], st["source_instance"])
        if key not in expected:
            continue
        t, v = expected[key]
        assert np.array_equal(st["t_us"], t), key
        assert np.array_equal(st["values"], v.astype(np.float64)), key
        matched += 1
    assert matched >= 3
    assert "CAL_ACC0_ID" in log["params"]


def test_expected_field_matches_pygeomag():
    from geo_truth import field_ned_nT
    f = imucal.expected_field(47.4, 8.5, 400.0, "2026-07-01")
    x, y, z = field_ned_nT(47.4, 8.5, 400.0, f["year"])
    assert f["X_nT"] == pytest.approx(x, abs=0.1) and f["Z_nT"] == pytest.approx(z, abs=0.1)
    assert f["g_mps2"] == pytest.approx(normal_gravity(47.4, 400.0), abs=2e-4)


def test_session_fed_a_recording(tmp_path):
    tlog, truth_path = tmp_path / "sim.tlog", tmp_path / "truth.json"
    subprocess.run([SIM, "--tlog", "-o", str(tlog), "--truth", str(truth_path)], check=True, capture_output=True)
    import json
    truth = json.load(open(truth_path))
    data = tlog.read_bytes()
    s = imucal.Session(talk=False)
    pos, phases = 0, set()
    while pos + 10 <= len(data):
        t = int.from_bytes(data[pos:pos + 8], "big")
        n = 12 + data[pos + 9] if data[pos + 8] == 0xFD else 8 + data[pos + 9]
        s.feed(data[pos + 8:pos + 8 + n], t)
        s.poll(t)
        pos += 8 + n
        if pos % 200 == 0:
            phases.add(s.snapshot()["phase"])
    snap = s.snapshot()
    assert {"accelerometer", "magnetometer"} <= phases | {snap["phase"]}
    assert all(p["done"] for p in snap["poses"])
    r = s.finish()
    acc = [c for c in r["calibrations"] if c["sensor"] == "accel"][0]
    assert np.allclose(acc["b"], truth["accel"]["b"], atol=0.05)  # diag_k on a slightly misaligned truth
    assert "CAL_ACC0_XOFF" in s.export("px4")
    assert set(s.parameters()) >= {"CAL_ACC0_XOFF", "CAL_MAG0_XOFF"}
    with pytest.raises(imucal.Error, match="no vehicle"):
        s.write()


def test_live_session_speaks_mavlink_pymavlink_understands():
    from pymavlink.dialects.v20 import common as mav2
    s = imucal.Session()
    out = s.poll(1_000_000)
    msgs = mav2.MAVLink(None).parse_buffer(out)
    assert msgs and msgs[0].get_type() == "HEARTBEAT" and msgs[0].type == 6  # a ground station
    # A PX4 heartbeat in: it asks for SCALED_IMU and the parameter list.
    px4 = mav2.MAVLink(None, srcSystem=1, srcComponent=1)
    s.feed(px4.heartbeat_encode(2, 12, 0x81, 0, 3).pack(px4), 1_100_000)
    msgs = mav2.MAVLink(None).parse_buffer(s.poll(1_200_000)) or []
    kinds = [m.get_type() for m in msgs]
    assert "PARAM_REQUEST_LIST" in kinds
    assert any(m.get_type() == "COMMAND_LONG" and m.command == 511 and int(m.param1) == 26 for m in msgs)
    assert s.snapshot()["firmware"] == "px4"


def mag_sphere(rng, n, E, b, F, sigma=0.002):
    field = np.einsum("nij,j->ni", random_rotations(rng, n), np.array([0.2, 0.0, 0.436]) * F / np.hypot(0.2, 0.436))
    return np.linalg.solve(np.eye(3) + E, field.T).T - b + rng.normal(0, sigma, field.shape)


def test_results_carry_quality():
    rng = np.random.default_rng(5)
    E = np.diag([0.05, -0.03, 0.02])
    raw = mag_sphere(rng, 4000, E, np.array([0.1, -0.2, 0.05]), 0.48)
    q = imucal.calibrate_mag(raw, field_gauss=0.48)["calibrations"][0]["quality"]
    assert q["coverage"]["gaps_pct"] < 15  # uniform over the sphere
    assert q["heading_error_deg"] > 0 and "PX4 would accept" in q["verdict"]
    dirs = np.vstack([np.eye(3), -np.eye(3), rng.normal(size=(12, 3))])  # every face, and more
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    qa = imucal.calibrate_accel_points(dirs * 9.80665 + rng.normal(0, 1e-3, dirs.shape))["calibrations"][0]["quality"]
    assert sorted(f.split()[0] for f in qa["faces_covered"]) == sorted(["+x", "-x", "+y", "-y", "+z", "-z"])
    assert qa["tilt_error_deg"] > 0 and qa["verdict"]


def test_calibrate_mag_takes_a_unit():
    rng = np.random.default_rng(9)
    b = np.array([0.1, -0.2, 0.05])
    raw = mag_sphere(rng, 3000, np.diag([0.04, -0.02, 0.01]), b, 0.5)
    ref = imucal.calibrate_mag(raw, field_gauss=0.5)["calibrations"][0]
    for unit, per_gauss in (("mG", 1000), ("uT", 100), ("nT", 1e5)):
        c = imucal.calibrate_mag(raw * per_gauss, field_gauss=0.5, unit=unit)["calibrations"][0]
        assert c["raw_unit"] == "gauss"
        assert np.allclose(c["b"], ref["b"], atol=1e-9) and np.allclose(c["b"], b, atol=2e-3), unit
    with pytest.raises(imucal.Error, match="unknown magnetometer unit"):
        imucal.calibrate_mag(raw, unit="furlong")


def test_export_from_a_standalone_result():
    """The PX4 and ArduPilot files of a calibrate_mag() result, applied with each firmware's own
    formula (written here), give the calibrated vectors."""
    rng = np.random.default_rng(2)
    E = np.array([[0.05, 0.02, -0.01], [0.02, -0.03, 0.015], [-0.01, 0.015, 0.04]])
    raw = mag_sphere(rng, 4000, E, np.array([0.1, -0.2, 0.05]), 0.48)
    r = imucal.calibrate_mag(raw, field_gauss=0.48)
    c = r["calibrations"][0]
    want = (np.array(c["M"]) @ (raw + np.array(c["b"])).T).T
    p = {}
    for line in imucal.export(r, "px4").splitlines():
        if not line.startswith("#"):
            f = line.split("\t")
            p[f[2]] = float(f[3])
    S = np.array([[p["CAL_MAG0_XSCALE"], p["CAL_MAG0_XODIAG"], p["CAL_MAG0_YODIAG"]],
                  [p["CAL_MAG0_XODIAG"], p["CAL_MAG0_YSCALE"], p["CAL_MAG0_ZODIAG"]],
                  [p["CAL_MAG0_YODIAG"], p["CAL_MAG0_ZODIAG"], p["CAL_MAG0_ZSCALE"]]])
    off = np.array([p[f"CAL_MAG0_{a}OFF"] for a in "XYZ"])
    assert np.allclose((S @ (raw - off).T).T, want, rtol=1e-6, atol=1e-7)  # PX4: m = S (raw - OFF)
    ap = dict(line.split(",") for line in imucal.export(r, "ardupilot").splitlines() if not line.startswith("#"))
    ap = {k: float(v) for k, v in ap.items()}
    M = np.array([[ap["COMPASS_DIA_X"], ap["COMPASS_ODI_X"], ap["COMPASS_ODI_Y"]],
                  [ap["COMPASS_ODI_X"], ap["COMPASS_DIA_Y"], ap["COMPASS_ODI_Z"]],
                  [ap["COMPASS_ODI_Y"], ap["COMPASS_ODI_Z"], ap["COMPASS_DIA_Z"]]])
    ofs = np.array([ap[f"COMPASS_OFS_{a}"] for a in "XYZ"])
    got = (M @ (ap["COMPASS_SCALE"] * (raw * 1000 + ofs)).T).T / 1000  # ArduPilot, mGauss
    assert np.allclose(got, want, rtol=1e-6, atol=1e-6)
    with pytest.raises(imucal.Error, match="calibrations"):
        imucal.export({"input": "x"}, "px4")


def test_float_seconds_are_refused_as_t_us():
    t_s = np.arange(600) * 0.01
    with pytest.raises(imucal.Error, match=r"integer microseconds.*float64"):
        imucal.calibrate_accel(t_s, np.tile([0.0, 0.0, -9.8], (600, 1)))
    with pytest.raises(imucal.Error, match="integer microseconds"):
        imucal.calibrate_accel(list(t_s), np.tile([0.0, 0.0, -9.8], (600, 1)))


def test_session_link_calls_have_named_documented_arguments():
    for name, args in (("link_lost", "why: str, now_us: int"), ("link_restored", "what: str, now_us: int")):
        doc = getattr(imucal.Session, name).__doc__
        assert args in doc and "microseconds" in doc, doc
    s = imucal.Session(talk=False)
    s.link_lost(why="unplugged", now_us=1_000_000)
    s.link_restored(what="/dev/ttyACM0", now_us=2_000_000)
