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
            self.cur = {"id": a.get("data-figure"), "axis_labels": 0, "marks": 0, "intervals": 0, "cells": [], "sections": [],
                        "poses": 0, "legend_bottoms": [], "frame_top": None, "x_ticks": []}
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
            if tag == "rect" and cls == "cell":
                self.cur["cells"].append(int(a["data-count"]))
            if tag == "rect" and cls == "section":
                self.cur["sections"].append(a["data-hit"] == "1")
            if tag == "rect" and cls == "legend-key":
                self.cur["legend_bottoms"].append(float(a["y"]) + float(a["height"]))
            if tag == "rect" and cls == "frame":
                self.cur["frame_top"] = float(a["y"])
            self.x_tick = tag == "text" and cls == "tick" and a.get("text-anchor") == "middle"
        self.stack.append(tag)

    def handle_data(self, data):
        if self.cur is not None and getattr(self, "x_tick", False):
            self.cur["x_ticks"].append(data)
            self.x_tick = False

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
    # Raw stream: one shaded interval per hold found or refused, one mark per feature point and axis.
    det = acc["still_detection"]
    assert det["intervals"] == n_points
    assert accel_figs["stream"]["intervals"] == len(det["holds"]) + len(det["not_holds"])
    assert accel_figs["stream"]["marks"] == 3 * n_points
    assert accel_figs["residual"]["marks"] == 2 * n_points           # before and after
    assert accel_figs["pitch"]["marks"] == 4 * n_points              # pitch, roll at g and at 1
    assert 1 <= accel_figs["cost"]["marks"] <= len(acc["cost_history"])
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


def test_legends_sit_above_the_data_and_iterations_are_whole(report):
    html, _, _ = report
    p = Collect()
    p.feed(html)
    plotted = [f for f in p.figures.values() if f["frame_top"] is not None]
    assert plotted
    for fig in plotted:
        for bottom in fig["legend_bottoms"]:
            assert bottom <= fig["frame_top"], (fig["id"], bottom, fig["frame_top"])
        if "-cost-" in fig["id"] or "-pitch-" in fig["id"] or "-residual-" in fig["id"] and fig["id"].startswith("accel"):
            assert fig["x_ticks"] and all(float(t).is_integer() for t in fig["x_ticks"]), (fig["id"], fig["x_ticks"])


def test_cost_figure_shows_the_change(report):
    """The cost plot's y values are the costs relative to the final one: on a linear axis the
    marks spread over the plot; every mark is a drawn iteration."""
    html, result, _ = report
    import re
    for c in result["calibrations"]:
        name = f'{c["sensor"]}{c["instance"]}'
        svg = re.search(rf'data-figure="{name}-cost-\d+".*?</svg>', html, re.S).group(0)
        ys = [float(v) for v in re.findall(r'<circle class="mark" cx="[\d.]+" cy="([\d.]+)"', svg)]
        assert len(ys) >= 1
        if len(ys) > 1:
            assert max(ys) - min(ys) > 50, (name, ys)  # pixels: the change fills the plot, not a flat line
        assert "(cost - final) / final" in svg


def test_report_has_uncertainty_coverage_dip_and_exports(report, tmp_path):
    html, result, d = report
    p = Collect()
    p.feed(html)
    mag = next(c for c in result["calibrations"] if c["sensor"] == "mag")
    acc = next(c for c in result["calibrations"] if c["sensor"] == "accel")
    cov = next(f for fid, f in p.figures.items() if fid.startswith("mag0-coverage"))
    assert cov["cells"] == mag["quality"]["coverage"]["cells"]  # 100 cells, the counts of the JSON
    assert cov["sections"] == mag["quality"]["coverage"]["geodesic"]
    assert f'heading error {mag["quality"]["heading_error_deg"]:.3g}' in html
    assert f'tilt error {acc["quality"]["tilt_error_deg"]:.3g}' in html
    assert f'{result["dip"]["mean_deg"]:.2f}' in html and 'class="dip"' in html
    # The parameter values the report shows are those --export writes.
    subprocess.run([BATCH, "-q", "--export", "px4", "--out", str(tmp_path), SAMPLE], check=True)
    want = {}
    for line in open(tmp_path / "sample_session.params"):
        if not line.startswith("#"):
            f = line.split("\t")
            want[f[2]] = float(f[3])
    import re
    table = re.search(r'<table class="export" data-firmware="px4">(.*?)</table>', html, re.S).group(1)
    got = {k: float(v) for k, v in re.findall(r'<tr class="export-row"><td class="l">(\w+)</td><td>([-\d.e+]+)</td>', table)}
    assert got.keys() == want.keys()
    for k, v in want.items():
        assert abs(got[k] - v) <= 1e-8 * max(1, abs(v)), k


def test_failed_input_gets_a_diagnostic_page(tmp_path):
    """Three poses only: the accelerometer fails; its page shows the raw stream with the holds
    found and refused, a table of each with its reasons, and the direction sphere."""
    import csv as _csv
    rows = list(_csv.reader(open(SAMPLE)))
    # The sample's first three holds (about 12 s at 100 Hz) and nothing else.
    three = tmp_path / "three.csv"
    with open(three, "w") as f:
        f.write(",".join(rows[0]) + "\n")
        for r in rows[1:1400]:
            f.write(",".join(r) + "\n")
    html_path, js = tmp_path / "three.html", tmp_path / "three.json"
    r = subprocess.run([BATCH, "--sensors", "accel", "--report", str(html_path), "--json", str(js), str(three)], capture_output=True, text=True)
    assert r.returncode == 1, r.stdout + r.stderr
    html, result = html_path.read_text(), json.load(open(js))
    fail = result["failures"][0]
    det = fail["still_detection"]
    p = Collect()
    p.feed(html)
    stream = next(f for fid, f in p.figures.items() if fid.startswith("accel0-diagstream"))
    assert stream["intervals"] == len(det["holds"]) + len(det["not_holds"]) and len(det["holds"]) >= 2
    sphere = next(f for fid, f in p.figures.items() if fid.startswith("accel0-diagsphere"))
    assert sphere["marks"] > 100
    assert html.count('<tr class="hold">') == len(det["holds"])
    assert html.count('<tr class="rejected">') == len(det["not_holds"])
    import html as _html
    for h in det["not_holds"]:
        assert _html.escape(h["why"], quote=False) in html
    assert _html.escape(fail["message"].split(" (")[0], quote=False) in html


def test_report_does_not_change_the_json(report, tmp_path):
    """--report once shifted the feature points' times in the JSON to the plot's axis."""
    _, with_report, _ = report
    js = tmp_path / "plain.json"
    subprocess.run([BATCH, "-q", "--json", str(js), SAMPLE], check=True)
    plain = json.load(open(js))
    for a, b in zip(with_report["calibrations"], plain["calibrations"]):
        assert [(p["t_begin_us"], p["t_end_us"]) for p in a["points"]] == [(p["t_begin_us"], p["t_end_us"]) for p in b["points"]]
    assert with_report.get("dip") == plain.get("dip")
