"""The motors' throttle when the log has no CTUN (ArduPilot) or actuator_motors/actuator_controls_0
(PX4): from the motor outputs' PWM, ArduPilot RCOU and PX4 actuator_outputs, checked against
pymavlink's and pyulog's decodes of the real logs and the PWM range their parameters give."""
import re

import numpy as np
import pytest

import imucal
from conftest import shared

mavutil = pytest.importorskip("pymavlink.mavutil")


def hide_ctun(path, tmp_path):
    """A copy of the log whose CTUN format is renamed, so no reader finds CTUN (the file itself
    stays where it is)."""
    data = bytearray(open(path, "rb").read())
    m = re.search(rb"\xa3\x95\x80(.)(.)CTUN", bytes(data), re.S)
    assert m, "the log defines CTUN"
    data[m.start() + 5:m.start() + 9] = b"CTUX"
    out = tmp_path / "no_ctun.bin"
    out.write_bytes(bytes(data))
    return str(out)


def test_ardupilot_rcou_when_no_ctun(tmp_path):
    path = shared("logs", "dataflash", "apm_copter_log171.bin")
    m = mavutil.mavlink_connection(path)
    params, rcou = {}, []
    while True:
        x = m.recv_match(type=["PARM", "RCOU"])
        if x is None:
            break
        if x.get_type() == "PARM":
            params.setdefault(x.Name, x.Value)
        else:
            pwm = [v for v in (x.Ch1, x.Ch2, x.Ch3, x.Ch4) if v > 0]
            if pwm:
                rcou.append((x.TimeMS * 1000, np.mean(pwm)))
    # Copter 3.3 has no MOT_PWM_MIN/MAX and no SERVOn_FUNCTION: RC3's range, the first four channels.
    assert "MOT_PWM_MIN" not in params and "SERVO1_FUNCTION" not in params
    lo, hi = params["RC3_MIN"], params["RC3_MAX"]
    want = np.clip((np.array([p for _, p in rcou]) - lo) / (hi - lo), 0, 1)
    log = imucal.read_log(hide_ctun(path, tmp_path))
    got = np.array(log["throttle"]["throttle"])
    assert len(got) == len(want) > 10000
    np.testing.assert_allclose(got, want, atol=1e-12)
    np.testing.assert_array_equal(np.array(log["throttle"]["t_us"]), np.array([t for t, _ in rcou]))
    assert max(got) > 0.3  # it flew
    assert any("RCOU" in w and "RC3_MIN/MAX" in w and "1,2,3,4" in w for w in log["warnings"]), log["warnings"]


def test_ardupilot_ctun_is_kept_when_logged():
    path = shared("logs", "dataflash", "apm_copter_log171.bin")
    m = mavutil.mavlink_connection(path)
    ctun = [x.ThrOut / 1000 for x in iter(lambda: m.recv_match(type="CTUN"), None)]
    log = imucal.read_log(path)
    np.testing.assert_allclose(log["throttle"]["throttle"], np.clip(ctun, 0, 1), atol=1e-12)
    assert not any("RCOU" in w for w in log["warnings"])


def test_px4_actuator_outputs_when_no_motors_or_controls():
    from pyulog import ULog
    path = shared("logs", "ulog", "px4_fmuv5_short.ulg")
    u = ULog(path)
    names = {d.name for d in u.data_list}
    assert "actuator_outputs" in names and "actuator_motors" not in names and "actuator_controls_0" not in names
    p = u.initial_parameters
    # Per-output PWM_MAIN_MINn/MAXn are -1 (unset) in this log: PWM_MAIN_MIN/MAX.
    assert p["PWM_MAIN_MIN1"] < 0 and "PWM_MAIN_FUNC1" not in p
    lo, hi = p["PWM_MAIN_MIN"], p["PWM_MAIN_MAX"]
    d = next(d for d in u.data_list if d.name == "actuator_outputs" and d.multi_id == 0)
    out = np.column_stack([d.data[f"output[{i}]"] for i in range(4)]).astype(float)
    # Each output over its range (a motor below the minimum is off: 0), then the mean.
    want = [np.mean(np.clip((r[r > 0] - lo) / (hi - lo), 0, 1)) for r in out if (r > 0).any()]
    log = imucal.read_log(path)
    got = log["throttle"]["throttle"]
    assert len(got) == len(want) > 50
    np.testing.assert_allclose(got, want, atol=1e-6)
    assert any("actuator_outputs" in w and "PWM_MAIN_MIN/MAX" in w for w in log["warnings"]), log["warnings"]


def test_px4_actuator_controls_win_over_outputs():
    from pyulog import ULog
    path = shared("logs", "ulog", "px4_auavx21_sample.ulg")
    u = ULog(path)
    c = next(d for d in u.data_list if d.name == "actuator_controls_0")
    log = imucal.read_log(path)
    want = np.clip(c.data["control[3]"].astype(float), 0, 1)
    want = want[np.isfinite(want)]
    np.testing.assert_allclose(log["throttle"]["throttle"], want, atol=1e-6)
    assert not any("actuator_outputs" in w for w in log["warnings"])
