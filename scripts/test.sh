#!/usr/bin/env bash
# Installs what is needed, builds everything and runs every test: the libFuzzer smoke run of
# each reader (60 s each under ASan+UBSan), then the whole ctest suite (C++ and Python).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh -DIMUCAL_BUILD_TESTS=ON -DIMUCAL_BUILD_BENCHMARKS=ON
bash scripts/install-test-venv.sh || echo "warning: the Python test venv could not be installed; those tests will skip" >&2
if [[ ! -d ../shared/data ]]; then
  echo "note: ../shared/data is absent; the real-data tests will skip and say so" >&2
fi
if [[ -z ${IMUCAL_SKIP_FUZZ:-} ]]; then
  bash scripts/fuzz.sh "${IMUCAL_FUZZ_SECONDS:-60}"
fi
cd build
ctest --output-on-failure --parallel "$(nproc)" --timeout 900
