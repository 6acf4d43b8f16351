#!/usr/bin/env bash
# The live tests: imucal-tui against a simulated board (tests/live/fake_board.py) on a pty.
# Exits 77 (ctest: skipped) with the reason when the venv or tmux is missing.
set -uo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venv="$here/../../.venv"
if [[ ! -x $venv/bin/python ]] || ! "$venv/bin/python" -c "import pytest, pygeomag, pymavlink, numpy" 2>/dev/null; then
  echo "SKIP: the test venv ($venv) with pytest, pygeomag, pymavlink and numpy is missing: scripts/test.sh installs it"
  exit 77
fi
if ! command -v tmux >/dev/null; then
  echo "SKIP: tmux is missing (scripts/install-deps.sh installs it)"
  exit 77
fi
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider "$here" "$@"
