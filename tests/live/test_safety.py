"""imucal-tui never destroys an input or what an output points at, keeps what a session cut
short collected, and refuses restores and writes that could not be undone (issue 12)."""
import json
import os
import shutil
import signal
import stat
import subprocess
import time

import pytest

from conftest import TUI, run_tui

SAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "data", "sample_session.csv")


def test_output_that_is_the_input_is_refused(tmp_path):
    src = tmp_path / "in.csv"
    shutil.copy(SAMPLE, src)
    before = src.read_bytes()
    p = run_tui(str(src), "--auto", "--speed", "0", "--out", str(src))
    assert p.returncode == 2, p.stderr
    assert f"--out {src} is the same file as the replayed log {src}" in p.stderr, p.stderr
    assert src.read_bytes() == before


def test_recording_that_would_overwrite_the_json_is_refused(tmp_path):
    src = tmp_path / "rec.tlog"
    shutil.copy(SAMPLE, src)
    out = tmp_path / "x.tlog"
    p = run_tui(str(src), "--auto", "--speed", "0", "--out", str(out))
    assert p.returncode == 2, p.stderr
    assert f"--out {out} and the recording" in p.stderr and "are the same file" in p.stderr, p.stderr
    assert not out.exists()


def test_out_through_a_symlink_writes_the_target(tmp_path):
    (tmp_path / "real").mkdir()
    os.symlink("real/r.json", tmp_path / "r.json")
    p = run_tui(SAMPLE, "--auto", "--speed", "0", "--out", str(tmp_path / "r.json"))
    assert p.returncode == 0, p.stderr
    assert os.path.islink(tmp_path / "r.json")
    assert {c["sensor"] for c in json.load(open(tmp_path / "real" / "r.json"))["calibrations"]} >= {"accel", "mag"}


def test_unwritable_out_fails_at_once(tmp_path):
    master, slave = os.openpty()
    t0 = time.monotonic()
    try:
        p = run_tui(os.ttyname(slave), "--auto", "--out", "/proc/nope/r.json", "--write", "--timeout", "60")
    finally:
        os.close(master)
        os.close(slave)
    assert time.monotonic() - t0 < 5
    assert p.returncode == 2, p.stderr
    assert p.stderr.strip().count("\n") == 0, p.stderr  # one line
    assert "/proc/nope/r.json" in p.stderr and "No such file or directory" in p.stderr, p.stderr
    p = run_tui(SAMPLE, "--auto", "--out", "-")
    assert p.returncode == 2 and "cannot be standard output" in p.stderr, p.stderr


def check_partial(tmp_path, p, reason):
    assert p.returncode == 1, p.stderr[-3000:]
    assert "PARTIAL" in p.stderr, p.stderr[-3000:]
    result = json.load(open(tmp_path / "r.json"))
    assert result["partial"] is True and reason in result["partial_reason"], result.get("partial_reason")
    assert os.path.getsize(tmp_path / "r.tlog") > 10000
    assert not (tmp_path / "r.params").exists()  # a partial result is not for a vehicle
    return result


def test_timeout_in_the_magnetometer_phase_keeps_the_recording_and_a_partial_result(board, tmp_path):
    b = board("--firmware", "px4")
    p = run_tui(b.link, "--auto", "--out", str(tmp_path / "r.json"), "--timeout", "16", "--write")
    state = b.stop()
    # Usually in the magnetometer phase (the accelerometer's poses take about 11 s at this speed).
    result = check_partial(tmp_path, p, "timed out after 16 s: ")
    assert "phase not complete" in result["partial_reason"] or "coverage not met" in result["partial_reason"]
    assert state["CAL_ACC0_XOFF"] == 0.05  # nothing written


