import json
import os
import signal
import subprocess
import sys
import time

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "python"))

BUILD = os.path.join(HERE, "..", "..", "build")  # ctest sets the variables; by hand, the default build
TUI = os.environ.get("IMUCAL_TUI", os.path.join(BUILD, "tools", "imucal-tui", "imucal-tui"))
BATCH = os.environ.get("IMUCAL_BATCH", os.path.join(BUILD, "tools", "imucal-batch", "imucal-batch"))
CODEC = os.environ.get("IMUCAL_CODEC_TOOL", os.path.join(BUILD, "tests", "codec_tool"))
SPEED = 6.0


class Board:
    """A running fake_board.py; `stop()` ends it and returns its final parameters."""

    def __init__(self, tmp, *args):
        self.dir = tmp
        self.link = str(tmp / "board")
        self.truth_path = str(tmp / "truth.json")
        self.state_path = str(tmp / "state.json")
        self.log = open(tmp / "board.log", "w")
        self.proc = subprocess.Popen(
            [sys.executable, os.path.join(HERE, "fake_board.py"), "--link", self.link, "--speed", str(SPEED),
             "--truth", self.truth_path, "--state", self.state_path, *args],
            stdout=self.log, stderr=subprocess.STDOUT)
        for _ in range(200):
            if os.path.lexists(self.link):
                break
            time.sleep(0.02)
        assert os.path.lexists(self.link), "the fake board did not start"
        self.truth = json.load(open(self.truth_path))

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(timeout=10)
        self.log.close()
        return json.load(open(self.state_path)) if os.path.exists(self.state_path) else {}


@pytest.fixture
def board(tmp_path):
    boards = []

    def start(*args):
        b = Board(tmp_path, *args)
        boards.append(b)
        return b

    yield start
    for b in boards:
        b.stop()


def run_tui(*args, timeout=240):
    return subprocess.run([TUI, *args], capture_output=True, text=True, timeout=timeout)
