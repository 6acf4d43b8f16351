#!/usr/bin/env bash
# Installs what is needed, builds everything and runs every test: the libFuzzer smoke run of
# the readers, parameter files, the live session and the calibration pipeline (60 s each under
# ASan+UBSan), then the whole ctest suite (C++ and Python). Under CI a venv that cannot be
# installed is an error, not a reason for the Python tests to skip.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh -DIMUCAL_BUILD_TESTS=ON -DIMUCAL_BUILD_BENCHMARKS=ON
if ! bash scripts/install-test-venv.sh; then
  [[ -n ${CI:-} ]] && { echo "error: the Python test venv could not be installed" >&2; exit 1; }
  echo "warning: the Python test venv could not be installed; those tests will skip" >&2
fi
if [[ ! -d ../shared/data ]]; then
  echo "note: ../shared/data is absent; the real-data tests will skip and say so" >&2
fi
if [[ -z ${IMUCAL_SKIP_FUZZ:-} ]]; then
  bash scripts/fuzz.sh "${IMUCAL_FUZZ_SECONDS:-60}"
fi
cd build
ctest --output-on-failure --parallel "$(nproc)" --timeout 900
