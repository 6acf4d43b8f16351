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


def repo_files():
    out = set()
    for base, dirs, files in os.walk(ROOT):
        dirs[:] = [d for d in dirs if d not in (".git", ".venv", "build") and not d.startswith("build")]
        out.update(files)
    return out


def test_docs_cite_only_what_the_repository_has():
    """README, docs/*.md and the man pages cite no document outside the repository (the
    engineers' shared notes are not shipped): every *.md they name exists here, no § marks."""
    names = repo_files()
    pages = [os.path.join(ROOT, "README.md")] + [os.path.join(ROOT, "docs", f) for f in os.listdir(os.path.join(ROOT, "docs"))
                                                 if f.endswith(".md")]
    pages += [os.path.join(ROOT, "docs", "man", f) for f in os.listdir(os.path.join(ROOT, "docs", "man"))]
    for page in pages:
        text = open(page).read()
        assert "shared/docs" not in text and "§" not in text, page
        for md in re.findall(r"([A-Za-z0-9_.-]+\.md)\b", text):
            assert os.path.basename(md) in names, f"{page} cites {md}, which is not in the repository"


def test_readme_cmake_is_the_consumer_the_tests_build():
    readme = open(os.path.join(ROOT, "README.md")).read()
    m = re.search(r"A host needs (\w+) lines of CMake.*?```cmake\n(.*?)```", readme, re.S)
    assert m, "README lost its CMake snippet"
    lines = [l for l in m.group(2).splitlines() if l.strip()]
    words = {"three": 3, "four": 4, "five": 5, "six": 6}
    assert len(lines) == words[m.group(1)], (m.group(1), lines)
    consumer = open(os.path.join(ROOT, "tests", "install", "consumer", "CMakeLists.txt")).read()
    assert m.group(2).strip() == consumer.strip()


def test_sources_cite_only_what_the_repository_has():
    """The installed headers and every source, test and script cite docs of this repository or
    public upstream sources, never the engineers' notes (mavlink.md §3, formats.md §6, ...)."""
    names = repo_files()
    this = os.path.abspath(__file__)
    cited = 0
    for top in ("lib", "plugins", "tools", "tests", "examples", "bench", "scripts"):
        for base, dirs, files in os.walk(os.path.join(ROOT, top)):
            dirs[:] = [d for d in dirs if d not in ("regressions", "__pycache__")]
            for f in files:
                path = os.path.join(base, f)
                if not f.endswith((".hpp", ".h", ".cpp", ".c", ".py", ".sh", ".txt", ".in")) or os.path.abspath(path) == this:
                    continue
                text = open(path, errors="replace").read()
                assert "shared/docs" not in text and "§" not in text, path
                for md in re.findall(r"([A-Za-z0-9_.-]+\.md)\b", text):
                    cited += 1
                    assert os.path.basename(md) in names, f"{path} cites {md}, which is not in the repository"
    assert cited > 5  # the walk saw the sources (docs/live.md, docs/models.md, ...)
