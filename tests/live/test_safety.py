"""imucal-tui never destroys an input or what an output points at, keeps what a session cut
short collected, and refuses restores and writes that could not be undone (issue 12)."""
import json
import os
import shutil
import signal
import stat
import subprocess
import time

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
    assert len(json.load(open(tmp_path / "real" / "r.json"))["calibrations"]) == 2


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