def test_interrupt_keeps_the_recording_and_a_partial_result(board, tmp_path):
    b = board("--firmware", "px4")
    proc = subprocess.Popen([TUI, b.link, "--auto", "--out", str(tmp_path / "r.json"), "--timeout", "150"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(8)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    b.stop()
    check_partial(tmp_path, subprocess.CompletedProcess(proc.args, proc.returncode, out, err), "interrupted")


PX4_OLD = {"CAL_ACC0_XOFF": 0.05, "CAL_ACC0_YOFF": -0.02, "CAL_ACC0_ZOFF": 0.08,
           "CAL_ACC0_XSCALE": 1.005, "CAL_ACC0_YSCALE": 0.997, "CAL_ACC0_ZSCALE": 1.002}


def params_file(path, rows, vehicle=1):
    """A QGroundControl .params file: (name, value, type) rows of one vehicle, or (vehicle, name, value, type)."""
    with open(path, "w") as f:
        f.write("# Vehicle-Id Component-Id Name Value Type\n")
        for r in rows:
            v, (n, x, t) = (r[0], r[1:]) if len(r) == 4 else (vehicle, r)
            f.write(f"{v}\t1\t{n}\t{x}\t{t}\n")
    return str(path)


def assert_old_values(state):
    for k, v in PX4_OLD.items():
        assert state[k] == pytest.approx(v, rel=1e-6), k


def test_restore_of_another_vehicles_file_is_refused(board, tmp_path):
    b = board("--firmware", "px4")
    rows = [("SYS_AUTOSTART", 1, 6), ("ZZ_FILL_01", 99, 9), ("CAL_ACC0_XOFF", 0.5, 9)]
    p = run_tui(b.link, "--restore", params_file(tmp_path / "v7.params", rows, vehicle=7), "--timeout", "60")
    q = run_tui(b.link, "--restore", params_file(tmp_path / "v12.params", [(1, "CAL_ACC0_XOFF", 0.5, 9),
                                                                        (2, "CAL_ACC0_YOFF", 0.5, 9)]))
    state = b.stop()
    assert p.returncode == 1, p.stderr
    assert "v7.params is a backup of vehicle 7, the connected vehicle is 1" in p.stderr, p.stderr
    assert q.returncode == 1 and "holds parameters of vehicles 1 and 2" in q.stderr, q.stderr
    assert_old_values(state)
    assert state["SYS_AUTOSTART"] == 4001 and state["ZZ_FILL_01"] == 1.0
    assert not (tmp_path / "v7.before-restore.params").exists()


def test_restore_keeps_to_calibration_parameters_and_backs_up_first(board, tmp_path):
    b = board("--firmware", "px4")
    f = params_file(tmp_path / "v1.params", [("SYS_AUTOSTART", 1, 6), ("ZZ_FILL_01", 99, 9), ("CAL_ACC0_XOFF", 0.5, 9)])
    p = run_tui(b.link, "--restore", f)
    q = run_tui(b.link, "--restore", f, "--all-parameters")
    state = b.stop()
    assert p.returncode == 0, p.stderr
    assert ("skipping 2 parameters that are not calibration (--all-parameters writes them): SYS_AUTOSTART, ZZ_FILL_01"
            in p.stderr), p.stderr
    first = (tmp_path / "v1.before-restore.params").read_text()
    assert "CAL_ACC0_XOFF\t0.05\t9" in first and "SYS_AUTOSTART" not in first, first
    # --all-parameters writes every one; its backup does not replace the first one.
    assert q.returncode == 0, q.stderr
    second = (tmp_path / "v1.before-restore-2.params").read_text()
    assert "CAL_ACC0_XOFF\t0.5\t9" in second and "SYS_AUTOSTART\t4001\t6" in second, second
    assert state["CAL_ACC0_XOFF"] == pytest.approx(0.5) and state["SYS_AUTOSTART"] == 1 and state["ZZ_FILL_01"] == 99


def test_nan_on_the_vehicle_refuses_the_restore(board, tmp_path):
    b = board("--firmware", "px4", "--nan-param", "CAL_ACC0_XOFF")
    f = params_file(tmp_path / "v1.params", [("CAL_ACC0_XOFF", 0.5, 9), ("CAL_ACC0_YOFF", 0.1, 9)])
    p = run_tui(b.link, "--restore", f)
    state = b.stop()
    assert p.returncode == 1, p.stderr
    assert "CAL_ACC0_XOFF: the vehicle reports nan as its current value: refusing to change it" in p.stderr, p.stderr
    assert not (tmp_path / "v1.before-restore.params").exists()
    assert_old_values(state)


def test_nan_on_the_vehicle_refuses_the_write_and_stays_out_of_the_backup(board, tmp_path):
    b = board("--firmware", "px4", "--nan-param", "CAL_ACC0_XOFF")
    p = run_tui(b.link, "--auto", "--out", str(tmp_path / "r.json"), "--timeout", "150", "--write")
    state = b.stop()
    assert p.returncode == 1, p.stderr[-3000:]
    assert "not writing: CAL_ACC0_XOFF: the vehicle reports nan" in p.stderr, p.stderr[-3000:]
    backup = tmp_path / "r.backup.params"
    assert not backup.exists() or "nan" not in backup.read_text().lower()
    assert_old_values(state)


def test_restore_that_stops_part_way_is_rolled_back(board, tmp_path):
    b = board("--firmware", "px4", "--ignore-sets-after", "3", "--ignore-sets-s", "7")
    new = [(k, round(v * 1.5 + 0.01, 4), 9) for k, v in PX4_OLD.items()]
    p = run_tui(b.link, "--restore", params_file(tmp_path / "v1.params", new))
    state = b.stop()
    assert p.returncode == 1, p.stderr
    assert "write failed:" in p.stderr and "no echo after 5 tries" in p.stderr, p.stderr
    assert "the vehicle took 3 of 6 values before it stopped: " in p.stderr, p.stderr
    assert "rollback: wrote 6 parameters, all read back equal" in p.stderr, p.stderr
    assert_old_values(state)


def test_write_that_stops_part_way_is_rolled_back(board, tmp_path):
    b = board("--firmware", "px4", "--ignore-sets-after", "3", "--ignore-sets-s", "7")
    p = run_tui(b.link, "--auto", "--out", str(tmp_path / "r.json"), "--timeout", "150", "--write")
    state = b.stop()
    assert p.returncode == 1, p.stderr[-3000:]
    assert "the vehicle took 3 of 18 values before it stopped: " in p.stderr, p.stderr[-3000:]  # 15 accel/mag + 3 gyro offsets
    assert "rollback: wrote 18 parameters, all read back equal" in p.stderr, p.stderr[-3000:]
    assert_old_values(state)
    assert state["CAL_MAG0_XOFF"] == 0.0 and state["CAL_MAG0_XSCALE"] == 1.0


@pytest.mark.parametrize("speed", ["nan", "-1", "inf"])
def test_bad_speed_is_refused(tmp_path, speed):
    p = run_tui(SAMPLE, "--auto", "--speed", speed, "--out", str(tmp_path / "r.json"), timeout=20)
    assert p.returncode == 2, p.stderr
    assert f"--speed {speed} is out of range: must be >= 0" in p.stderr, p.stderr
    assert not (tmp_path / "r.json").exists()


def test_fifo_source_is_refused_at_once(tmp_path):
    fifo = tmp_path / "f"
    os.mkfifo(fifo)
    p = run_tui(str(fifo), "--auto", "--out", str(tmp_path / "r.json"), timeout=20)
    assert p.returncode == 2, p.stderr
    assert "not a log file or a serial port" in p.stderr, p.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


@pytest.mark.parametrize("args,says", [
    (["--lat", "95", "--lon", "8"], "latitude 95.000000 is outside -90..90"),
    (["--lat", "nan", "--lon", "8"], "latitude nan is outside -90..90"),
    (["--alt-m", "400"], "--alt-m goes with --lat and --lon"),
    (["--hold-s", "-1"], "--hold-s -1 is out of range"),
    (["--hold-s", "nan"], "--hold-s nan is out of range"),
    (["--timeout", "0"], "--timeout 0 is out of range"),
    (["--imu-rate", "-5"], "--imu-rate -5 is out of range"),
    # Sensible minimums, as imucal-batch's --window (1e-9 was accepted and failed later).
    (["--hold-s", "1e-9"], "--hold-s 1e-09 is out of range: must be >= 0.5"),
    (["--imu-rate", "1e-9"], "--imu-rate 1e-09 is out of range: must be >= 1"),
    (["--gaps-goal", "150"], "--gaps-goal 150 is out of range"),
    (["--target-sysid", "0"], "--target-sysid 0 is out of range"),
    (["--baud", "-9600"], "--baud -9600 is out of range"),
    (["--all-parameters"], "--all-parameters goes with --restore"),
    (["--write"], "--write goes with --auto"),
    (["--poses", "foo"], "imucal-tui: --poses: foo not in"),  # CLI11's words, with the tool's name
])
def test_every_option_is_checked(tmp_path, args, says):
    auto = [] if "--write" in args else ["--auto"]
    p = run_tui(SAMPLE, *auto, "--speed", "0", "--out", str(tmp_path / "r.json"), *args, timeout=20)
    assert p.returncode == 2, p.stderr
    assert says in p.stderr, p.stderr
    assert not (tmp_path / "r.json").exists()


def test_second_listener_on_a_udp_port_is_refused(tmp_path):
    """Two imucal-tui on one UDP port would split the vehicle's packets: the second is refused,
    naming the port and the first, as a locked serial port is."""
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    first = subprocess.Popen([TUI, f"udp:{port}", "--auto", "--timeout", "30", "--out", str(tmp_path / "a.json")],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        for _ in range(200):  # until the first one listens
            if f":{port:04X} " in open("/proc/net/udp").read():
                break
            time.sleep(0.02)
        p = run_tui(f"udp:{port}", "--auto", "--timeout", "5", "--out", str(tmp_path / "b.json"), timeout=20)
        assert p.returncode == 1, p.stderr
        assert f"udp:{port}: UDP port {port} is in use by imucal-tui (pid {first.pid})" in p.stderr, p.stderr
        assert first.poll() is None, "the first listener keeps running"
    finally:
        first.send_signal(signal.SIGINT)
        first.wait(timeout=20)
