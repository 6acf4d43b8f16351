"""The module's long calls release the GIL: another Python thread makes progress while one of
them runs. With the GIL held no Python code can run during the call, so no progress is seen
inside it; only the call's duration is measured, never asserted."""
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import imucal
from test_module import SIM

MIN_CALL_S = 0.1  # margins of a quarter of the call dwarf the 1 ms switch interval set below


def progress_inside(call):
    """Runs call() in a thread while this thread counts. Returns the count stamps that fall in
    the middle half of the call (well clear of the switches around it) and the call's time."""
    box, done = {}, threading.Event()

    def work():
        box["t0"] = time.perf_counter()
        box["result"] = call()
        box["t1"] = time.perf_counter()
        done.set()

    stamps, counter = [], 0
    old = sys.getswitchinterval()
    sys.setswitchinterval(0.001)
    try:
        t = threading.Thread(target=work)
        t.start()
        while not done.is_set():
            counter += 1
            if counter % 1000 == 0:
                stamps.append(time.perf_counter())
        t.join()
    finally:
        sys.setswitchinterval(old)
    d = box["t1"] - box["t0"]
    inside = [s for s in stamps if box["t0"] + d / 4 < s < box["t1"] - d / 4]
    return len(inside), d, box["result"]


def long_enough(make_call, size):
    """Doubles the input until one call takes MIN_CALL_S; returns that call's progress."""
    for _ in range(6):
        inside, d, result = progress_inside(make_call(size))
        if d >= MIN_CALL_S:
            return inside, d, result
        size *= 2
    pytest.fail(f"the call never took {MIN_CALL_S} s (last {d:.3f} s): the test cannot see the GIL")


@pytest.fixture(scope="module")
def big_csv(tmp_path_factory):
    cache = {}

    def make(rows):
        if rows not in cache:
            path = tmp_path_factory.mktemp("gil") / f"rows{rows}.csv"
            subprocess.run([SIM, "--out", str(path), "--rows", str(rows), "--seed", "3"], check=True, capture_output=True)
            cache[rows] = str(path)
        return cache[rows]

    return make


def assert_released(inside, d, what):
    assert inside >= 10, f"{what}: no other thread ran during the {d:.3f} s call (the GIL was held)"


def test_read_log_releases_the_gil(big_csv):
    def make(rows):
        path = big_csv(rows)  # written before the call, not inside it
        return lambda: imucal.read_log(path)

    inside, d, log = long_enough(make, 400_000)
    assert_released(inside, d, "read_log")
    assert {s["sensor"] for s in log["streams"]} == {"accel", "gyro", "mag"}


def test_calibrate_file_releases_the_gil(big_csv):
    def make(rows):
        path = big_csv(rows)
        return lambda: imucal.calibrate_file(path, sensors=["mag"])

    inside, d, r = long_enough(make, 200_000)
    assert_released(inside, d, "calibrate_file")
    assert r["calibrations"][0]["sensor"] == "mag"


def test_calibrate_mag_releases_the_gil():
    rng = np.random.default_rng(1)

    def make(n):
        u = rng.normal(size=(n, 3))
        v = 0.5 * u / np.linalg.norm(u, axis=1, keepdims=True) * [1.1, 0.9, 1.0] + [0.1, -0.2, 0.05]
        v += rng.normal(scale=0.002, size=v.shape)
        return lambda: imucal.calibrate_mag(v, field_gauss=0.5)

    inside, d, r = long_enough(make, 200_000)
    assert_released(inside, d, "calibrate_mag")
    assert r["calibrations"][0]["b"] == pytest.approx([-0.1, 0.2, -0.05], abs=0.01)


def test_calibrate_accel_releases_the_gil(big_csv):
    def make(rows):
        log = imucal.read_log(big_csv(rows))
        s = {x["sensor"]: x for x in log["streams"]}
        return lambda: imucal.calibrate_accel(s["accel"]["t_us"], s["accel"]["values"], s["gyro"]["values"])

    inside, d, r = long_enough(make, 400_000)
    assert_released(inside, d, "calibrate_accel")
    assert r["calibrations"][0]["sensor"] == "accel"


def replay(session, data):
    pos = 0
    while pos + 10 <= len(data):  # as examples/python/session_replay.py: 8-byte time, one frame
        t_us = int.from_bytes(data[pos:pos + 8], "big")
        n = 12 + data[pos + 9] + (13 if data[pos + 10] & 1 else 0) if data[pos + 8] == 0xFD else 8 + data[pos + 9]
        session.feed(data[pos + 8:pos + 8 + n], t_us)
        session.poll(t_us)
        pos += 8 + n
    return session.finish()


def test_threads_share_one_session_safely(tmp_path):
    """Session calls no longer hold the GIL, so the session locks itself: threads drawing
    snapshots while another feeds it change nothing in the result."""
    tlog = tmp_path / "sim.tlog"
    subprocess.run([SIM, "--tlog", "-o", str(tlog), "--seed", "2"], check=True, capture_output=True)
    data = tlog.read_bytes()
    alone = replay(imucal.Session(talk=False), data)
    s = imucal.Session(talk=False)
    stop, seen = threading.Event(), []

    def screen():
        while not stop.is_set():
            seen.append(s.snapshot()["phase"])

    threads = [threading.Thread(target=screen) for _ in range(2)]
    for t in threads:
        t.start()
    try:
        shared = replay(s, data)
    finally:
        stop.set()
        for t in threads:
            t.join()
    assert len(seen) > 10
    assert [(c["sensor"], c["M"], c["b"]) for c in shared["calibrations"]] == \
        [(c["sensor"], c["M"], c["b"]) for c in alone["calibrations"]]
