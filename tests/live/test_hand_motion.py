"""The hand-motion model behind fake_board.py --motion hand and its offline CSV sessions (no imucal
binary needed): the gyro is the attitude's derivative, the specific force carries the hand's
acceleration, minimum-jerk moves start and end at rest, holds and moves last what they should,
noise matches the datasheets, tremor and sway have a person's size, the tumble covers the sphere,
follow mode waits for the session, and the board streams it over MAVLink."""
import json
import math
import os
import select
import subprocess
import sys
import time

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import hand_motion as hm  # noqa: E402

DEG = math.pi / 180


def integrate(C0, t, omega):
    """Attitude from the body rate: dC/dt = -[ω]x C, one exponential step per interval."""
    C = C0.copy()
    for k in range(len(t) - 1):
        w = 0.5 * (omega[k] + omega[k + 1])
        C = hm.exp_so3(-w * (t[k + 1] - t[k])) @ C
    return C


def deg(x):
    return float(np.degrees(x))


# ---- kinematics ---------------------------------------------------------------------------
@pytest.mark.parametrize("support", ["hand", "table"])
def test_gyro_is_the_derivative_of_the_attitude(support):
    m = hm.HandMotion(5, hm.HandConfig(support=support))
    rng = np.random.default_rng(0)
    for t in rng.uniform(0, m.first_cycle_end(), 200):
        h = 1e-5
        C, w, _ = m.state(t)
        Cp, _, _ = m.state(t + h)
        Cm, _, _ = m.state(t - h)
        W = -((Cp - Cm) / (2 * h)) @ C.T  # = [ω]x
        w_fd = np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2
        assert np.linalg.norm(w_fd - w) < 1e-5 + 1e-6 * np.linalg.norm(w), (t, w, w_fd)


@pytest.mark.parametrize("support", ["hand", "table"])
def test_integrated_gyro_follows_the_attitude_over_each_move(support):
    """The recorded gyro, bias removed, integrated over a move lands on the attitude (< 0.05 deg)."""
    rec = hm.generate(7, rate_hz=1000.0, support=support, drop_rate=0.0, jitter_s=0.0, duration=40.0)
    moves = rec.truth["moves"]
    assert len(moves) >= 5
    worst = 0.0
    for t0, t1 in moves:
        sel = (rec.t_true >= t0 - 0.05) & (rec.t_true <= t1 + 0.05)
        t, idx = rec.t_true[sel], np.nonzero(sel)[0]
        C = integrate(rec.C[idx[0]], t, rec.gyro[sel] - rec.bias[sel])
        err = deg(hm.angle_between(C, rec.C[idx[-1]]))
        turned = deg(hm.angle_between(rec.C[idx[0]], rec.C[idx[-1]]))
        assert turned > 1.0
        worst = max(worst, err)
    assert worst < 0.05, worst


def test_integrated_gyro_follows_the_tumble():
    rec = hm.generate(2, rate_hz=1000.0, drop_rate=0.0, jitter_s=0.0, tumble_s=30.0)
    t0, t1 = rec.truth["tumbles"][0]
    sel = (rec.t_true >= t0) & (rec.t_true <= t0 + 10)
    idx = np.nonzero(sel)[0]
    C = integrate(rec.C[idx[0]], rec.t_true[sel], rec.gyro[sel] - rec.bias[sel])
    assert deg(hm.angle_between(C, rec.C[idx[-1]])) < 0.05
    assert deg(hm.angle_between(rec.C[idx[0]], rec.C[idx[-1]])) > 30


def test_min_jerk_profile_starts_and_ends_at_rest():
    s, d1, d2 = hm.min_jerk(np.array([0.0, 1.0]))
    assert s.tolist() == [0.0, 1.0] and np.allclose(d1, 0) and np.allclose(d2, 0)
    x = np.linspace(0, 1, 100001)
    s, d1, d2 = hm.min_jerk(x)
    assert np.allclose(np.gradient(s, x), d1, atol=1e-6) and np.allclose(np.gradient(d1, x), d2, atol=1e-3)
    assert d1.max() == pytest.approx(1.875)  # peak rate 1.875 × angle / T
    # On a table nothing else moves the board: the rate and angular acceleration of every move
    # start and end at zero, and the rate follows the profile along its axis.
    m = hm.HandMotion(11, hm.HandConfig(support="table"))
    for seg in [s for s in m.segments if s.kind == "move"]:
        T = seg.t1 - seg.t0
        for t in (seg.t0, seg.t1):
            _, w, _ = m.state(t)
            h = 1e-6  # rate ∝ (t - t0)² near an end, so a finite difference of it is O(h)
            alpha = (m.state(t + h)[1] - m.state(t - h)[1]) / (2 * h)
            assert np.linalg.norm(w) < 1e-9 and np.linalg.norm(alpha) < 1e-5
        _, w, _, _ = seg.base(np.array([seg.t0 + T / 2]))  # mid-move the hand (and its tremor) holds it
        assert np.linalg.norm(w) == pytest.approx(1.875 * np.linalg.norm(seg.data["phi"]) / T, rel=1e-9)
        assert 0.8 <= T <= 2.5


