#!/usr/bin/env bash
# Peak memory of `imucal-batch --list` on a big CSV written by imucal-sim (issue 12, item 15):
# read_file() hands the reader 8 MiB at a time, so the peak stays flat whatever the file's size.
# A figure, not a timed test; exits 1 when the peak is over 64 MB.
# Usage: bench/list_memory.sh [build-dir] [rows]
set -euo pipefail
cd "$(dirname "$0")/.."
B=${1:-build}; ROWS=${2:-3000000}
mkdir -p "$B/bench-data"
CSV="$B/bench-data/list_${ROWS}.csv"
[[ -f $CSV ]] || "$B/tools/imucal-sim/imucal-sim" -o "$CSV" --rows "$ROWS" >/dev/null 2>&1
TIME=$(mktemp)
trap 'rm -f "$TIME"' EXIT
/usr/bin/time -v "$B/tools/imucal-batch/imucal-batch" -q --list "$CSV" >/dev/null 2>"$TIME"
kb=$(awk -F: '/Maximum resident set size/ {gsub(/ /, "", $2); print $2}' "$TIME")
wall=$(awk '/Elapsed \(wall clock\)/ {print $NF}' "$TIME")
bytes=$(stat -c %s "$CSV")
awk -v b="$bytes" -v kb="$kb" -v w="$wall" -v r="$ROWS" 'BEGIN{
  printf "imucal-batch --list of a %.0f MB CSV (--rows %d): peak RSS %.1f MB (%.2f x the file), wall %s\n",
         b/1e6, r, kb/1024, kb*1024/b, w }'
(( kb <= 64 * 1024 )) || { echo "over 64 MB: --list no longer streams" >&2; exit 1; }
