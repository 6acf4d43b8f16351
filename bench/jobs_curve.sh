#!/usr/bin/env bash
# Files per second of `imucal-batch --jobs N` over many files, for N = 1, 2, 3, 4 (or the list
# given), in one run, calibrated (the whole pipeline) and listed, over two sets:
# - the real logs of ../shared/data/logs, each taken R times (as links under distinct names, so
#   every one writes its own result): one 3 s log dominates this set;
# - many similar files: 12 simulated calibration sessions and 12 simulated flights (imucal-sim,
#   CSV sessions and 300 s DataFlash flights, seeds 1..12) plus the real logs once.
# Best of `runs`; prints the machine's load average beside the figures, since this machine's
# two cores are shared. Figures, not asserts.
# Usage: bench/jobs_curve.sh [build-dir] [repeat] [runs] [jobs...]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}; R=${2:-8}; N=${3:-3}; shift $(( $# < 3 ? $# : 3 ))
JOBS=("$@"); [[ ${#JOBS[@]} -gt 0 ]] || JOBS=(1 2 3 4)
BATCH="$B/tools/imucal-batch/imucal-batch"
SIM="$B/tools/imucal-sim/imucal-sim"
LOGS=../shared/data/logs
TMP=$(mktemp -d); trap 'rm -rf "$TMP"' EXIT
mkdir -p "$TMP/in" "$TMP/out" "$TMP/sim"
files=()
while IFS= read -r f; do files+=("$f"); done < <(find "$LOGS" -type f \( -name '*.ulg' -o -name '*.bin' -o -name '*.tlog' \) | sort)
(( ${#files[@]} > 0 )) || { echo "no logs in $LOGS" >&2; exit 1; }
inputs=()
for r in $(seq "$R"); do
  i=0
  for f in "${files[@]}"; do  # numbered: ardusub_small.bin and .tlog would share a result name
    i=$((i + 1)); l="$TMP/in/r${r}_${i}_$(basename "$f")"
    ln -s "$(realpath "$f")" "$l"; inputs+=("$l")
  done
done
best_ms() {
  local best=999999999 s e d
  for _ in $(seq "$N"); do
    s=$(date +%s%N); "$@" >/dev/null 2>&1 || true; e=$(date +%s%N)
    d=$(( (e - s) / 1000000 )); (( d < best )) && best=$d
  done
  echo "$best"
}
curve() {  # files...
  local one_cal=0 one_list=0 cal lst j
  printf '%-6s %22s %22s\n' "--jobs" "calibrate files/s" "--list files/s"
  for j in "${JOBS[@]}"; do
    cal=$(best_ms "$BATCH" -q --jobs "$j" --out "$TMP/out" "$@")
    lst=$(best_ms "$BATCH" -q --list --jobs "$j" "$@")
    (( one_cal == 0 )) && one_cal=$cal && one_list=$lst
    awk -v j="$j" -v n="$#" -v c="$cal" -v l="$lst" -v c1="$one_cal" -v l1="$one_list" 'BEGIN{
      printf "%-6d %10.1f (%4.2fx) %5d ms %7.1f (%4.2fx) %5d ms\n", j, n/(c/1000), c1/c, c, n/(l/1000), l1/l, l }'
  done
}
echo "${#inputs[@]} files (${#files[@]} logs of $LOGS x $R), best of $N; $(uptime | sed 's/.*load/load/')"
curve "${inputs[@]}"
similar=()
for s in $(seq 12); do
  "$SIM" -o "$TMP/sim/cal_$s.csv" --seed "$s" >/dev/null 2>&1
  "$SIM" -o "$TMP/sim/flight_$s.bin" --flight 300 --seed "$s" >/dev/null 2>&1
  similar+=("$TMP/sim/cal_$s.csv" "$TMP/sim/flight_$s.bin")
done
i=0
for f in "${files[@]}"; do i=$((i + 1)); l="$TMP/sim/real_${i}_$(basename "$f")"; ln -s "$(realpath "$f")" "$l"; similar+=("$l"); done
echo "${#similar[@]} files (12 simulated sessions, 12 simulated flights, the ${#files[@]} real logs), best of $N; $(uptime | sed 's/.*load/load/')"
curve "${similar[@]}"
echo "$(uptime | sed 's/.*load/load/') after"
