"""imucal: accelerometer and magnetometer calibration (the C++ library libimucal, through
pybind11). Samples go in as NumPy arrays; results come out as plain dicts with the keys of
imucal-batch's JSON (docs/json-schema.md).

    import imucal, numpy as np
    r = imucal.calibrate_mag(np.loadtxt("mag.csv", delimiter=","), field_gauss=0.484)
    r["calibrations"][0]["M"], r["calibrations"][0]["b"]     # calibrated = M (raw + b)

    r = imucal.calibrate_file("flight.ulg", lat_deg=47.4, lon_deg=8.5)  # as imucal-batch does
    r = imucal.calibrate_combined(["f1.bin", "f2.bin"], sensors=["mag"])  # imucal-batch --combine
    log = imucal.read_log("flight.ulg")                     # any format imucal-batch reads
    s = imucal.Session()                                     # a live session for your link
    s.feed(data, now_us); link.write(s.poll(now_us)); s.snapshot()["instruction"]

    rows = imucal.results_table([imucal.calibrate_file(p) for p in logs])   # one row per input and sensor
    imucal.write_table("fleet.parquet", rows)               # or .csv (Parquet needs pyarrow)

The long calls (read_log, the calibrations, export, Session.poll/finish) release the GIL, so
threads (or Dask workers, examples/fleet) calibrate in parallel.
"""
from ._imucal import (  # noqa: F401
    Error,
    Session,
    calibrate_accel,
    calibrate_accel_points,
    calibrate_combined,
    calibrate_file,
    calibrate_mag,
    expected_field,
    export,
    read_log,
    version,
)
from .table import (  # noqa: F401
    arrow_table,
    read_table,
    refusal,
    result_rows,
    results_table,
    table_format,
    write_table,
)

__version__ = version()
