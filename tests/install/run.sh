#!/usr/bin/env bash
# Installs the build into a temporary prefix and builds and runs an out-of-tree host against it
# (find_package(imucal CONFIG) and pkg-config).
set -euo pipefail
build=$1
src="$(cd "$(dirname "$0")" && pwd)"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > /dev/null
for f in bin/imucal-batch bin/imucal-tui share/man/man1/imucal-batch.1 share/man/man1/imucal-tui.1 \
         share/imucal/magnetic/wmm2025.wmm include/imucal/imucal.hpp include/imucal/imucal.h include/imucal/session.hpp; do
  [[ -e $tmp/prefix/$f ]] || { echo "not installed: $f"; exit 1; }
done
cmake -S "$src/consumer" -B "$tmp/b" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$tmp/b" > /dev/null
LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/b/consumer"
cmake -S "$src/consumer_c" -B "$tmp/c" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$tmp/c" > /dev/null
LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/c/consumer_c"
# The example plugin, built out of tree, loaded by the installed imucal-batch.
root="$src/../.."
cmake -S "$root/examples/plugin_iso_k" -B "$tmp/p" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$tmp/p" > /dev/null
out=$(LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/prefix/bin/imucal-batch" -q --plugin "$tmp/p/libimucal_iso_k.so" \
      --sensors mag --mag-model iso_k --json "$tmp/iso.json" "$root/data/sample_session.csv" 2>&1) || { echo "$out"; exit 1; }
grep -q '"model": "iso_k"' "$tmp/iso.json"
out=$(IMUCAL_PLUGIN_PATH="$tmp/p" LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/prefix/bin/imucal-batch" --help 2>&1)
# A plugin built for another ABI is refused with a message naming both.
cmake -S "$root/examples/plugin_iso_k" -B "$tmp/w" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DIMUCAL_EXAMPLE_WRONG_ABI=ON > /dev/null
cmake --build "$tmp/w" > /dev/null
set +e
out=$(LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/prefix/bin/imucal-batch" --plugin "$tmp/w/libimucal_iso_k.so" x.csv 2>&1)
rc=$?
set -e
# The example adds 1000 to the ABI of the installed header; the message names both numbers.
abi=$(sed -n 's/^#define IMUCAL_PLUGIN_ABI_VERSION \([0-9]*\)u.*/\1/p' "$tmp/prefix/include/imucal/plugin_abi.h")
[[ -n $abi && $rc -eq 2 ]] && grep -q "was built for plugin ABI $((abi + 1000)), this imucal .* has ABI $abi:" <<< "$out" ||
  { echo "ABI refusal wrong: rc $rc (installed ABI '$abi'): $out"; exit 1; }
echo "plugin: loaded, used, and a wrong ABI refused"
pc() { PKG_CONFIG_PATH="$tmp/prefix/lib/pkgconfig" pkg-config "$@"; }
pc --exists imucal imucal++
pc --modversion imucal
# pkg-config: the prefix is where the .pc file lies (whatever CMAKE_INSTALL_PREFIX said), the C
# flags carry nothing C++ (clang refuses -std=c++20 on a C file), imucal++ adds C++20 and Eigen.
[[ "$(realpath -m "$(pc --variable=prefix imucal)")" == "$(realpath "$tmp/prefix")" ]] \
  || { echo "imucal.pc is not relocatable: prefix=$(pc --variable=prefix imucal)"; exit 1; }
cflags=$(pc --cflags imucal)
if grep -q -- "-std=\|c++" <<< "$cflags"; then echo "imucal.pc has C++ flags in Cflags: $cflags"; exit 1; fi
for cc in cc clang; do
  command -v $cc > /dev/null || continue
  $cc -Wall -Werror $cflags "$src/consumer_c/main.c" -o "$tmp/pc_c_$cc" $(pc --libs imucal)
  LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/pc_c_$cc" > /dev/null
done
c++ $(pc --cflags imucal++) "$src/consumer/main.cpp" -o "$tmp/pc_cxx" $(pc --libs imucal++)
LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/pc_cxx" > /dev/null
echo "pkg-config: relocatable prefix, C without C++ flags, C++ with imucal++"
# The ground-station examples (C++ and C) against the installed package: a simulated PX4
# recording fed to a session; the fitted accelerometer offsets must match the simulator's truth.
cmake -S "$root/examples/ground_station" -B "$tmp/g" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$tmp/g" > /dev/null
"$build/tools/imucal-sim/imucal-sim" --tlog -o "$tmp/sim.tlog" --truth "$tmp/truth.json" 2> /dev/null
LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/g/ground_station" "$tmp/sim.tlog" > "$tmp/gs.txt" || { cat "$tmp/gs.txt"; exit 1; }
grep -q "^\[accelerometer\] poses" "$tmp/gs.txt" && grep -q "^\[magnetometer\]" "$tmp/gs.txt" && grep -q "CAL_ACC0_XOFF" "$tmp/gs.txt" \
  || { echo "ground_station output wrong:"; cat "$tmp/gs.txt"; exit 1; }
LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/g/ground_station_c" "$tmp/sim.tlog" > "$tmp/gsc.txt" || { cat "$tmp/gsc.txt"; exit 1; }
python3 - "$tmp/gsc.txt" "$tmp/truth.json" <<'PY'
import json, sys
text = open(sys.argv[1]).read()
doc = json.loads(text[text.index("\n{") + 1:text.index("\n}\n") + 2])
truth = json.load(open(sys.argv[2]))
acc = [c for c in doc["calibrations"] if c["sensor"] == "accel"][0]
for got, want in zip(acc["b"], truth["accel"]["b"]):
    assert abs(got - want) < 0.05, (acc["b"], truth["accel"]["b"])  # diag_k on a misaligned truth: cm/s^2
assert "CAL_ACC0_XOFF" in text and "phase 2 poses" in text and "phase 3 poses 10/10" in text
print("ground station examples: C++ and C hosts fed a tlog to a session; offsets", [round(v, 3) for v in acc["b"]])
PY
# The Python module from the installed prefix (no build tree on the path).
py="$root/.venv/bin/python"
[[ -x $py ]] || { echo "the test venv is missing (scripts/install-test-venv.sh)"; exit 1; }
site=$(ls -d "$tmp/prefix"/lib/python3*/site-packages)
(cd "$tmp" && PYTHONPATH="$site" "$py" - "$root/data/sample_session.csv" <<'PY'
import os, sys, imucal
assert os.environ["PYTHONPATH"] in imucal.__file__, imucal.__file__
log = imucal.read_log(sys.argv[1])
mag = [s for s in log["streams"] if s["sensor"] == "mag"][0]["values"]
r = imucal.calibrate_mag(mag)
print("python module from the prefix:", imucal.__file__, "b =", [round(x, 4) for x in r["calibrations"][0]["b"]])
PY
)
# A moved prefix still finds its WMM data (looked up relative to libimucal.so).
mv "$tmp/prefix" "$tmp/moved"
v=$(LD_LIBRARY_PATH="$tmp/moved/lib" "$tmp/moved/bin/imucal-batch" --version)
grep -q "magnetic models: $tmp/moved/share/imucal/magnetic" <<< "$v" || { echo "moved prefix: $v"; exit 1; }
# The epochs the build converted from ../shared/data/wmm are installed beside WMM2025.
if [[ -f $build/magnetic/wmm2015v2.wmm ]]; then
  grep -q "magnetic models: $tmp/moved/share/imucal/magnetic: wmm2010 wmm2015v2 wmm2020 wmm2025 wmmhr2025" <<< "$v" \
    || { echo "converted WMM epochs not installed: $v"; exit 1; }
fi
LD_LIBRARY_PATH="$tmp/moved/lib" "$tmp/moved/bin/imucal-batch" --field 47.4,8.5,400,2026-07-01 > /dev/null
grep -q -- "-I$tmp/moved/" <<< "$(PKG_CONFIG_PATH="$tmp/moved/lib/pkgconfig" pkg-config --cflags imucal)" \
  || { echo "moved prefix: imucal.pc still points elsewhere"; exit 1; }
echo "relocated prefix: WMM data found at $tmp/moved/share/imucal/magnetic"
# add_subdirectory: the host's targets get none of imucal's warning flags, and imucal's tests,
# tools, benchmarks and Python module stay out of the host's build.
cmake -S "$src/subdir" -B "$tmp/s" -G Ninja -DIMUCAL_SOURCE="$root" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmds=$(ninja -C "$tmp/s" -t commands host | grep -- "consumer/main.cpp")
if grep -q -- "-Werror\|-Wconversion\|-Wshadow" <<< "$cmds"; then echo "imucal's warnings leak into the host: $cmds"; exit 1; fi
targets=$(ninja -C "$tmp/s" -t targets all)
if grep -qE "(^|/)(imucal-batch|imucal-wmm-convert|unit_test|imucal_bench): |_imucal\.cpython" <<< "$targets"; then echo "add_subdirectory builds more than the library"; exit 1; fi
grep -q "libimucal.so" <<< "$targets" || { echo "add_subdirectory: no libimucal target"; exit 1; }
echo "add_subdirectory: library only, no flags imposed on the host"
