"""imucal-batch --field against an independent WMM implementation (PyPI pygeomag), at NOAA's
WMM2025 test points and a spread of others."""
import json
import os
import subprocess
import tempfile

import pytest
from pygeomag import GeoMag

from geo_truth import normal_gravity

BATCH = os.environ["IMUCAL_BATCH"]

# (decimal year, height km, lat, lon): NOAA's WMM2025 report test points and some more.
POINTS = [
    (2025.0, 0, 80, 0), (2025.0, 0, 0, 120), (2025.0, 0, -80, 240),
    (2025.0, 100, 80, 0), (2025.0, 100, 0, 120), (2025.0, 100, -80, 240),
    (2027.5, 0, 80, 0), (2027.5, 0, 0, 120), (2027.5, 0, -80, 240),
    (2027.5, 100, 80, 0), (2027.5, 100, 0, 120), (2027.5, 100, -80, 240),
    (2026.3, 0.5, 47.397, 8.545), (2029.9, 10, -33.9, 151.2), (2025.5, 3, 39.9, 116.4),
]


@pytest.fixture(scope="module")
def model():
    return GeoMag(coefficients_file="wmm/WMM_2025.COF")


@pytest.mark.parametrize("year,h_km,lat,lon", POINTS)
def test_field_matches_pygeomag(model, year, h_km, lat, lon):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "f.json")
        subprocess.run([BATCH, "--field", f"{lat},{lon},{h_km * 1000},{year}", "--json", out],
                       check=True, capture_output=True)
        mine = json.load(open(out))
    ref = model.calculate(glat=lat, glon=lon if lon <= 180 else lon - 360, alt=h_km, time=year)
    for key, theirs in [("F_nT", ref.f), ("H_nT", ref.h), ("X_nT", ref.x), ("Y_nT", ref.y), ("Z_nT", ref.z)]:
        assert mine[key] == pytest.approx(theirs, abs=0.1), key
    assert mine["I_deg"] == pytest.approx(ref.i, abs=0.01)
    assert mine["D_deg"] == pytest.approx(ref.d, abs=0.01)
    assert mine["model"] == "wmm2025"
    assert mine["g_mps2"] == pytest.approx(normal_gravity(lat, h_km * 1000), abs=2e-4)


def test_bad_positions_are_usage_errors():
    for arg in ["91,0", "0,0,1e8", "abc,1", "1"]:
        p = subprocess.run([BATCH, "--field", arg], capture_output=True, text=True)
        assert p.returncode == 2, arg
        assert "imucal-batch:" in p.stderr


def test_dates_outside_the_model_warn():
    p = subprocess.run([BATCH, "--field", "10,10,0,2031-06-01"], capture_output=True, text=True)
    assert p.returncode == 0
    assert "outside wmm2025's validity" in p.stderr
