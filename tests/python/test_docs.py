"""The library guide's code excerpts are still in the example files that the tests build and run,
and the Python examples run against the module."""
import os
import re
import subprocess
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
SIM = os.environ.get("IMUCAL_SIM", os.path.join(ROOT, "build", "tools", "imucal-sim", "imucal-sim"))


def test_every_excerpt_is_in_its_example():
    doc = open(os.path.join(ROOT, "docs", "library.md")).read()
    blocks = re.findall(r"<!-- example: (\S+) -->\n```\w*\n(.*?)```", doc, re.S)
    assert len(blocks) >= 7
    for path, code in blocks:
        text = open(os.path.join(ROOT, path)).read()
        assert code in text, f"docs/library.md excerpt is not in {path} any more:\n{code}"


def run_example(name, *args):
    env = dict(os.environ)
    return subprocess.run([sys.executable, os.path.join(ROOT, "examples", "python", name), *args],
                          capture_output=True, text=True, env=env, timeout=300)


def test_python_examples_run(tmp_path):
    p = run_example("calibrate_log.py", os.path.join(ROOT, "data", "sample_session.csv"), "47.4", "8.5")
    assert p.returncode == 0, p.stderr
    assert "b = [" in p.stdout and "residual rms" in p.stdout
    tlog = tmp_path / "sim.tlog"
    subprocess.run([SIM, "--tlog", "-o", str(tlog)], check=True, capture_output=True)
    p = run_example("session_replay.py", str(tlog))
    assert p.returncode == 0, p.stderr
    assert "[accelerometer] poses" in p.stdout and "CAL_ACC0_XOFF" in p.stdout
