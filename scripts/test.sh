#!/usr/bin/env bash
# Installs what is needed, builds everything and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh -DIMUCAL_BUILD_TESTS=ON -DIMUCAL_BUILD_BENCHMARKS=ON
bash scripts/install-test-venv.sh || echo "warning: the Python test venv could not be installed; those tests will skip" >&2
if [[ ! -d ../shared/data ]]; then
  echo "note: ../shared/data is absent; the real-data tests will skip and say so" >&2
fi
cd build
ctest --output-on-failure --parallel "$(nproc)" --timeout 900
