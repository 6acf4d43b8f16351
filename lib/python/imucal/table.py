"""Many inputs' results as one table: one row per input and sensor, written as CSV or Parquet.

A row holds the calibration (M and b), the 1-sigma of b and of every native parameter, the
residuals, the verdicts and coverage; a sensor that failed and an input that was refused get a
row too (status, error, message), so a fleet's table accounts for every file.

Units are in the column names. Where the unit depends on the row (a log gives m/s^2 and gauss, a
raw-count recording counts) the suffix names the row's unit column:
  _raw          in the row's raw_unit (b and its sigma)
  _cal_per_raw  calibrated_unit per raw_unit (M)
  _target       in the row's target_unit (residuals of |calibrated| - target)
  _native       the model's own parameter units (docs/json-schema.md: params, sigma)
"""
import math
import os

# Fixed columns, in order; sigma_*_native columns (one per native parameter name) follow.
COLUMNS = [
    "input", "format", "sensor", "instance", "status", "error", "message",
    "model", "solver", "raw_unit", "calibrated_unit", "target_unit", "target_value_target", "normalization_raw",
    *[f"M_{i}{j}_cal_per_raw" for i in (1, 2, 3) for j in (1, 2, 3)],
    "b_x_raw", "b_y_raw", "b_z_raw", "b_x_sigma_raw", "b_y_sigma_raw", "b_z_sigma_raw",
    "residual_before_rms_target", "residual_before_max_target", "residual_after_rms_target", "residual_after_max_target",
    "residual_n",
    "verdict", "checks_failed", "advice",
    "heading_error_deg", "tilt_error_deg", "inclination_deg",
    "coverage_gaps_pct", "coverage_variance_pct", "coverage_wobble_pct", "coverage_fit_error_pct",
    "samples_used", "distinct_orientations", "iterations", "termination", "condition",
    "firmware", "device_id", "slot",
    "field_source", "field_F_nT", "field_I_deg", "field_D_deg", "dip_mean_deg", "dip_spread_deg",
]
STATUSES = ("calibrated", "failed", "refused", "no_sensor")


def refusal(path, error):
    """The entry of an input that could not be read or calibrated at all (for results_table)."""
    return {"input": str(path), "error": str(error)}


def result_rows(result):
    """The rows of one input: a result dict of calibrate_file(), or refusal(path, error)."""
    base = {"input": result.get("input", "")}
    if "calibrations" not in result:  # refused: no document at all
        return [dict(base, status="refused", error="refused", message=result.get("error", ""))]
    base["format"] = result.get("format")
    base.update(_input_columns(result))
    rows = [dict(base, **_calibration_columns(c)) for c in result["calibrations"]]
    for f in result.get("failures", []):
        rows.append(dict(base, sensor=f.get("sensor"), instance=f.get("instance"), status="failed",
                         error=f.get("error"), message=f.get("message")))
    if not rows:  # read, but nothing in it to calibrate
        rows.append(dict(base, status="no_sensor", error="no_sensor",
                         message="; ".join(result.get("warnings", [])) or "no accelerometer or magnetometer stream"))
    return rows


def results_table(results):
    """One table (a list of dict rows, every row with the same columns) from many inputs'
    results: calibrate_file() dicts and refusal() entries, in the order given."""
    rows = [r for result in results for r in result_rows(result)]
    columns = table_columns(rows)
    return [{k: r.get(k) for k in columns} for r in rows]


def table_columns(rows):
    extra = sorted({k for r in rows for k in r if k not in COLUMNS})
    return COLUMNS + extra


def arrow_table(rows):
    """The rows as a pyarrow.Table (pyarrow is needed only here and for Parquet)."""
    import pyarrow as pa

    columns = table_columns(rows)
    return pa.table({k: [r.get(k) for r in rows] for k in columns})


def table_format(path):
    """'csv' or 'parquet' by the path's extension; ValueError for any other (check before a long run)."""
    low = str(path).lower()
    if low.endswith(".csv"):
        return "csv"
    if low.endswith((".parquet", ".pq")):
        return "parquet"
    raise ValueError(f"{path}: a table is written as .csv or .parquet (.pq), not as '{os.path.splitext(low)[1] or low}'")


