#!/usr/bin/env bash
# Builds the libFuzzer targets with clang under AddressSanitizer + UndefinedBehaviorSanitizer
# and runs each for SECONDS (default 60) from a seed corpus: the sample logs beside the clone
# (when there) and small files the test suite writes. Exit 1 on any finding.
# Inputs that once were findings (tests/fuzz/regressions/<target>/) run first, every time.
# FUZZ_SEED (default 1) fixes libFuzzer's seed so that a CI run explores the same way each time;
# FUZZ_SEED=0 draws a new seed (for long runs by hand: FUZZ_SEED=0 scripts/fuzz.sh 1200).
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_PER_TARGET=${1:-60}
SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO="sudo"
if ! command -v clang++ >/dev/null || ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq && $SUDO apt-get install -y -qq --no-install-recommends clang libclang-rt-14-dev
fi
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
  -DIMUCAL_FUZZ=ON -DIMUCAL_BUILD_TESTS=OFF -DIMUCAL_BUILD_BENCHMARKS=OFF -DIMUCAL_BUILD_TOOLS=ON -DIMUCAL_WERROR=OFF > /dev/null
targets=(ulog dataflash tlog csv psp imutk_text session calibrate params)
cmake --build build-fuzz --parallel "$(nproc)" --target $(printf 'fuzz_%s ' "${targets[@]}") imucal-sim imucal-batch
corpus=build-fuzz/corpus
mkdir -p "$corpus"
seed() { local t=$1; shift; mkdir -p "$corpus/$t"; for f in "$@"; do [[ -f $f ]] && head -c 20000 "$f" > "$corpus/$t/$(basename "$f")"; done; true; }
seed ulog ../shared/data/logs/ulog/*.ulg
seed dataflash ../shared/data/logs/dataflash/*.bin
seed tlog ../shared/data/logs/tlog/*.tlog
seed psp ../shared/data/logs/psp/*.bin
# Warm-ups (temperature, barometer, an applied INS_TCAL1) and a flight (ATT, BAT, GPS time)
# reach the readers' thermal and flight paths without waiting for mutation to find them.
./build-fuzz/tools/imucal-sim/imucal-sim --warmup 60 --rate 20 -o "$corpus/warm.ulg" >/dev/null 2>&1
./build-fuzz/tools/imucal-sim/imucal-sim --warmup 60 --rate 20 --tcal-active -o "$corpus/warm.bin" >/dev/null 2>&1
./build-fuzz/tools/imucal-sim/imucal-sim --flight 30 -o "$corpus/flight.bin" >/dev/null 2>&1
seed ulog "$corpus/warm.ulg"
seed dataflash "$corpus/warm.bin" "$corpus/flight.bin"
./build-fuzz/tools/imucal-sim/imucal-sim -o "$corpus/sim.csv" --tumble 2 >/dev/null 2>&1
seed csv "$corpus/sim.csv" data/sample_session.csv
awk -F, 'NR>1 && NR<400 {print $1, $2, $3, $4}' data/sample_session.csv > "$corpus/imutk.txt"
seed imutk_text "$corpus/imutk.txt"
# The session hears bare frames: a simulated PX4 recording without the tlog timestamps.
./build-fuzz/tools/imucal-sim/imucal-sim --tlog -o "$corpus/sim.tlog" --tumble 2 >/dev/null 2>&1
mkdir -p "$corpus/session"
python3 - "$corpus/sim.tlog" "$corpus/session" <<'PY'
import sys
d, out, pos, frames = open(sys.argv[1], "rb").read(), sys.argv[2], 0, []
while pos + 10 <= len(d):
    n = 12 + d[pos + 9] if d[pos + 8] == 0xFD else 8 + d[pos + 9]
    frames.append(d[pos + 8:pos + 8 + n]); pos += 8 + n
for k in range(4):  # a few seeds: the start (heartbeat, parameters) and later IMU frames
    open(f"{out}/s{k}", "wb").write(bytes([k]) + b"".join(frames[k * 300:k * 300 + 400]))
PY
# The pipeline hears int16 records (fuzz_calibrate.cpp): simulated sessions at 30 Hz, which fit.
mkdir -p "$corpus/calibrate"
for s in 1 2; do
  ./build-fuzz/tools/imucal-sim/imucal-sim -o "$corpus/cal$s.csv" --rate 30 --tumble 20 --seed $s >/dev/null 2>&1
  python3 - "$corpus/cal$s.csv" "$corpus/calibrate/sim$s" $((s - 1)) <<'PY'
import csv, struct, sys
rows = list(csv.DictReader(open(sys.argv[1])))
clip = lambda v: max(-32767, min(32767, round(v)))
out = bytes([int(sys.argv[3]), 5])  # byte 1: 20 + 2 * 5 = 30 Hz
for r in rows:
    out += struct.pack("<9h", *[clip(float(r[k]) * 1e3) for k in ("ax", "ay", "az", "gx", "gy", "gz")],
                       *[clip(float(r[k]) * 1e4) for k in ("mx", "my", "mz")])
open(sys.argv[2], "wb").write(out[:65536])
PY
done
# Parameter files: what imucal exports for both firmwares, and a name=value text.
mkdir -p "$corpus/params"
./build-fuzz/tools/imucal-batch/imucal-batch --sensors accel,mag --export px4 --export ardupilot --out "$corpus/params" \
  data/sample_session.csv >/dev/null 2>&1 || true
rm -f "$corpus/params"/*.json
printf 'CAL_ACC0_ID=1\nCAL_ACC0_XOFF=0.1\nCAL_ACC0_XSCALE=1.01\nSENS_BOARD_ROT=4\nCAL_MAG0_ROT=-1\n' > "$corpus/params/plain.txt"
status=0
for t in "${targets[@]}"; do
  mkdir -p "$corpus/$t" build-fuzz/findings/$t
  regress=(tests/fuzz/regressions/$t/*)
  if [[ -e ${regress[0]} ]]; then
    if ! ./build-fuzz/tests/fuzz/fuzz_$t "${regress[@]}" > build-fuzz/regress_$t.log 2>&1; then
      echo "fuzz_$t: a regression input fails again"; tail -30 build-fuzz/regress_$t.log; status=1; continue
    fi
    echo "fuzz_$t: ${#regress[@]} regression inputs pass"
  fi
  echo "fuzz_$t: ${SECONDS_PER_TARGET} s"
  if ! ./build-fuzz/tests/fuzz/fuzz_$t -max_total_time="$SECONDS_PER_TARGET" -seed="${FUZZ_SEED:-1}" -rss_limit_mb=2048 -timeout=10 -max_len=65536 \
       -artifact_prefix=build-fuzz/findings/$t/ -print_final_stats=1 "$corpus/$t" 2> build-fuzz/fuzz_$t.log; then
    echo "fuzz_$t: FINDING (see build-fuzz/fuzz_$t.log and build-fuzz/findings/$t/)"; tail -30 build-fuzz/fuzz_$t.log; status=1
  else
    grep -E "stat::number_of_executed_units|stat::peak_rss_mb" build-fuzz/fuzz_$t.log | tr '\n' ' '; echo
  fi
done
exit $status