def test_specific_force_carries_the_hand_acceleration():
    m = hm.HandMotion(4)
    t = np.arange(3.0, 40.0, 1e-3)
    C, w, a, p = m.state(t, with_position=True)
    a_fd = np.gradient(np.gradient(p, t, axis=0), t, axis=0)
    inner = slice(5, -5)
    assert np.abs(a_fd[inner] - a[inner]).max() < 0.02 * np.abs(a).max() + 1e-3
    # a few cm of translation per move, up to a couple of m/s² at most
    for t0, t1 in m.moves(until=40):
        _, _, _, pa = m.state(t0, with_position=True)
        _, _, _, pb = m.state(t1, with_position=True)
        assert 0.002 < np.linalg.norm(pb - pa) < 0.1
    assert 0.05 < np.abs(a).max() < 5
    f = m.specific_force(t)
    g = np.array([0, 0, hm.G0])
    assert np.allclose(f, (C @ (a - g)[..., None])[..., 0])
    # still and level on the table at boot: exactly (0, 0, -g)
    assert np.allclose(m.specific_force(1.0), [0, 0, -hm.G0])


# ---- the course ---------------------------------------------------------------------------
@pytest.mark.parametrize("seed", range(6))
def test_ten_course_poses_then_the_tumble_with_drawn_durations(seed):
    m = hm.HandMotion(seed)
    holds = m.holds(until=m.first_cycle_end())
    assert holds[0]["kind"] == "rest" and holds[0]["start"] == 0.0
    poses = [h for h in holds if h["kind"] == "pose"]
    assert [h["pose"] for h in poses] == hm.COURSE_NAMES
    for h in poses:
        assert 1.5 <= h["end"] - h["start"] <= 5.0
        assert h["tilt_error_deg"] <= 3.0 + 1e-9
        assert np.dot(h["direction"], h["nominal"]) > math.cos(3.01 * DEG)
    for t0, t1 in m.moves(until=m.first_cycle_end()):
        assert 0.8 <= t1 - t0 <= 2.5
    (tumble,) = m.tumbles(until=m.first_cycle_end())
    assert tumble[0] == pytest.approx(poses[-1]["end"]) and tumble[1] - tumble[0] == pytest.approx(100.0)
    # the attitude over a held pose stays within a fraction of a degree of the truth
    for h in poses:
        t = np.linspace(h["start"], h["end"], 50)
        C, _, _ = m.state(t)
        dirs = C @ hm.UP
        assert (np.degrees(np.arccos(np.clip(dirs @ np.array(h["direction"]), -1, 1))) < 0.5).all()


def test_hold_options():
    m = hm.HandMotion(1, hm.HandConfig(hold_s=2.0))
    assert {round(h["end"] - h["start"], 9) for h in m.holds(include_rest=False)} == {2.0}
    m = hm.HandMotion(1, hm.HandConfig(hold_range=(3.0, 3.5)))
    assert all(3.0 <= h["end"] - h["start"] <= 3.5 for h in m.holds(include_rest=False))
    durations = [h["end"] - h["start"] for s in range(20) for h in hm.HandMotion(s).holds(include_rest=False)]
    assert min(durations) < 1.8 and max(durations) > 4.7  # the whole range is drawn


def test_the_course_repeats_after_the_tumble():
    m = hm.HandMotion(3)
    end = m.first_cycle_end()
    m.state(end + 60)
    second = [h for h in m.holds() if h.get("cycle") == 2]
    assert second and second[0]["pose"] == "up" and second[0]["start"] > end


