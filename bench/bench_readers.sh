#!/usr/bin/env bash
# Whole-process throughput of reading logs: imucal-batch --list (decodes every sensor stream)
# beside pyulog / pymavlink on the same files in the same run, best of N. Figures, not asserts.
# Usage: bench/bench_readers.sh [build-dir] [runs]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}; N=${2:-3}
BATCH="$B/tools/imucal-batch/imucal-batch"
PY=.venv/bin/python
mkdir -p "$B/bench-data"
BIG="$B/bench-data/synthetic_500mb.ulg"
[[ -f $BIG ]] || "$B/tools/imucal-sim/imucal-sim" -o "$BIG" --ulog-mb 500
MID="$B/bench-data/synthetic_51mb.ulg"  # issue 16's 51 MB ULog
[[ -f $MID ]] || "$B/tools/imucal-sim/imucal-sim" -o "$MID" --ulog-mb 51
best() {  # prints the best wall time in ms of a command
  local best=999999999 s e d
  for _ in $(seq "$N"); do
    s=$(date +%s%N); "$@" >/dev/null 2>&1; e=$(date +%s%N)
    d=$(( (e - s) / 1000000 )); (( d < best )) && best=$d
  done
  echo "$best"
}
row() {  # file, reference label, reference command...
  local f=$1 label=$2; shift 2
  local mb; mb=$(awk "BEGIN{printf \"%.1f\", $(stat -L -c %s "$f")/1e6}")
  local ours theirs
  ours=$(best "$BATCH" -q --list "$f")
  theirs=$(best "$@")
  awk -v f="$(basename "$f")" -v mb="$mb" -v o="$ours" -v t="$theirs" -v l="$label" 'BEGIN{
    printf "%-36s %8.1f MB  imucal %7d ms %8.0f MB/s   %-9s %8d ms %7.1f MB/s   ratio %6.1fx\n",
           f, mb, o, mb/(o/1000), l, t, mb/(t/1000), t/o }'
}
echo "best of $N whole-process runs; $(uptime | sed 's/.*load/load/')"
for f in "$BIG" "$MID" ../shared/data/logs/ulog/px4_auavx21_sample.ulg ../shared/data/logs/ulog/px4_sitl_tagged_defaults.ulg; do
  [[ -f $f ]] && row "$f" pyulog $PY -c "import sys; from pyulog import ULog; ULog(sys.argv[1])" "$f"
done
for f in ../shared/data/logs/tlog/ardusub_baddata.tlog; do
  [[ -f $f ]] && row "$f" pymavlink $PY -c "
import sys
from pymavlink import mavutil
m = mavutil.mavlink_connection(sys.argv[1])
while m.recv_match() is not None: pass" "$f"
done
for f in ../shared/data/logs/dataflash/apm_copter_log171.bin; do
  [[ -f $f ]] && row "$f" pymavlink $PY -c "
import sys
from pymavlink import DFReader
r = DFReader.DFReader_binary(sys.argv[1])
while r.recv_msg() is not None: pass" "$f"
done
