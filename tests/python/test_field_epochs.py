"""Every WMM epoch against an independent implementation (PyPI pygeomag 1.1.0 and its own copies
of NOAA's coefficient files), the model chosen by the date at the epoch boundaries, the warning
outside 2010-2030, and the real logs' field: the WMM epoch of their GPS date (worked out here
with pymavlink, pyulog and datetime), not WMM2025 today."""
import json
import os
import statistics
import subprocess
from datetime import datetime, timedelta, timezone

import pytest
from pygeomag import GeoMag

from conftest import BATCH, SHARED, shared

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
COF = {"wmm2010": "WMM_2010.COF", "wmm2015v2": "WMM_2015v2.COF", "wmm2020": "WMM_2020.COF", "wmm2025": "WMM_2025.COF",
       "wmmhr2025": "WMMHR_2025.COF"}
# NOAA's validity of each model (the WMM reports): the date picks the model whose span holds it.
SPANS = [("wmm2010", 2010.0, 2015.0), ("wmm2015v2", 2015.0, 2020.0), ("wmm2020", 2020.0, 2025.0), ("wmm2025", 2025.0, 2030.0)]
PLACES = [(80, 0, 0), (0, 120, 0), (-80, -120, 0), (47.397, 8.545, 0.5), (-35.36, 149.17, 0.6), (64.8, -147.7, 10)]
_MODELS = {}


def truth(name):
    if name not in _MODELS:
        _MODELS[name] = GeoMag(coefficients_file="wmm/" + COF[name], high_resolution=name.startswith("wmmhr"))
    return _MODELS[name]


def epoch_of(year):
    for name, a, b in SPANS:
        if a <= year < b:
            return name
    return "wmm2010" if year < 2010 else "wmm2025"


def need_epochs():
    """The other epochs exist only when the build found ../shared/data/wmm."""
    if not os.path.exists(os.path.join(SHARED, "wmm", "WMM2010.COF")):
        pytest.skip(f"{SHARED}/wmm is absent: only the bundled WMM2025 is built, the other epochs need ../shared/data")


def field(lat, lon, alt_m, date, *args, env=None):
    p = subprocess.run([BATCH, "--field", f"{lat},{lon},{alt_m},{date}", "--json", "-", *args], capture_output=True, text=True,
                       env=env)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout), p.stderr


def assert_field(mine, ref, tol_nT=0.01):
    for key, theirs in [("X_nT", ref.x), ("Y_nT", ref.y), ("Z_nT", ref.z), ("F_nT", ref.f), ("H_nT", ref.h)]:
        assert mine[key] == pytest.approx(theirs, abs=tol_nT), key
    assert mine["I_deg"] == pytest.approx(ref.i, abs=1e-4)
    assert mine["D_deg"] == pytest.approx(ref.d, abs=1e-4)


@pytest.mark.parametrize("name,years", [("wmm2010", [2010.0, 2012.5, 2014.99]), ("wmm2015v2", [2015.0, 2017.5, 2019.99]),
                                        ("wmm2020", [2020.0, 2022.5, 2024.99]), ("wmm2025", [2025.0, 2027.5, 2029.99])])
def test_each_epoch_matches_pygeomag(name, years):
    if name != "wmm2025":
        need_epochs()
    for year in years:
        for lat, lon, h_km in PLACES:
            mine, _ = field(lat, lon, h_km * 1000, year)
            assert mine["model"] == name, (year, mine["model"])
            assert_field(mine, truth(name).calculate(glat=lat, glon=lon, alt=h_km, time=year))


def test_high_resolution_model_matches_pygeomag():
    need_epochs()
    for year in [2025.0, 2027.5, 2029.99]:
        for lat, lon, h_km in PLACES:
            mine, _ = field(lat, lon, h_km * 1000, year, "--field-model", "wmmhr")
            assert mine["model"] == "wmmhr2025"
            ref = truth("wmmhr2025").calculate(glat=lat, glon=lon, alt=h_km, time=year)
            assert_field(mine, ref)
    # The crustal field is there: WMMHR differs from WMM2025 by more than NOAA's rounding.
    hr, _ = field(47.397, 8.545, 500, 2026.5, "--field-model", "wmmhr")
    wmm, _ = field(47.397, 8.545, 500, 2026.5)
    assert max(abs(hr[k] - wmm[k]) for k in ("X_nT", "Y_nT", "Z_nT")) > 5


