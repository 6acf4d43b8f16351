"""imucal.results_table / write_table: one row per input and sensor with the values of the result
documents, the same through CSV and Parquet; refused inputs and unknown extensions are clear."""
import json
import subprocess

import pytest

import imucal
from conftest import BATCH
from test_module import SIM


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("table")
    csv = tmp / "s.csv"
    subprocess.run([SIM, "--out", str(csv), "--seed", "5"], check=True, capture_output=True)
    text = tmp / "notes.txt"
    text.write_text("not a log\n")
    out = []
    for p in (csv, text, tmp / "missing.ulg"):
        try:
            out.append(imucal.calibrate_file(str(p), lat_deg=47.4, lon_deg=8.5))
        except imucal.Error as e:
            out.append(imucal.refusal(p, e))
    return tmp, out


def test_rows_carry_the_documents_values(results):
    tmp, docs = results
    rows = imucal.results_table(docs)
    assert all(list(r) == list(rows[0]) for r in rows)  # the same columns, in the same order
    doc = docs[0]
    cals = [r for r in rows if r["status"] == "calibrated"]
    assert [(r["sensor"], r["instance"]) for r in cals] == [(c["sensor"], c["instance"]) for c in doc["calibrations"]]
    for r, c in zip(cals, doc["calibrations"]):
        assert [r[f"M_{i}{j}_cal_per_raw"] for i in (1, 2, 3) for j in (1, 2, 3)] == sum(c["M"], [])
        assert [r["b_x_raw"], r["b_y_raw"], r["b_z_raw"]] == c["b"]
        assert r["residual_after_rms_target"] == c["residual"]["after"]["rms"]
        assert r["verdict"] == c["quality"]["verdict"]
        assert all(r[f"sigma_{name}_native"] == v for name, v in c["sigma"].items())
    refused = [r for r in rows if r["status"] == "refused"]
    assert [r["input"] for r in refused] == [str(tmp / "notes.txt"), str(tmp / "missing.ulg")]
    assert all(r["message"] for r in refused), refused


def test_b_sigma_is_in_raw_units_as_b_is(results, tmp_path):
    """b_*_sigma_raw scales the native sigma by the normalisation, as b relates to the native
    bx in imucal-batch's own document (an independent check of that convention)."""
    _, docs = results
    out = tmp_path / "b.json"
    subprocess.run([BATCH, "--json", str(out), "--lat", "47.4", "--lon", "8.5", docs[0]["input"]], capture_output=True)
    batch = json.load(open(out))
    checked = 0
    for c in batch["calibrations"]:
        scale = c["normalization"] if c["normalized"] else 1.0
        for axis, b in zip("xyz", c["b"]):
            assert b == pytest.approx(c["params"][f"b{axis}"] * scale, rel=1e-9, abs=1e-12)
            checked += 1
    assert checked == 6
    rows = imucal.results_table(docs[:1])
    for r, c in zip(rows, batch["calibrations"]):
        scale = c["normalization"] if c["normalized"] else 1.0
        assert r["b_x_sigma_raw"] == pytest.approx(c["sigma"]["bx"] * scale, rel=1e-12)


def test_csv_and_parquet_give_the_same_table(results, tmp_path):
    _, docs = results
    rows = imucal.results_table(docs)
    imucal.write_table(tmp_path / "t.csv", rows)
    imucal.write_table(tmp_path / "t.parquet", rows)
    from_csv, from_parquet = imucal.read_table(tmp_path / "t.csv"), imucal.read_table(tmp_path / "t.parquet")
    assert len(from_csv) == len(from_parquet) == len(rows)
    for r, c, p in zip(rows, from_csv, from_parquet):
        assert list(c) == list(p) == list(r)
        for k, v in r.items():
            assert p[k] == v, k
            assert c[k] == (None if v is None else str(v)), k  # floats round-trip exactly as text


def test_unknown_extension_is_refused_before_writing(tmp_path):
    with pytest.raises(ValueError, match=r"\.csv or \.parquet"):
        imucal.write_table(tmp_path / "t.xlsx", [])
    assert not (tmp_path / "t.xlsx").exists()