def write_table(path, rows):
    """Writes the rows as CSV (.csv) or Parquet (.parquet, .pq), chosen by the extension."""
    if table_format(path) == "csv":
        _write_csv(str(path), rows)
    else:
        import pyarrow.parquet as pq

        pq.write_table(arrow_table(rows), str(path))


def read_table(path):
    """The rows of a table write_table() wrote (CSV values come back as strings, '' as None)."""
    path = str(path)
    if table_format(path) == "csv":
        import csv

        with open(path, newline="") as f:
            return [{k: (v if v != "" else None) for k, v in r.items()} for r in csv.DictReader(f)]
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def _write_csv(path, rows):
    import csv

    columns = table_columns(rows)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        for r in rows:
            w.writerow({k: _csv_value(r.get(k)) for k in columns})


def _csv_value(v):
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    return repr(v) if isinstance(v, float) else v  # repr: round-trip exact


def _input_columns(result):
    out = {}
    field = result.get("field") or {}
    out["field_source"] = field.get("source")
    for k in ("F_nT", "I_deg", "D_deg"):
        out[f"field_{k}"] = field.get(k)
    dip = result.get("dip") or {}
    out["dip_mean_deg"], out["dip_spread_deg"] = dip.get("mean_deg"), dip.get("spread_deg")
    return out


def _calibration_columns(c):
    out = {"sensor": c["sensor"], "instance": c["instance"], "status": "calibrated",
           "model": c.get("model"), "solver": c.get("solver"),
           "raw_unit": c.get("raw_unit"), "calibrated_unit": c.get("calibrated_unit")}
    target = c.get("target") or {}
    out["target_unit"], out["target_value_target"] = target.get("unit"), target.get("value")
    # Native parameters of a normalised fit live in raw / normalization (docs/json-schema.md).
    scale = c.get("normalization", 1.0) if c.get("normalized") else 1.0
    out["normalization_raw"] = c.get("normalization") if c.get("normalized") else None
    for i in range(3):
        for j in range(3):
            out[f"M_{i + 1}{j + 1}_cal_per_raw"] = c["M"][i][j]
    sigma = c.get("sigma") or {}
    for axis, v in zip("xyz", c["b"]):
        out[f"b_{axis}_raw"] = v
        s = sigma.get(f"b{axis}")
        out[f"b_{axis}_sigma_raw"] = None if s is None else s * scale
    for name, s in sigma.items():
        out[f"sigma_{name}_native"] = s
    out.update(_residual_columns(c.get("residual") or {}))
    out.update(_quality_columns(c.get("quality") or {}))
    for k in ("samples_used", "distinct_orientations", "iterations", "termination", "condition"):
        out[k] = c.get(k)
    device = c.get("device") or {}
    out["firmware"], out["device_id"], out["slot"] = device.get("firmware"), device.get("device_id"), device.get("slot")
    return out


def _residual_columns(res):
    out = {}
    for when in ("before", "after"):
        for stat in ("rms", "max"):
            out[f"residual_{when}_{stat}_target"] = (res.get(when) or {}).get(stat)
    out["residual_n"] = res.get("n")
    return out


def _quality_columns(q):
    checks = q.get("checks") or []
    cov = q.get("coverage") or {}
    return {
        "verdict": q.get("verdict"),
        # None when empty, so CSV ('' for None) gives back what Parquet does.
        "checks_failed": ";".join(f"{c.get('who')}:{c.get('name')}" for c in checks if c.get("pass") is False) or None,
        "advice": "; ".join(a if isinstance(a, str) else str(a) for a in q.get("advice") or []) or None,
        "heading_error_deg": q.get("heading_error_deg"),
        "tilt_error_deg": q.get("tilt_error_deg"),
        "inclination_deg": q.get("inclination_deg"),
        "coverage_gaps_pct": cov.get("gaps_pct"),
        "coverage_variance_pct": cov.get("variance_pct"),
        "coverage_wobble_pct": cov.get("wobble_pct"),
        "coverage_fit_error_pct": cov.get("fit_error_pct"),
    }
