"""The ncurses screen under tmux against the simulated board: the status line, the pose
checklist filling up, the coverage numbers changing, resizing, keys and the quit prompt."""
import re
import subprocess
import time

import pytest

from conftest import TUI


def tmux(*args):
    return subprocess.run(["tmux", "-L", "imucal-test", *args], capture_output=True, text=True)


def screen():
    return tmux("capture-pane", "-p", "-t", "tui").stdout


def wait_for(pred, timeout_s, what):
    t0 = time.time()
    last = ""
    while time.time() - t0 < timeout_s:
        last = screen()
        if pred(last):
            return last
        time.sleep(0.3)
    raise AssertionError(f"screen never showed {what}:\n{last}")


def poses(text):
    m = re.search(r"poses (\d+)/10", text)
    return int(m.group(1)) if m else -1


def gaps(text):
    m = re.search(r"gaps ([\d.]+) %", text)
    return float(m.group(1)) if m else 100.0


@pytest.fixture
def session(board, tmp_path):
    b = board("--firmware", "px4")
    tmux("kill-server")
    r = tmux("new-session", "-d", "-s", "tui", "-x", "80", "-y", "24",
             f"{TUI} {b.link} --out {tmp_path / 'screen.json'}; sleep 30")
    assert r.returncode == 0, r.stderr
    yield b, tmp_path
    tmux("kill-server")


def test_screen_follows_the_session(session):
    b, tmp = session
    s = wait_for(lambda t: "LINK UP" in t and "px4" in t and "SCALED_IMU" in t, 20,
                 "the link up, PX4 and the SCALED_IMU rate in the status line")
    assert "MAVLink2" in s and "WMM F" in s
    # Every line fits 80 columns and the key help is on the last line.
    lines = s.splitlines()
    assert all(len(l) <= 80 for l in lines)
    assert "q quit" in lines[-1] or "quit" in s.splitlines()[-1]
    first = wait_for(lambda t: 1 <= poses(t) < 10, 30, "the first poses ticked")
    n1 = poses(first)
    later = wait_for(lambda t: poses(t) > n1, 30, "more poses ticked")
    assert "[x] up" in later or "[x] down" in later
    assert "hold still" in later or "turn to" in later
    # The magnetometer phase: coverage numbers go down as it tumbles.
    # When an earlier tumble already covered the sphere (a pose missed on the board's first
    # pass), the phase can end within one poll: [done] counts too.
    mag = wait_for(lambda t: ("[MAG]" in t or "[done]" in t) and gaps(t) < 100, 60, "the magnetometer phase with coverage")
    g1 = gaps(mag)
    wait_for(lambda t: gaps(t) < g1 - 5 or "[done]" in t, 40, "coverage improving")
    # Resize: redrawn at the new size.
    tmux("resize-window", "-t", "tui", "-x", "120", "-y", "30")
    big = wait_for(lambda t: len(t.splitlines()) >= 29, 10, "the bigger window")
    assert "LINK UP" in big.splitlines()[0] and "port" in big.splitlines()[1]
    # Quit asks first, since nothing was saved.
    tmux("send-keys", "-t", "tui", "q")
    wait_for(lambda t: "quit without saving? [y/N]" in t, 10, "the quit prompt")
    tmux("send-keys", "-t", "tui", "n")
    wait_for(lambda t: "quit without saving" not in t, 10, "the prompt gone")
    # Save writes the result.
    tmux("send-keys", "-t", "tui", "s")
    wait_for(lambda t: "saved" in t, 20, "the save message")
    assert (tmp / "screen.json").exists() and (tmp / "screen.params").exists() and (tmp / "screen.tlog").exists()
    # Write to the vehicle: asks, backs up, writes, reads back.
    tmux("send-keys", "-t", "tui", "w")
    wait_for(lambda t: "write the calibration to the vehicle?" in t, 10, "the write prompt")
    tmux("send-keys", "-t", "tui", "y")
    wait_for(lambda t: "all read back equal" in t, 30, "the write read back")
    assert (tmp / "screen.backup.params").exists()
    tmux("send-keys", "-t", "tui", "q")
    t0 = time.time()
    while time.time() - t0 < 10 and "sleep" not in tmux("list-panes", "-t", "tui", "-F", "#{pane_current_command}").stdout:
        time.sleep(0.2)
    assert "sleep" in tmux("list-panes", "-t", "tui", "-F", "#{pane_current_command}").stdout, "q after a save quits"


def test_replay_screen_without_hardware(tmp_path):
    import os
    csv = os.path.join(os.path.dirname(__file__), "..", "..", "data", "sample_session.csv")
    tmux("kill-server")
    tmux("new-session", "-d", "-s", "tui", "-x", "80", "-y", "24", f"{TUI} {csv} --speed 20 --out {tmp_path / 'r.json'}; sleep 30")
    try:
        s = wait_for(lambda t: "replay" in t and poses(t) >= 2, 30, "the replay ticking poses")
        assert "LINK UP" in s
        # No position: the magnetometer fit is normalized, and the screen says so (not "G").
        tmux("resize-window", "-t", "tui", "-x", "160", "-y", "40")
        s = wait_for(lambda t: re.search(r"mag\s+rms", t) is not None, 40, "the magnetometer fit")
        fit = [l for l in s.splitlines() if re.match(r"\s*mag\s+rms", l)][0]
        assert "(norm.)" in fit and " G" not in fit, fit
        cal = [l for l in s.splitlines() if re.match(r"\s*mag\s+raw", l)][0]
        assert re.search(r"cal \([^)]*\) \(norm\.\)", cal), cal
        # Offsets in the units of the M/b form: gauss, as the raw reading.
        assert re.search(r"bx=-?[\d.]+\+-[\d.e-]+ G", s), s
    finally:
        tmux("kill-server")


def test_eighty_columns_show_the_whole_magnetometer_phase(tmp_path):
    """At 80x24 (the smallest size): every coverage band with both caps, every magnetometer
    parameter, no line wider than the terminal."""
    import os
    csv = os.path.join(os.path.dirname(__file__), "..", "..", "data", "sample_session.csv")
    tmux("kill-server")
    tmux("new-session", "-d", "-s", "tui", "-x", "80", "-y", "24", f"{TUI} {csv} --speed 20 --out {tmp_path / 'r.json'}; sleep 30")
    try:
        s = wait_for(lambda t: "[MAG]" in t and re.search(r"mag\s+rms", t) is not None, 60, "the magnetometer fit at 80x24")
        lines = s.splitlines()
        assert all(len(l) <= 80 for l in lines)
        assert "S cap" in s and "N cap" in s and "S 43-79" in s
        for n in ("exx", "eyy", "ezz", "exy", "exz", "eyz", "bx", "by", "bz"):
            assert re.search(rf"\b{n}=", s), (n, s)
        assert "quit" in lines[-1]
    finally:
        tmux("kill-server")


def test_udp_with_nothing_connected_says_so():
    import socket
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    tmux("kill-server")
    tmux("new-session", "-d", "-s", "tui", "-x", "80", "-y", "24", f"{TUI} udp:{port}; sleep 30")
    try:
        s = wait_for(lambda t: "LINK" in t and ">" in t, 20, "the first screen")
        s = wait_for(lambda t: f"UDP port {port}" in t, 10, "the UDP hint")
        assert "by USB" not in s, s
    finally:
        tmux("kill-server")
