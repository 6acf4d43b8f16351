#!/usr/bin/env bash
# Runs the Python tests in the project's venv; exits 77 (ctest: skipped) with the reason when
# the venv or its packages could not be installed.
set -uo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/../../.venv"
if [[ ! -x $venv/bin/python ]] || ! "$venv/bin/python" -c "import pytest, pygeomag, pyulog, pymavlink, dask.distributed, pyarrow" 2>/dev/null; then
  echo "SKIP: the test venv ($venv) with pytest, pygeomag, pyulog, pymavlink, dask[distributed] and pyarrow is missing: scripts/test.sh installs it"
  exit 77
fi
exec "$venv/bin/python" -m pytest -q "$here" "$@"
