#!/usr/bin/env bash
# Installs what is needed, builds, and calibrates the bundled sample session.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh -DIMUCAL_BUILD_TESTS=OFF -DIMUCAL_BUILD_BENCHMARKS=OFF
mkdir -p build/demo
./build/tools/imucal-batch/imucal-batch --out build/demo data/sample_session.csv
echo "JSON result: build/demo/sample_session.json"