def test_model_changes_exactly_at_the_epoch_boundaries():
    need_epochs()
    for boundary in [2015.0, 2020.0, 2025.0]:
        for year in [boundary - 1e-4, boundary]:
            mine, _ = field(-35.36, 149.17, 600, year)
            assert mine["model"] == epoch_of(year), year
            assert_field(mine, truth(epoch_of(year)).calculate(glat=-35.36, glon=149.17, alt=0.6, time=year))


def test_dates_outside_2010_to_2030_warn_and_use_the_nearest_epoch():
    for date, name in [("2031-03-01", "wmm2025"), ("2009-06-01", "wmm2010")]:
        if name != "wmm2025":
            need_epochs()
        mine, err = field(10, 10, 0, date)
        assert mine["model"] == name
        assert "the WMM epochs cover 2010.0-2030.0" in err
        assert any("the WMM epochs cover 2010.0-2030.0" in w for w in mine["warnings"])
    for date in ["2010-01-02", "2029-12-30"]:
        mine, err = field(10, 10, 0, date)
        assert "2010.0-2030.0" not in err, date


def utc_of_gps(week, ms):
    # GPS time leads UTC by the leap seconds since 1980: 17 s from 2015-07-01, 18 s from 2017-01-01.
    t = datetime(1980, 1, 6, tzinfo=timezone.utc) + timedelta(weeks=week, milliseconds=ms)
    leap = 18 if t >= datetime(2017, 1, 1, 0, 0, 18, tzinfo=timezone.utc) else 17
    assert t >= datetime(2015, 7, 1, tzinfo=timezone.utc)
    return t - timedelta(seconds=leap)


def decimal_year(t):
    start = datetime(t.year, 1, 1, tzinfo=timezone.utc)
    return t.year + (t - start).total_seconds() / (datetime(t.year + 1, 1, 1, tzinfo=timezone.utc) - start).total_seconds()


def dataflash_gps(path):
    from pymavlink import mavutil
    log = mavutil.mavlink_connection(path)
    fixes = []
    while (m := log.recv_match(type=["GPS", "GPS2"])) is not None:
        d = m.to_dict()
        week, ms = (d["GWk"], d["GMS"]) if "GWk" in d else (d.get("Week", 0), d.get("TimeMS", 0))
        if d["Status"] >= 3 and week > 0:
            fixes.append((utc_of_gps(week, ms), d["Lat"], d["Lng"], d["Alt"]))
    return fixes


def batch_field(path, tmp_path, *args, env=None):
    out = tmp_path / "r.json"
    subprocess.run([BATCH, "--sensors", "mag", "--json", str(out), *args, path], capture_output=True, env=env)
    return json.load(open(out))


