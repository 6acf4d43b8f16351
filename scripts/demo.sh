#!/usr/bin/env bash
# Installs what is needed, builds, and calibrates the bundled sample session: once as a recorded
# file (imucal-batch), once through the live session as if a PX4 streamed it (imucal-tui
# replaying a simulated MAVLink recording, no hardware needed).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh -DIMUCAL_BUILD_TESTS=OFF -DIMUCAL_BUILD_BENCHMARKS=OFF
mkdir -p build/demo
./build/tools/imucal-batch/imucal-batch --out build/demo data/sample_session.csv
echo "JSON result: build/demo/sample_session.json"
./build/tools/imucal-sim/imucal-sim --tlog -o build/demo/px4_session.tlog
./build/tools/imucal-tui/imucal-tui build/demo/px4_session.tlog --auto --speed 0 -q --out build/demo/live.json
echo "live-session result: build/demo/live.json (and live.params for PX4); try the screen: ./build/tools/imucal-tui/imucal-tui build/demo/px4_session.tlog --speed 4"
