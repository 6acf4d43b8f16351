import json
import os
import subprocess

import pytest

BATCH = os.environ.get("IMUCAL_BATCH", "")
SHARED = os.environ.get("IMUCAL_SHARED_DATA", "")


def shared(*parts):
    p = os.path.join(SHARED, *parts)
    if not os.path.exists(p):
        pytest.skip(f"{p} is absent: the real-log tests need ../shared/data")
    return p


def imucal_list(path, tmp_path):
    out = tmp_path / "list.json"
    csv = tmp_path / "samples.csv"
    # The decoded values as the log holds them (the default undoes the firmware's calibration);
    # instance n of each sensor goes to samples.n.csv.
    subprocess.run([BATCH, "--list", "--json", str(out), "--export-samples", str(csv), "--export-samples-as", "logged", path],
                   check=True, capture_output=True)
    listing = json.load(open(out))
    samples = {}
    for name in sorted(os.listdir(tmp_path)):
        if not (name.startswith("samples.") and name.endswith(".csv")):
            continue
        with open(tmp_path / name) as f:
            f.readline()
            for line in f:
                c = line.rstrip("\n").split(",")
                stream = c[-1]
                kind = stream.rstrip("0123456789")
                off = {"accel": 1, "gyro": 4, "mag": 7}[kind]
                samples.setdefault(stream, []).append((round(float(c[0]) * 1e6), float(c[off]), float(c[off + 1]), float(c[off + 2])))
    return listing, samples


def stream_of(listing, sensor, source, source_instance):
    for s in listing["streams"]:
        if s["sensor"] == sensor and s["source"] == source and s["source_instance"] == source_instance:
            return s
    return None
