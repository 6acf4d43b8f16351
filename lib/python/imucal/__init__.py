"""imucal: accelerometer and magnetometer calibration (the C++ library libimucal, through
pybind11). Samples go in as NumPy arrays; results come out as plain dicts with the keys of
imucal-batch's JSON (docs/json-schema.md).

    import imucal, numpy as np
    r = imucal.calibrate_mag(np.loadtxt("mag.csv", delimiter=","), field_gauss=0.484)
    r["calibrations"][0]["M"], r["calibrations"][0]["b"]     # calibrated = M (raw + b)

    r = imucal.calibrate_file("flight.ulg", lat_deg=47.4, lon_deg=8.5)  # as imucal-batch does
    log = imucal.read_log("flight.ulg")                     # any format imucal-batch reads
    s = imucal.Session()                                     # a live session for your link
    s.feed(data, now_us); link.write(s.poll(now_us)); s.snapshot()["instruction"]
"""
from ._imucal import (  # noqa: F401
    Error,
    Session,
    calibrate_accel,
    calibrate_accel_points,
    calibrate_file,
    calibrate_mag,
    expected_field,
    export,
    read_log,
    version,
)

__version__ = version()
