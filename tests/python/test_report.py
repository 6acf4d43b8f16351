"""The HTML report: parses as HTML, one SVG per promised figure with labelled axes and the right
number of marks, self-contained (no scripts, nothing fetched), and renders non-empty in
headless Chromium at two widths."""
import json
import os
import shutil
import subprocess
import zlib
from html.parser import HTMLParser

import pytest

BATCH = os.environ["IMUCAL_BATCH"]
SAMPLE = os.path.join(os.path.dirname(__file__), "..", "..", "data", "sample_session.csv")


class Collect(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.figures, self.scripts, self.external = [], {}, 0, []
        self.cur = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "script":
            self.scripts += 1
        for k in ("src", "href"):
            if k in a and a[k] and (a[k].startswith("http") or a[k].startswith("//")):
                self.external.append(a[k])
        if tag == "svg":
            self.cur = {"id": a.get("data-figure"), "axis_labels": 0, "marks": 0, "intervals": 0, "cells": 0, "poses": 0}
            self.figures[a.get("data-figure")] = self.cur
        if self.cur is not None:
            cls = a.get("class", "")
            if tag == "circle" and cls == "mark":
                self.cur["marks"] += 1
            if tag == "rect" and cls == "interval":
                self.cur["intervals"] += 1
            if tag == "rect" and cls == "pose":
                self.cur["poses"] += 1
            if tag == "text" and cls == "axis-label":
                self.cur["axis_labels"] += 1
        self.stack.append(tag)

    def handle_endtag(self, tag):
        if tag == "svg":
            self.cur = None
        while self.stack and self.stack.pop() != tag:
            pass


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    html, js = d / "report.html", d / "r.json"
    subprocess.run([BATCH, "-q", "--report", str(html), "--json", str(js), SAMPLE], check=True)
    return html.read_text(), json.load(open(js)), d


def test_every_promised_figure_is_there_with_labelled_axes(report):
    html, result, _ = report
    p = Collect()
    p.feed(html)
    assert p.scripts == 0 and p.external == [], "the report must be self-contained"
    kinds = {}
    for fid, fig in p.figures.items():
        kinds.setdefault(fid.split("-")[1], []).append(fig)
        assert fig["axis_labels"] >= 1, fid
    for want in ["stream", "residual", "cost", "poses", "pitch", "sphere"]:
        assert want in kinds, want
    acc = next(c for c in result["calibrations"] if c["sensor"] == "accel")
    n_points = len(acc["points"])
    accel_figs = {fid.split("-")[1]: f for fid, f in p.figures.items() if fid.startswith("accel0")}
    # Raw stream: one shaded interval per hold, one mark per feature point and axis.
    assert accel_figs["stream"]["intervals"] == acc["still_detection"]["intervals"] == n_points
    assert accel_figs["stream"]["marks"] == 3 * n_points
    assert accel_figs["residual"]["marks"] == 2 * n_points           # before and after
    assert accel_figs["pitch"]["marks"] == 4 * n_points              # pitch, roll at g and at 1
    assert accel_figs["cost"]["marks"] == len(acc["cost_history"])
    assert accel_figs["poses"]["poses"] == 10
    mag_sphere = next(f for fid, f in p.figures.items() if fid.startswith("mag0-sphere"))
    assert mag_sphere["marks"] > 1000


def png_is_not_blank(path):
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    i, idat = 8, b""
    while i < len(data):
        n = int.from_bytes(data[i:i + 4], "big")
        if data[i + 4:i + 8] == b"IDAT":
            idat += data[i + 8:i + 8 + n]
        i += 12 + n
    raw = zlib.decompress(idat)
    return len(set(raw[::7])) > 20  # a blank page filters to a handful of byte values


@pytest.mark.parametrize("width", [480, 1280])
def test_renders_in_headless_chromium(report, width):
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (scripts/install-deps.sh installs it)")
    _, _, d = report
    png = d / f"shot_{width}.png"
    subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                    "--disable-background-networking", "--disable-component-update", "--disable-sync",
                    f"--user-data-dir={d}/profile_{width}", "--hide-scrollbars", f"--window-size={width},2000",
                    f"--screenshot={png}", f"file://{d}/report.html"], check=True, capture_output=True, timeout=120)
    assert png.stat().st_size > 5000
    assert png_is_not_blank(png)


def test_summary_page_over_several_inputs(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    shutil.copy(SAMPLE, a)
    shutil.copy(SAMPLE, b)
    summary = tmp_path / "summary.html"
    subprocess.run([BATCH, "-q", "--report", str(summary), str(a), str(b)], check=True)
    text = summary.read_text()
    assert text.count('class="input-row"') == 4          # 2 inputs x (accel, mag)
    assert (tmp_path / "a.html").exists() and (tmp_path / "b.html").exists()
    assert "Consistency across inputs" in text and "spread (sd)" in text
