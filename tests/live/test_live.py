"""imucal-tui --auto against the simulated board: known errors recovered within the reported
uncertainty for PX4 and ArduPilot, MAVLink 1 and 2; parameter writes read back from the board;
link faults; refusals; the recording replays."""
import fcntl
import json
import os
import subprocess

import numpy as np
import pytest

from conftest import BATCH, TUI as TUI_PATH, run_tui
from geo_truth import normal_gravity

SIGMAS = 4.0  # a correct fit lands inside 4 sigma essentially always (p < 1e-4 per parameter)


def native_truth(truth, sensor):
    """The fake board's errors in the model's native parameters."""
    M, b = np.array(truth[sensor]["M"]), truth[sensor]["b"]
    if sensor == "accel":  # diag_k: M = diag(1 + s)
        return {"sx": M[0, 0] - 1, "sy": M[1, 1] - 1, "sz": M[2, 2] - 1, "bx": b[0], "by": b[1], "bz": b[2]}
    E = M - np.eye(3)  # ellipsoid: M = I + E, E symmetric
    return {"exx": E[0, 0], "eyy": E[1, 1], "ezz": E[2, 2], "exy": E[0, 1], "exz": E[0, 2], "eyz": E[1, 2],
            "bx": b[0], "by": b[1], "bz": b[2]}


def check_recovered(result, truth, sigmas=SIGMAS):
    cals = {c["sensor"]: c for c in result["calibrations"]}
    # The gyro gives its bias from the same holds (model gyro_bias), when the board streams one.
    assert set(cals) - {"gyro"} == {"accel", "mag"}, result.get("failures")
    assert "gyro" not in cals or cals["gyro"]["model"] == "gyro_bias"
    for sensor in ("accel", "mag"):
        c = cals[sensor]
        for name, want in native_truth(truth, sensor).items():
            got, sd = c["params"][name], c["sigma"][name]
            assert sd > 0
            assert abs(got - want) <= sigmas * sd, f"{sensor} {name}: {got} vs truth {want} (sigma {sd})"
    lat, lon, alt = truth["position"]
    # Targets from the vehicle's GPS: WMM field and normal gravity (independent Somigliana).
    assert cals["accel"]["target"]["source"] == "normal_gravity"
    assert cals["accel"]["target"]["value"] == pytest.approx(normal_gravity(lat, alt), abs=2e-4)
    assert cals["mag"]["target"]["source"] == "wmm2025"
    assert result["field"]["position"]["lat_deg"] == pytest.approx(lat, abs=1e-6)
    return cals


@pytest.mark.parametrize("firmware,mavlink1", [("px4", False), ("px4", True), ("ardupilot", False), ("ardupilot", True)])
def test_auto_recovers_known_errors_and_writes_them(board, tmp_path, firmware, mavlink1):
    args = ["--firmware", firmware] + (["--mavlink1"] if mavlink1 else [])
    if firmware == "px4" and mavlink1:
        args.append("--wait-heartbeat")  # PX4 <= 1.14: silent until it hears a heartbeat
    b = board(*args)
    out = tmp_path / "result.json"
    p = run_tui(b.link, "--auto", "--out", str(out), "--timeout", "150", "--write")
    # Restore the backup afterwards (on PX4/MAVLink 2): the board's old values come back.
    restored = None
    if firmware == "px4" and not mavlink1 and p.returncode == 0:
        restored = run_tui(b.link, "--restore", str(tmp_path / "result.backup.params"), "--timeout", "60")
    state = b.stop()
    assert p.returncode == 0, p.stderr[-3000:]
    result = json.load(open(out))
    check_recovered(result, b.truth)
    assert result["imucal_version"] and result["format"] == "mavlink"
    # The firmware's parameter file, written to the board and read back from it.
    ext = ".params" if firmware == "px4" else ".param"
    params_file = tmp_path / ("result" + ext)
    written = {}
    for line in open(params_file):
        if line.startswith("#") or not line.strip():
            continue
        parts = line.replace(",", "\t").split("\t")
        name, value = (parts[2], parts[3]) if firmware == "px4" else (parts[0], parts[1])
        written[name] = float(value)
    # Each slot's device id, from the board's parameters, is in the file but never written.
    ids = ({"CAL_ACC0_ID": 2818058, "CAL_MAG0_ID": 396809, "CAL_GYRO0_ID": 2818058} if firmware == "px4"
           else {"INS_ACC_ID": 2753028, "COMPASS_DEV_ID": 97539, "INS_GYR_ID": 2752772})
    for name, value in ids.items():
        assert written.pop(name) == value, name
    # The gyro's bias from the holds: the board's gyro reads raw, so its offsets are that bias.
    gyro = [c for c in result["calibrations"] if c["sensor"] == "gyro"][0]
    offs = [f"CAL_GYRO0_{a}OFF" for a in "XYZ"] if firmware == "px4" else [f"INS_GYROFFS_{a}" for a in "XYZ"]
    for k, name in enumerate(offs):
        assert written[name] == pytest.approx(-gyro["b"][k], abs=1e-7), name
    assert len(written) == 18 if firmware == "px4" else len(written) >= 18
    assert "all read back equal" in p.stderr
    if restored is not None:
        assert restored.returncode == 0 and "all read back equal" in restored.stderr, restored.stderr
        assert state["CAL_ACC0_XOFF"] == pytest.approx(0.05) and state["CAL_ACC0_ZSCALE"] == pytest.approx(1.002)
    else:
        for name, value in written.items():
            assert state[name] == pytest.approx(value, rel=1e-6, abs=1e-7), name
    # The backup holds what the board had before.
    backup = open(tmp_path / "result.backup.params").read()
    old = "CAL_ACC0_XOFF\t0.05" if firmware == "px4" else "INS_ACCOFFS_X\t0.04"
    assert old in backup, backup
    # The board was calibrated before: the data were decalibrated with its parameters.
    accel = [c for c in result["calibrations"] if c["sensor"] == "accel"][0]
    assert "autopilot" in accel["residual"]
    assert os.path.getsize(tmp_path / "result.tlog") > 10000