# ---- sensors ------------------------------------------------------------------------------
@pytest.mark.parametrize("imu", sorted(hm.IMU_SPECS))
@pytest.mark.parametrize("rate", [50.0, 200.0, 1000.0])
def test_noise_per_axis_matches_the_datasheet_over_a_long_table_hold(imu, rate):
    mag = {"icm42688p": "ist8310", "bmi088": "rm3100", "icm20602": "lis3mdl"}[imu]
    rec = hm.generate(9, duration=70.0, rate_hz=rate, imu=imu, mag=mag, support="table", hold_s=60.0,
                      drop_rate=0.0, jitter_s=0.0)
    hold = [h for h in rec.truth["holds"] if h["kind"] == "pose"][0]
    sel = (rec.t_true > hold["start"]) & (rec.t_true < hold["end"])
    assert sel.sum() > 40 * rate
    spec, mspec = hm.IMU_SPECS[imu], hm.MAG_SPECS[mag]
    bw = rate / 2
    want_a = np.array(spec.accel_ug_rthz) * 1e-6 * hm.G0 * math.sqrt(bw)
    want_g = np.array(spec.gyro_dps_rthz) * DEG * math.sqrt(bw)
    want_m = np.array(mspec.rms_ut) * 0.01
    got_a = rec.accel[sel].std(axis=0)
    got_g = (rec.gyro[sel] - rec.bias[sel]).std(axis=0)  # the bias drifts: remove its track
    got_m = rec.mag[sel].std(axis=0)
    for got, want in ((got_a, want_a), (got_g, want_g), (got_m, want_m)):
        assert np.all(np.abs(got / want - 1) < 0.10), (got, want)
    assert rec.truth["imu"]["accel_sigma"] == pytest.approx(want_a.tolist())
    # a table hold is still: the raw accel averages to the gravity direction held
    mean = rec.accel[sel].mean(axis=0)
    assert np.linalg.norm(mean) == pytest.approx(hm.G0, abs=1e-3)


def test_gyro_bias_is_drawn_per_seed_and_drifts_slowly():
    b = np.array([hm.SensorModel(seed=s).bias0 for s in range(300)])
    assert np.abs(b).max() <= 0.05 and np.abs(b).max() > 0.045 and abs(b.mean()) < 0.005
    sens = hm.SensorModel(seed=1)
    t = np.arange(0, 200, 0.01)
    track = sens.gyro_bias_track(t)
    assert np.allclose(track[0], sens.bias0)
    drift = np.abs(track[-1] - track[0])
    assert drift.max() < 5 * 1e-4 * math.sqrt(200)  # random walk of 1e-4 rad/s/√s
    ends = np.array([hm.SensorModel(seed=s).gyro_bias_track(t[::100])[-1] - hm.SensorModel(seed=s).bias0
                     for s in range(100)])
    assert ends.std() == pytest.approx(1e-4 * math.sqrt(t[::100][-1]), rel=0.2)


def test_tremor_and_sway_have_a_persons_size():
    """Held by hand through a long hold: tremor of a few hundredths of a degree at 8-12 Hz and a sway
    of about 0.1 deg at 0.2-0.5 Hz, in the attitude; the gyro shows the tremor's rate."""
    rate = 1000.0
    for seed in range(4):
        rec = hm.generate(seed, duration=70.0, rate_hz=rate, support="hand", hold_s=60.0, drop_rate=0.0,
                          jitter_s=0.0, noise=False)
        hold = [h for h in rec.truth["holds"] if h["kind"] == "pose"][0]
        sel = (rec.t_true > hold["start"] + 1) & (rec.t_true < hold["end"] - 1)
        C = rec.C[sel]
        C_ref = rec.C[sel][0]
        dev = np.array([hm.log_so3(c @ C_ref.T) for c in C])  # small-angle deviation, rad
        spec = np.fft.rfft(dev - dev.mean(axis=0), axis=0)
        f = np.fft.rfftfreq(len(dev), 1 / rate)

        def band_rms(lo, hi, x=spec):
            b = (f >= lo) & (f <= hi)
            return np.sqrt(2 * (np.abs(x[b]) ** 2).sum(axis=0)) / len(dev)

        tremor = np.degrees(band_rms(7.5, 12.5))
        sway = np.degrees(band_rms(0.15, 0.55))
        assert np.all((tremor > 0.01) & (tremor < 0.06)), tremor
        assert np.all((sway > 0.04) & (sway < 0.15)), sway
        assert tremor == pytest.approx(np.array(rec.truth["tremor_rms_deg"]), rel=0.15)
        # the gyro sees the tremor: about 2π·10 Hz × the angle, a degree or two per second
        g = rec.gyro[sel] - rec.bias[sel]
        g_rms = np.degrees(g.std(axis=0))
        assert np.all((g_rms > 0.5) & (g_rms < 4.0)), g_rms
        # nothing outside the hand's bands (Hann window against the leakage of a finite record)
        hann = np.hanning(len(dev))[:, None]
        spec_w = np.fft.rfft((dev - dev.mean(axis=0)) * hann, axis=0)
        assert (band_rms(15, 400, spec_w) / band_rms(7.5, 12.5, spec_w)).max() < 1e-3


