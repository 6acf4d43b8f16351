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
