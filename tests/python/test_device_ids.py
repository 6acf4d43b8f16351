"""--export writes each calibration into the slot the firmware matches to the sensor (by device
id) with that id: real logs with calibration motion appended, the ids and slots read from the
file by pyulog and pymavlink."""
import json
import subprocess

import pytest

from conftest import BATCH, shared
from log_append import append_tlog, append_ulog, sim_recording


def params_of(path):
    """name -> value of a QGC .params (tab-separated) or an ArduPilot .param (NAME,VALUE) file."""
    out = {}
    for line in open(path):
        if line.startswith("#") or not line.strip():
            continue
        f = line.rstrip("\n").split("\t") if "\t" in line else line.rstrip("\n").split(",")
        out[f[2] if len(f) == 5 else f[0]] = float(f[3] if len(f) == 5 else f[1])
    return out


def export(path, tmp_path, *firmwares):
    args = [BATCH, "--json", str(tmp_path / "r.json")]
    for fw in firmwares:
        args += ["--export", fw]
    subprocess.run(args + [str(path)], capture_output=True, text=True)  # thin streams of the log fail: rc 1
    return json.load(open(tmp_path / "r.json"))


@pytest.mark.parametrize("name", ["px4_cubeorange_small.ulg", "px4_fmuv5_short.ulg"])
def test_px4_export_has_the_slot_of_the_device(name, tmp_path):
    from pyulog import ULog
    log = tmp_path / name
    u = append_ulog(shared("logs", "ulog", name), log, sim_recording(tmp_path))
    p = u.initial_parameters
    truth = {}
    for topic, kind in (("sensor_accel", "ACC"), ("sensor_mag", "MAG")):
        dev = int([d for d in u.data_list if d.name == topic and d.multi_id == 0][0].data["device_id"][0])
        slots = [n for n in range(4) if p.get(f"CAL_{kind}{n}_ID") == dev]
        assert len(slots) == 1, (topic, dev)
        truth[kind] = (slots[0], dev)
    r = export(log, tmp_path, "px4")
    assert {c["sensor"] for c in r["calibrations"]} == {"accel", "mag"}
    got = params_of(tmp_path / (log.stem + ".params"))
    for kind, (slot, dev) in truth.items():
        assert got[f"CAL_{kind}{slot}_ID"] == dev
        assert f"CAL_{kind}{slot}_XOFF" in got
        # no other slot of that kind is written
        assert [k for k in got if k.startswith(f"CAL_{kind}") and not k.startswith(f"CAL_{kind}{slot}_")] == []
    if name == "px4_fmuv5_short.ulg":
        assert truth["ACC"][0] == 2  # sensor_accel multi_id 0 is slot 2 there: matching is by id, not by index


def test_ardupilot_export_has_the_device_ids(tmp_path):
    from pymavlink import mavutil
    log = tmp_path / "sub.tlog"
    append_tlog(shared("logs", "tlog", "ardusub_small.tlog"), log, sim_recording(tmp_path))
    m = mavutil.mavlink_connection(str(log))
    ids = {}
    while True:
        x = m.recv_match(type="PARAM_VALUE")
        if x is None:
            break
        ids.setdefault(x.param_id, x.param_value)
    r = export(log, tmp_path, "ardupilot", "px4")
    assert {(c["sensor"], c["instance"]) for c in r["calibrations"]} == {("accel", 0), ("mag", 0)}
    got = params_of(tmp_path / "sub.param")
    assert got["INS_ACC_ID"] == ids["INS_ACC_ID"] and ids["INS_ACC_ID"] != 0
    assert got["COMPASS_DEV_ID"] == ids["COMPASS_DEV_ID"] and ids["COMPASS_DEV_ID"] != 0
    # An ArduPilot device id means nothing to PX4 (other device-type numbers): not written there.
    px4 = open(tmp_path / "sub.params").read()
    assert "CAL_ACC0_XOFF" in px4 and "CAL_ACC0_ID\t" not in px4 and "ardupilot's numbering" in px4


def test_an_old_px4_vehicle_magnetometer_is_the_primary_compass(tmp_path):
    """PX4 1.11 logs one vehicle_magnetometer without a device id: the voted primary compass. Its
    readings (read by pyulog) equal one sensor_mag instance's; that instance's device id is the
    compass imucal takes it for (CAL_MAG_PRIME's slot, not slot 0's)."""
    import numpy as np
    from pyulog import ULog
    path = shared("logs", "ulog", "px4_cubeorange_small.ulg")
    u = ULog(path)
    vm = [d for d in u.data_list if d.name == "vehicle_magnetometer"][0].data
    vm_mean = np.array([np.mean(vm[f"magnetometer_ga[{i}]"]) for i in range(3)])
    gap = {}
    for d in (d for d in u.data_list if d.name == "sensor_mag"):
        m = np.array([np.mean(d.data[a]) for a in "xyz"])
        gap[int(d.data["device_id"][0])] = float(np.linalg.norm(m - vm_mean))
    same = min(gap, key=gap.get)
    assert gap[same] < 0.01 < min(v for k, v in gap.items() if k != same), gap
    out = tmp_path / "r.json"
    subprocess.run([BATCH, "--sensors", "mag", "--json", str(out), path], capture_output=True, text=True)
    notes = json.load(open(out))["compasses"]["notes"]
    assert any(f"device id {same}" in n and "mag0" in n for n in notes), notes
