#!/usr/bin/env bash
# Issue 16: reading ArduPilot DataFlash logs, whole process, imucal-batch --list (every message
# found, the sensor streams, attitude, current, GPS decoded) beside pymavlink
# (DFReader.DFReader_binary + recv_msg() until None) on the same files in the same run: the real
# logs in ../shared/data/logs/dataflash and simulated flights of ~10 MB and ~100 MB. imucal best of
# N, pymavlink once (it takes seconds to a minute; its spread is small beside that). Figures,
# not asserts.
# Usage: bench/dataflash_vs_pymavlink.sh [build-dir] [runs] [skip-big]
#   skip-big: any third argument skips pymavlink on the ~100 MB flight (about a minute).
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}; N=${2:-3}; SKIP_BIG=${3:-}
BATCH="$B/tools/imucal-batch/imucal-batch"
PY=.venv/bin/python
[[ -x $PY ]] || PY=/work/main/.venv/bin/python
mkdir -p "$B/bench-data"
MID="$B/bench-data/flight_10mb.bin"
[[ -f $MID ]] || "$B/tools/imucal-sim/imucal-sim" --flight 3600 -o "$MID" >/dev/null
BIG="$B/bench-data/flight_100mb.bin"  # bench/flight_log.sh's
[[ -f $BIG ]] || "$B/tools/imucal-sim/imucal-sim" --flight 36000 -o "$BIG" >/dev/null
ms() {  # one run's wall time in ms
  local s e; s=$(date +%s%N); "$@" >/dev/null 2>&1; e=$(date +%s%N); echo $(( (e - s) / 1000000 ))
}
best() {
  local b=999999999 d
  for _ in $(seq "$N"); do d=$(ms "$@"); (( d < b )) && b=$d; done
  echo "$b"
}
pymavlink() {
  "$PY" -c "
import sys
from pymavlink import DFReader
r = DFReader.DFReader_binary(sys.argv[1])
while r.recv_msg() is not None: pass" "$1"
}
echo "imucal best of $N, pymavlink once; whole process; load $(cut -d' ' -f1-3 /proc/loadavg), $(nproc) cores"
for f in ../shared/data/logs/dataflash/*.bin "$MID" "$BIG"; do
  [[ -f $f ]] || continue
  mb=$(awk "BEGIN{printf \"%.1f\", $(stat -L -c %s "$f")/1e6}")
  ours=$(best "$BATCH" -q --list "$f")
  if [[ -n $SKIP_BIG && $f == "$BIG" ]]; then theirs=0; else theirs=$(ms pymavlink "$f"); fi
  awk -v f="$(basename "$f")" -v mb="$mb" -v o="$ours" -v t="$theirs" 'BEGIN{
    if (o < 1) o = 1
    printf "%-24s %7.1f MB  imucal %6d ms %7.0f MB/s", f, mb, o, mb/(o/1000)
    if (t > 0) printf "   pymavlink %7d ms %6.2f MB/s   ratio %6.0fx\n", t, mb/(t/1000), t/o
    else printf "   pymavlink skipped\n" }'
done
