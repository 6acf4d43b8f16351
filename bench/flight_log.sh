#!/usr/bin/env bash
# Issue 14 item 8: a ~100 MB DataFlash flight (imucal-sim --flight 36000: 1.8M MAG, 0.9M ATT,
# BAT, GPS) read and flight-calibrated, whole process (best of N wall, with user/sys CPU and the
# load), and the reader alone (--list). Figures, not asserts.
# Usage: bench/flight_log.sh [build-dir] [runs]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}; N=${2:-3}
BATCH="$B/tools/imucal-batch/imucal-batch"
mkdir -p "$B/bench-data"
F="$B/bench-data/flight_100mb.bin"
[[ -f $F ]] || "$B/tools/imucal-sim/imucal-sim" --flight 36000 -o "$F" >/dev/null
echo "$(basename "$F"): $(awk "BEGIN{printf \"%.1f\", $(stat -c %s "$F")/1e6}") MB; load: $(cut -d' ' -f1-3 /proc/loadavg); best of $N"
best() {
  local label=$1 best_ms=999999 line=""; shift
  for _ in $(seq "$N"); do
    local t; /usr/bin/time -o "$B/bench-data/time.txt" -f "%e %U %S %M" "$@" >/dev/null 2>&1; t=$(tail -1 "$B/bench-data/time.txt")
    local ms; ms=$(awk -v w="${t%% *}" 'BEGIN{printf "%d", w*1000}')
    (( ms < best_ms )) && best_ms=$ms && line=$t
  done
  awk -v l="$label" -v t="$line" 'BEGIN{split(t, a, " "); printf "%-44s %6.2f s wall  %5.2f s user  %5.2f s sys  peak RSS %4.0f MB\n", l, a[1], a[2], a[3], a[4]/1024}'
}
best "read only (--list)" "$BATCH" -q --list "$F"
best "read + flight calibration (--sensors mag)" "$BATCH" -q --sensors mag --json "$B/bench-data/flight_100mb.json" "$F"
"$BATCH" -v --sensors mag "$F" 2>&1 | grep -E "^  time:" || true
