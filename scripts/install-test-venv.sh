#!/usr/bin/env bash
# The Python test tools (independent implementations the tests compare against) in ./.venv.
set -euo pipefail
cd "$(dirname "$0")/.."
[[ -x .venv/bin/python ]] || python3 -m venv .venv
.venv/bin/python -m pip install -q --disable-pip-version-check -r tests/python/requirements.txt
