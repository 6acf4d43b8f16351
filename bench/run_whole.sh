#!/usr/bin/env bash
# Times whole imucal-batch runs (best of N wall-clock, process start to exit) on a synthetic
# 10^6-row CSV that imucal-sim writes, and on imu_tk's Xsens recording when ../shared is there.
# Usage: bench/run_whole.sh [build-dir] [runs]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}
N=${2:-5}
BATCH="$B/tools/imucal-batch/imucal-batch"
SIM="$B/tools/imucal-sim/imucal-sim"
mkdir -p "$B/bench-data"
CSV="$B/bench-data/rows1e6.csv"
[[ -f $CSV ]] || "$SIM" -o "$CSV" --rows 1000000 --seed 3
best() {
  local best=999 s e d
  for _ in $(seq "$N"); do
    s=$(date +%s%N); "$@" >/dev/null 2>&1 || true; e=$(date +%s%N)
    d=$(( (e - s) / 1000000 )); (( d < best )) && best=$d
  done
  printf '%6d ms  %s\n' "$best" "$*"
}
echo "file: $CSV ($(du -m "$CSV" | cut -f1) MB, 10^6 rows of t,ax..az,gx..gz,mx..mz); best of $N"
best "$BATCH" -q --sensors mag "$CSV"
best "$BATCH" -q --sensors accel "$CSV"
best "$BATCH" -q "$CSV"
best "$BATCH" -q --solver ellipsoid_lsq --sensors mag "$CSV"
X=../shared/data/imu_tk_xsens
if [[ -d $X ]]; then
  best "$BATCH" -q --accel-model misalign --gyro-file $X/xsens_gyro.mat $X/xsens_acc.mat
  best "$BATCH" -q $X/xsens_acc.mat
fi