def test_the_tumble_covers_the_field_sphere():
    m = hm.HandMotion(8)
    t0, t1 = m.tumbles()[0]
    t = np.arange(t0, t1, 0.02)
    C, w, _ = m.state(t)
    field = np.array(hm.DEFAULT_FIELD_NED_G)
    d = C @ (field / np.linalg.norm(field))
    # 100 directions spread over the sphere: every one has field samples within 20 deg
    k = np.arange(100) + 0.5
    z = 1 - 2 * k / 100
    phi = math.pi * (1 + 5 ** 0.5) * k
    pts = np.column_stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z])
    near = np.degrees(np.arccos(np.clip((pts @ d.T).max(axis=1), -1, 1)))
    assert near.max() < 30 and (near < 15).mean() > 0.9, np.sort(near)[-10:]
    speed = np.degrees(np.linalg.norm(w, axis=1))
    assert speed[len(t) // 2:].mean() > 20 and speed.max() < 200
    assert np.linalg.norm(m.state(t0)[1] - m.state(t0 - 1e-3)[1]) < 0.05  # starts smoothly


def test_vibration_aliases_at_the_sample_rate():
    rate = 200.0
    rec = hm.generate(3, duration=20.0, rate_hz=rate, support="table", hold_s=15.0, vibration=3.0,
                      drop_rate=0.0, jitter_s=0.0, noise=False)
    fr = rec.truth["vibration"]["rotor_hz"]
    assert 80 <= fr <= 200
    hold = [h for h in rec.truth["holds"] if h["kind"] == "pose"][0]
    sel = (rec.t_true > hold["start"]) & (rec.t_true < hold["end"])
    x = rec.accel[sel, 0] - rec.accel[sel, 0].mean()
    spec = np.abs(np.fft.rfft(x))
    f = np.fft.rfftfreq(len(x), 1 / rate)
    alias = abs(((fr + rate / 2) % rate) - rate / 2)
    assert abs(f[np.argmax(spec)] - alias) < 0.5, (fr, alias, f[np.argmax(spec)])
    assert 1.0 < np.abs(x).max() < 6.0
    # the angular part is consistent too: gyro = derivative of the vibrating attitude
    m = hm.HandMotion(3, hm.HandConfig(vibration=3.0))
    t = 20.0
    h = 1e-6
    C, w, _ = m.state(t)
    W = -((m.state(t + h)[0] - m.state(t - h)[0]) / (2 * h)) @ C.T
    assert np.allclose([W[2, 1], W[0, 2], W[1, 0]], w, atol=1e-5)


def test_timestamps_jitter_and_samples_drop():
    rec = hm.generate(1, duration=100.0, rate_hz=200.0, jitter_s=3e-4, drop_rate=0.01)
    dt = np.diff(rec.t)
    assert (dt > 0).all()
    jitter = rec.t - rec.t_true
    assert jitter.std() == pytest.approx(3e-4, rel=0.1)
    lost = 20000 - len(rec.t)
    assert lost == rec.truth["timestamps"]["dropped"] and 100 < lost < 350
    gaps = np.round(np.diff(rec.t_true) * 200).astype(int)
    assert gaps.max() <= 6 and (gaps > 1).sum() > 20  # bursts of 1-5


# ---- follow mode --------------------------------------------------------------------------
def test_follow_mode_holds_until_the_point_is_taken():
    """A session that takes a point 2.5 s after each pose is reached, and misses pose 4."""
    taken = []
    motion = None

    def follow(t):
        for h in motion.segments:
            if h.kind == "hold" and h.data["pose"] != 4 and t >= h.t0 + 2.5 and h.t0 not in taken:
                taken.append(h.t0)
        return len(taken)

    cfg = hm.HandConfig(follow_timeout_s=12.0)
    motion = hm.HandMotion(2, cfg, follow=follow)
    assert math.isinf(motion.tumble_start)
    for t in np.arange(0, 150, 0.01):
        motion.state(t)
    poses = motion.holds(include_rest=False)
    assert [h["pose"] for h in poses[:10]] == hm.COURSE_NAMES
    for h in poses[:10]:
        dur = h["end"] - h["start"]
        if h["pose"] == "forward":
            assert h["released"] == "timeout" and dur == pytest.approx(12.0)
        else:
            assert h["released"] == "point taken" and 2.5 + 0.2 - 0.02 <= dur <= 2.5 + 0.6 + 0.06, dur
    assert motion.tumble_start == pytest.approx(poses[9]["end"])


def test_follow_file_counts_lines(tmp_path):
    sys.path.insert(0, HERE)
    from fake_board import FollowFile
    path = tmp_path / "points"
    ff = FollowFile(str(path))
    assert ff(0.0) == 0
    path.write_text("point 1\n")
    assert ff(0.1) == 1
    with open(path, "a") as f:
        f.write("point 2\n\n")
    assert ff(0.2) == 2


# ---- files --------------------------------------------------------------------------------
def test_board_writes_a_csv_session_with_its_truth(tmp_path):
    csv = tmp_path / "s.csv"
    p = subprocess.run([sys.executable, os.path.join(HERE, "fake_board.py"), "--csv", str(csv), "--seed", "4",
                        "--duration", "60", "--rate", "100", "--support", "table"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert open(csv).readline().strip() == "t,ax,ay,az,gx,gy,gz,mx,my,mz"
    truth = json.load(open(tmp_path / "s.truth.json"))
    assert data.shape[1] == 10 and 5800 < len(data) <= 6000 and (np.diff(data[:, 0]) > 0).all()
    # the board's errors, as in its --truth: calibrated = M (raw + b)
    import fake_board
    assert truth["accel"]["b"] == pytest.approx(fake_board.ACCEL_B.tolist())
    assert truth["position"] == [fake_board.LAT, fake_board.LON, fake_board.ALT_M]
    M, b = np.array(truth["accel"]["M"]), np.array(truth["accel"]["b"])
    Mm, bm = np.array(truth["mag"]["M"]), np.array(truth["mag"]["b"])
    poses = [h for h in truth["holds"] if h["kind"] == "pose"]
    assert len(poses) >= 8
    for h in poses:
        sel = (data[:, 0] > h["start"]) & (data[:, 0] < h["end"])
        acc = (M @ (data[sel, 1:4] + b).T).T.mean(axis=0)
        assert np.linalg.norm(acc) == pytest.approx(truth["gravity"], abs=0.01)
        assert acc / np.linalg.norm(acc) @ np.array(h["direction"]) > math.cos(0.2 * DEG)
        mag = (Mm @ (data[sel, 7:10] + bm).T).T
        assert np.linalg.norm(mag, axis=1).mean() == pytest.approx(truth["field_gauss"], rel=0.01)
        gyro = data[sel, 4:7].mean(axis=0)
        assert np.abs(gyro - truth["gyro_bias"]["initial"]).max() < 0.005  # still, on a table


def test_hand_motion_cli(tmp_path):
    csv = tmp_path / "h.csv"
    p = subprocess.run([sys.executable, os.path.join(HERE, "hand_motion.py"), "--csv", str(csv), "--seed", "2",
                        "--duration", "30", "--imu", "bmi088", "--mag", "lis3mdl", "--vibration"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    truth = json.load(open(tmp_path / "h.truth.json"))
    assert truth["imu"]["model"] == "BMI088" and truth["magnetometer"]["model"] == "LIS3MDL"
    assert truth["vibration"]["amp_m_s2"] == 2.0
    assert all(0 <= h["start"] < h["end"] <= 30 for h in truth["holds"])


# ---- the board ----------------------------------------------------------------------------
def read_imu(link, seconds, mavlink_msg="HIGHRES_IMU"):
    from pymavlink.dialects.v20 import common as mav2
    mav = mav2.MAVLink(None, srcSystem=255, srcComponent=190)
    mav.robust_parsing = True
    fd = os.open(link, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    import termios
    import tty
    tty.setraw(fd)
    attrs = termios.tcgetattr(fd)
    attrs[3] &= ~termios.ECHO
    termios.tcsetattr(fd, termios.TCSANOW, attrs)
    got = []
    t_end = time.time() + seconds
    last_hb = 0
    try:
        while time.time() < t_end:
            if time.time() - last_hb > 0.2:
                os.write(fd, mav.heartbeat_encode(6, 8, 0, 0, 4).pack(mav))
                last_hb = time.time()
            r, _, _ = select.select([fd], [], [], 0.05)
            if r:
                try:
                    data = os.read(fd, 4096)
                except BlockingIOError:  # a pty may wake select() with nothing to read
                    continue
                for m in mav.parse_buffer(data) or []:
                    if m.get_type() == mavlink_msg:
                        got.append(m)
    finally:
        os.close(fd)
    # The board's motion starts when it hears the ground station: anything it sent before (left in
    # the pty's buffer while nobody had it open) carries the clock from before that restart.
    t = np.array([m.time_usec for m in got])
    back = np.nonzero(np.diff(t) < 0)[0]
    return got[back[-1] + 1:] if len(back) else got


@pytest.mark.parametrize("motion", ["hand", "legacy"])
def test_the_board_streams_the_motion(tmp_path, motion):
    link = str(tmp_path / "board")
    proc = subprocess.Popen([sys.executable, os.path.join(HERE, "fake_board.py"), "--link", link, "--firmware", "px4",
                             "--speed", "6", "--motion", motion, "--truth", str(tmp_path / "t.json")],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        for _ in range(200):
            if os.path.lexists(link):
                break
            time.sleep(0.02)
        msgs = read_imu(link, 4.0)
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert proc.returncode in (0, -15), err
    assert len(msgs) > 100
    acc = np.array([[m.xacc, m.yacc, m.zacc] for m in msgs])
    gyro = np.array([[m.xgyro, m.ygyro, m.zgyro] for m in msgs])
    norm = np.linalg.norm(acc, axis=1)
    assert np.median(np.abs(norm - 9.8)) < 0.5
    t = np.array([m.time_usec for m in msgs]) * 1e-6
    assert (np.diff(t) > 0).all() and t[-1] - t[0] > 15  # board time runs 6x
    if motion == "hand":
        # still on the table at boot except for the gyro's bias; then moves and tremor
        early = t < t[0] + 2.0
        assert np.abs(gyro[early] - gyro[early].mean(axis=0)).max() < 0.01
        assert np.abs(gyro[early].mean(axis=0)).max() <= 0.051
        assert np.linalg.norm(gyro - gyro[early].mean(axis=0), axis=1).max() > 0.3
        # datasheet noise at the stream's rate (HIGHRES_IMU, 50 Hz: 25 Hz of bandwidth)
        mag = np.array([[m.xmag, m.ymag, m.zmag] for m in msgs])
        spec = hm.IMU_SPECS["icm42688p"]
        for got, want in ((acc[early].std(axis=0), spec.accel_sigma(25.0)), (gyro[early].std(axis=0), spec.gyro_sigma(25.0)),
                          (mag[early].std(axis=0), hm.MAG_SPECS["ist8310"].sigma_gauss())):
            assert np.all(np.abs(got / want - 1) < 0.3), (got, want)


def test_the_board_follows_the_session_through_a_file(tmp_path):
    """--follow-file: the first pose is held (well past any blind hold) until a line appears."""
    import threading
    link, points = str(tmp_path / "board"), tmp_path / "points"
    proc = subprocess.Popen([sys.executable, os.path.join(HERE, "fake_board.py"), "--link", link, "--firmware", "px4",
                             "--speed", "6", "--follow-file", str(points)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        for _ in range(200):
            if os.path.lexists(link):
                break
            time.sleep(0.02)
        timer = threading.Timer(3.5, lambda: points.write_text("point 1\n"))
        timer.start()
        msgs = read_imu(link, 6.0)
        timer.join()
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=10)
    assert proc.returncode in (0, -15), err
    t = np.array([m.time_usec for m in msgs]) * 1e-6
    gyro = np.array([[m.xgyro, m.ygyro, m.zgyro] for m in msgs])
    t = t - t[0]
    bias = gyro[t < 2.0].mean(axis=0)
    rate = np.linalg.norm(gyro - bias, axis=1)
    held = (t > 6.0) & (t < 17.0)  # boot 3 s + a move of at most 2.5 s, then the point at ~20 s
    assert held.sum() > 200 and rate[held].max() < 0.15, rate[held].max()
    assert t[-1] > 28 and rate[t > 19.0].max() > 1.0  # then it turns to the next pose