def test_real_dataflash_log_gets_the_field_of_its_gps_date(tmp_path):
    path = shared("logs", "dataflash", "apm_copter_log171.bin")
    need_epochs()
    fixes = dataflash_gps(path)
    assert len(fixes) > 100
    t = sorted(f[0] for f in fixes)[len(fixes) // 2]
    lat, lon, alt = (statistics.median(f[k] for f in fixes) for k in (1, 2, 3))
    assert t.year == 2015  # a 2015 flight near Canberra
    doc = batch_field(path, tmp_path)
    f = doc["field"]
    assert f["date"] == t.strftime("%Y-%m-%d")
    assert f["date_source"] == "gps:GPS"
    assert f["model"] == epoch_of(decimal_year(t)) == "wmm2015v2"
    assert f["year"] == pytest.approx(decimal_year(t), abs=1 / 365)
    assert (f["position"]["lat_deg"], f["position"]["lon_deg"]) == (pytest.approx(lat, abs=1e-5), pytest.approx(lon, abs=1e-5))
    assert_field(f, truth("wmm2015v2").calculate(glat=lat, glon=lon, alt=alt / 1000, time=decimal_year(t)), tol_nT=1)
    assert f["warnings"] == []


def test_real_log_date_given_wins_and_absent_epochs_fall_back_with_a_warning(tmp_path):
    path = shared("logs", "dataflash", "apm_copter_log171.bin")
    f = batch_field(path, tmp_path, "--date", "2021-03-01")["field"]
    assert (f["model"], f["date"], f["date_source"]) == ("wmm2020" if os.path.exists(os.path.join(SHARED, "wmm")) else "wmm2025",
                                                         "2021-03-01", "user")
    # Only the bundled model installed: WMM2025, extrapolated back to 2015, and the reason said.
    env = dict(os.environ, IMUCAL_MAGNETIC_PATH=os.path.join(ROOT, "data", "magnetic"))
    doc = batch_field(path, tmp_path, env=env)
    f = doc["field"]
    assert f["model"] == "wmm2025"
    assert f["date"] == "2015-11-21"
    assert any("wmm2015v2 (the model for 2015-11-21) is not installed" in w for w in f["warnings"])
    assert any("outside wmm2025's validity" in w for w in f["warnings"])
    p = f["position"]
    ref = truth("wmm2025").calculate(glat=p["lat_deg"], glon=p["lon_deg"], alt=p["alt_m"] / 1000, time=f["year"],
                                     allow_date_outside_lifespan=True)
    assert_field(f, ref)


def ulog_gps(path):
    """UTC times of the 3D fixes per GPS topic (PX4 logs sensor_gps and vehicle_gps_position)."""
    from pyulog import ULog
    out = {}
    for d in ULog(path, ["vehicle_gps_position", "sensor_gps"]).data_list:
        v = d.data
        if "time_utc_usec" in v:
            t = [int(v["time_utc_usec"][i]) for i in range(len(v["time_utc_usec"])) if v["time_utc_usec"][i] > 0 and v["fix_type"][i] >= 3]
            if t:
                out[d.name] = t
    return out


@pytest.mark.parametrize("name", ["px4_cubeorange_small.ulg", "px4_sitl_tagged_defaults.ulg", "px4_sitl_events.ulg",
                                  "px4_fmuv5_short.ulg"])
def test_real_ulog_gets_the_epoch_of_its_gps_date(name, tmp_path):
    path = shared("logs", "ulog", name)
    topics = ulog_gps(path)
    if not topics:
        pytest.skip(f"{name} has no GPS time")
    t = datetime.fromtimestamp(statistics.median(sum(topics.values(), [])) / 1e6, tz=timezone.utc)
    if epoch_of(decimal_year(t)) != "wmm2025":
        need_epochs()
    f = batch_field(path, tmp_path)["field"]
    assert f["date"] == t.strftime("%Y-%m-%d")
    assert f["date_source"] in ["gps:" + topic for topic in topics]
    assert f["model"] == epoch_of(decimal_year(t))
    p = f["position"]
    assert_field(f, truth(f["model"]).calculate(glat=p["lat_deg"], glon=p["lon_deg"], alt=p["alt_m"] / 1000, time=decimal_year(t)),
                 tol_nT=1)


def test_python_takes_the_field_model_by_name():
    import imucal
    need_epochs()
    f = imucal.expected_field(47.397, 8.545, 500, "2026-07-02", field_model="wmmhr")
    assert f["model"] == "wmmhr2025"
    assert_field(f, truth("wmmhr2025").calculate(glat=47.397, glon=8.545, alt=0.5, time=f["year"]))
    doc = imucal.calibrate_file(os.path.join(ROOT, "data", "sample_session.csv"), lat_deg=47.4, lon_deg=8.5, date="2016-05-01",
                                field_model="wmmhr")
    assert doc["field"]["model"] == "wmm2015v2"  # no WMMHR before 2025: the epoch of the date, and a warning
    assert any("wmmhr2025 covers 2025.0-2030.0 only" in w for w in doc["field"]["warnings"])
    with pytest.raises(Exception, match="field_model"):
        imucal.calibrate_file(os.path.join(ROOT, "data", "sample_session.csv"), field_model="igrf")
