"""The compass check's verdicts and suggestions on real logs and imucal-sim flights, against
independent truth: pyulog's device ids (one physical compass is checked once), pymavlink's
sample counts (a compass too thin to calibrate gets no verdict, never COMPASS_USE = 0), and the
simulator's compasses (ArduPilot's three slots; the messages name each compass's own slot)."""
import json
import os
import re
import subprocess

import pytest

from conftest import BATCH, shared
from log_append import SIM


def batch_json(path, tmp_path, *args):
    out = tmp_path / "r.json"
    r = subprocess.run([BATCH, "--json", str(out), *args, str(path)], capture_output=True, text=True)
    return json.load(open(out)), r


@pytest.mark.parametrize("name", ["px4_sitl_events.ulg", "px4_cubeorange_small.ulg", "px4_fmuv5_short.ulg",
                                  "px4_sitl_tagged_defaults.ulg"])
def test_px4_compass_logged_twice_is_checked_once(name, tmp_path):
    from pyulog import ULog
    path = shared("logs", "ulog", name)
    u = ULog(path, ["sensor_mag", "vehicle_magnetometer"])
    devices = set()
    for d in u.data_list:
        devices |= {int(x) for x in d.data.get("device_id", []) if x}  # vehicle_magnetometer of old PX4 has none
    res, _ = batch_json(path, tmp_path, "--sensors", "mag")
    comp = res.get("compasses")
    if comp is None:
        return
    ids = [k["device_id"] for k in comp["ranking"] if k["device_id"]]
    assert len(ids) == len(set(ids)), comp["ranking"]
    assert len(comp["ranking"]) <= len(devices)
    slots = re.findall(r"CAL_MAG(\d)_PRIO", " ".join(comp["suggestions"]))
    assert len(slots) == len(set(slots)), comp["suggestions"]


def test_too_thin_compasses_get_no_verdict(tmp_path):
    from pymavlink import DFReader
    path = shared("logs", "dataflash", "apm_truncated_80k.bin")
    r = DFReader.DFReader_binary(path)
    n = {}
    while (m := r.recv_msg()) is not None:
        if m.get_type().startswith("MAG"):
            n[m.get_type()] = n.get(m.get_type(), 0) + 1
    assert n and max(n.values()) < 100  # below what imucal calibrates
    res, _ = batch_json(path, tmp_path)
    comp = res["compasses"]
    for k in comp["ranking"]:
        assert not k["judged"] and not k["trusted"] and k["priority"] == 0
        assert "too few to calibrate" in k["why"], k["why"]
    assert not any(s.startswith(("COMPASS_USE", "CAL_MAG", "COMPASS_PRIO")) for s in comp["suggestions"]), comp["suggestions"]


def test_sphere_method_on_a_flight_disables_nothing(tmp_path):
    log = tmp_path / "f1.bin"
    subprocess.run([SIM, "--flight", "120", "-o", str(log)], check=True, capture_output=True)
    res, r = batch_json(log, tmp_path, "--method", "sphere")
    assert not any(s.startswith("COMPASS_USE") for s in res["compasses"]["suggestions"]), res["compasses"]
    assert "NOT TRUSTED, 0 mG" not in r.stdout


def test_four_compasses_export_three_slots(tmp_path):
    log, truth = tmp_path / "f4.bin", tmp_path / "t.json"
    subprocess.run([SIM, "--flight", "120", "--flight-compasses", "4", "-o", str(log), "--truth", str(truth)], check=True,
                   capture_output=True)
    assert len(json.load(open(truth))["compasses"]) == 4
    res, r = batch_json(log, tmp_path, "--export", "ardupilot")  # beside the JSON
    assert "EXPORT FAILED" not in r.stdout, r.stdout
    text = open(tmp_path / "f4.param").read()
    for n in ("", "2", "3"):
        assert f"COMPASS_OFS{n}_X," in text
    assert "COMPASS_OFS4" not in text and "not exported" in text
    assert "no calibration slot" in r.stdout and "ardupilot slot 3" not in r.stdout
    known = {f"COMPASS_PRIO{n}_ID" for n in (1, 2, 3)} | {"COMPASS_USE", "COMPASS_USE2", "COMPASS_USE3", "COMPASS_PRIMARY"}
    for s in res["compasses"]["suggestions"]:
        name = s.split(" ")[0]
        assert not name.startswith("COMPASS_") or name in known or re.fullmatch(r"COMPASS_ORIENT[23]?", name), s


def test_check_messages_name_each_compass_slot(tmp_path):
    from pymavlink import DFReader
    log = tmp_path / "f3.bin"
    subprocess.run([SIM, "--flight", "120", "--flight-compasses", "3", "-o", str(log)], check=True, capture_output=True)
    r = DFReader.DFReader_binary(str(log))
    ids = {}
    while (m := r.recv_msg()) is not None:
        if m.get_type() == "PARM" and m.Name.startswith("COMPASS_DEV_ID"):
            ids[m.Name] = int(m.Value)
    res, _ = batch_json(log, tmp_path, "--sensors", "mag")
    for c in res["calibrations"]:
        slot = c["instance"]  # MAG instance n is ArduPilot's compass slot n; its id is COMPASS_DEV_ID, ID2, ID3
        assert c["device"]["device_id"] == ids["COMPASS_DEV_ID" + ("" if slot == 0 else str(slot + 1))]
        msgs = " ".join(k["message"] for k in c["quality"]["checks"])
        assert f"COMPASS_OFS{'' if slot == 0 else slot + 1}_X" in msgs and f"CAL_MAG{slot}_XOFF" in msgs, msgs
        other = [s for s in range(3) if s != slot]
        assert not any(f"CAL_MAG{s}_XOFF" in msgs for s in other), msgs


def test_summary_counts_the_sensors_calibrated(tmp_path):
    """The last line counts what happened: the simulator's second compass, mounted turned, fails
    its fit here (the JSON says so); the other two are calibrated."""
    log = tmp_path / "f3.bin"
    subprocess.run([SIM, "--flight", "120", "--flight-compasses", "3", "--flight-rotate", "2", "-o", str(log)], check=True,
                   capture_output=True)
    res, r = batch_json(log, tmp_path, "--sensors", "mag")
    done, failed = len(res["calibrations"]), len(res["failures"])
    assert f"{done} of {done + failed} sensors calibrated" in r.stderr, r.stderr
    assert done >= 1


def test_tlog_without_vehicle_time_says_why_the_date_is_today(tmp_path):
    from pymavlink import mavutil
    path = shared("logs", "tlog", "ardusub_small.tlog")
    m = mavutil.mavlink_connection(path)
    vehicle_times = [x for x in iter(lambda: m.recv_match(type="SYSTEM_TIME"), None) if x.get_srcSystem() != 255 and x.time_unix_usec > 0]
    res, r = batch_json(path, tmp_path, "--sensors", "mag")
    if vehicle_times:
        pytest.skip("this tlog has a vehicle SYSTEM_TIME")
    assert res["field"]["date_source"] == "today"
    assert "no vehicle time" in r.stdout and "no GPS time in the input" not in r.stdout


def test_date_outside_the_models_is_a_usage_error(tmp_path):
    r = subprocess.run([BATCH, "--date", "1900-01-01", "--lat", "10", "--lon", "10", "x.csv"], capture_output=True, text=True)
    assert r.returncode == 2 and "outside the magnetic models" in r.stderr and "2010" in r.stderr