@pytest.mark.parametrize("faults", ["garbage,drop,badcrc", "reopen", "reboot"])
def test_faults_pause_and_resume(board, tmp_path, faults):
    b = board("--firmware", "px4", "--faults", faults)
    out = tmp_path / "r.json"
    p = run_tui(b.link, "--auto", "--out", str(out), "--timeout", "200")
    b.stop()
    assert p.returncode == 0, p.stderr[-3000:]
    check_recovered(json.load(open(out)), b.truth, sigmas=5.0)
    if faults == "reopen":
        assert "link lost" in p.stderr and "link restored" in p.stderr, p.stderr[-2000:]
    if faults == "reboot":
        assert "no data for" in p.stderr and "link back" in p.stderr, p.stderr[-2000:]


def test_thermal_calibration_is_refused_with_the_reason(board, tmp_path):
    b = board("--firmware", "px4", "--thermal")
    out = tmp_path / "r.json"
    p = run_tui(b.link, "--auto", "--out", str(out), "--timeout", "120")
    b.stop()
    assert p.returncode == 1
    result = json.load(open(out))
    fails = {f["sensor"]: f["message"] for f in result["failures"]}
    assert "TC_A_ENABLE" in fails["accel"] and "set it to 0" in fails["accel"]
    assert [c["sensor"] for c in result["calibrations"]] == ["mag"]  # the magnetometer still works


def test_port_held_by_another_program_is_named(board, tmp_path):
    b = board("--firmware", "px4")
    fd = os.open(b.link, os.O_RDWR | os.O_NOCTTY)
    fcntl.flock(fd, fcntl.LOCK_EX)
    try:
        p = run_tui(b.link, "--auto", "--out", str(tmp_path / "r.json"), "--timeout", "5")
    finally:
        os.close(fd)
    assert p.returncode == 1
    assert "in use by" in p.stderr and "python" in p.stderr, p.stderr
    assert not (tmp_path / "r.json").exists()


def test_silent_port_times_out_with_the_reason(tmp_path):
    # A pty nobody talks on: a board that is not running MAVLink, or a wrong baud.
    master, slave = os.openpty()
    try:
        p = run_tui(os.ttyname(slave), "--auto", "--out", str(tmp_path / "r.json"), "--timeout", "4")
    finally:
        os.close(master)
        os.close(slave)
    assert p.returncode == 1
    assert "no heartbeat" in p.stderr
    assert not (tmp_path / "r.json").exists()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One PX4 session (MAVLink 2) and its recording."""
    from conftest import Board
    d = tmp_path_factory.mktemp("rec")
    # Holds of 3-5 s on the board's clock (which runs faster than the host's).
    b = Board(d, "--firmware", "px4", "--hold-range", "3,5")
    p = run_tui(b.link, "--auto", "--out", str(d / "live.json"), "--timeout", "150")
    b.stop()
    assert p.returncode == 0, p.stderr[-3000:]
    return d, b.truth


def test_recording_replays_through_the_same_session(recorded, tmp_path):
    d, truth = recorded
    p = run_tui(str(d / "live.tlog"), "--auto", "--speed", "0", "--out", str(tmp_path / "replay.json"))
    assert p.returncode == 0, p.stderr[-3000:]
    live, replay = json.load(open(d / "live.json")), json.load(open(tmp_path / "replay.json"))
    check_recovered(replay, truth)
    for lc, rc in zip(live["calibrations"], replay["calibrations"]):
        assert lc["sensor"] == rc["sensor"]
        for name, v in lc["params"].items():
            assert rc["params"][name] == pytest.approx(v, abs=2 * lc["sigma"][name]), (lc["sensor"], name)


def test_recording_is_a_tlog_the_batch_tool_reads(recorded, tmp_path):
    d, truth = recorded
    out = tmp_path / "batch.json"
    # Samples carry the board's own time (the tlog's record time is when the host received them,
    # in bursts under load), so the batch tool finds the holds the session found.
    p = subprocess.run([BATCH, str(d / "live.tlog"), "--json", str(out)], capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr
    batch = json.load(open(out))
    cals = {c["sensor"]: c for c in batch["calibrations"]}
    mag = cals["mag"]
    # The batch reader undoes the firmwares' int16 truncation as the session does.
    for k, want in native_truth(truth, "mag").items():
        assert abs(mag["params"][k] - want) <= SIGMAS * mag["sigma"][k], k
    assert len(cals["accel"]["poses_covered"]) >= 6


def test_replay_of_a_csv_matches_the_batch_tool(tmp_path):
    csv = os.path.join(os.path.dirname(__file__), "..", "..", "data", "sample_session.csv")
    p = run_tui(csv, "--auto", "--speed", "0", "--out", str(tmp_path / "tui.json"))
    assert p.returncode == 0, p.stderr
    q = subprocess.run([BATCH, csv, "--json", str(tmp_path / "batch.json")], capture_output=True, text=True)
    assert q.returncode == 0, q.stdout + q.stderr
    tui, batch = json.load(open(tmp_path / "tui.json")), json.load(open(tmp_path / "batch.json"))
    truth = json.load(open(csv.replace(".csv", ".truth.json")))
    assert truth
    # The session adds the gyro's bias from its holds; batch fits the gyro only when --sensors names it.
    assert [c["sensor"] for c in tui["calibrations"]] == ["accel", "mag", "gyro"]
    assert [c["sensor"] for c in batch["calibrations"]] == ["accel", "mag"]
    for tc, bc in zip(tui["calibrations"], batch["calibrations"]):
        # The magnetometer sees the same samples; accelerometer holds are cut a little
        # differently live (incrementally) than in one pass.
        k = 0.1 if tc["sensor"] == "mag" else 3
        for name, v in bc["params"].items():
            assert tc["params"][name] == pytest.approx(v, abs=k * bc["sigma"][name] + 1e-12), (tc["sensor"], name)


def test_port_without_permission_says_how_to_fix_it(tmp_path):
    master, slave = os.openpty()
    path = os.ttyname(slave)
    try:
        if os.geteuid() == 0:
            # root may open anything: try as an unprivileged user (the pty is root's, mode 0620).
            cmd = ["runuser", "-u", "nobody", "--", TUI_PATH, path, "--auto", "--out", "/tmp/never.json", "--timeout", "3"]
        else:
            os.chmod(path, 0)
            cmd = [TUI_PATH, path, "--auto", "--out", str(tmp_path / "r.json"), "--timeout", "3"]
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
    finally:
        os.close(master)
        os.close(slave)
    assert p.returncode == 1, p.stderr
    assert "permission denied" in p.stderr and "usermod -aG" in p.stderr and "udev" in p.stderr, p.stderr


def test_udp_link_like_sitl(board, tmp_path):
    port = 14550 + os.getpid() % 1000
    b = board("--firmware", "ardupilot", "--udp", str(port))
    out = tmp_path / "r.json"
    p = run_tui(f"udp:{port}", "--auto", "--out", str(out), "--timeout", "150")
    b.stop()
    assert p.returncode == 0, p.stderr[-3000:]
    check_recovered(json.load(open(out)), b.truth)


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_auto_with_a_person_holding_each_pose_for_2_s(board, tmp_path, firmware):
    """A blind board held by hand (tremor, sway, minimum-jerk moves, drifting gyro bias): each
    pose held for exactly 2.0 s, whatever the session does. With the default settings --auto
    finishes within 4 minutes of board time and recovers the truth within 4 sigma."""
    import time
    from conftest import SPEED
    b = board("--firmware", firmware, "--motion", "hand", "--blind", "--hold-s", "2.0", "--support", "hand")
    out = tmp_path / "result.json"
    t0 = time.monotonic()
    p = run_tui(b.link, "--auto", "--out", str(out), "--timeout", str(4 * 60 / SPEED))
    board_s = (time.monotonic() - t0) * SPEED
    b.stop()
    assert p.returncode == 0, p.stderr[-3000:]
    assert board_s <= 240, board_s
    result = json.load(open(out))
    check_recovered(result, b.truth)
    acc = [c for c in result["calibrations"] if c["sensor"] == "accel"][0]
    assert len(acc["points"]) >= 6
    assert "phase: magnetometer" in p.stderr
    print(f"{firmware}: finished after {board_s:.0f} s of board time with {len(acc['points'])} accelerometer points")
