#!/usr/bin/env bash
# Installs the build into a temporary prefix and builds and runs an out-of-tree host against it
# (find_package(imucal CONFIG) and pkg-config).
set -euo pipefail
build=$1
src="$(cd "$(dirname "$0")" && pwd)"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" > /dev/null
cmake -S "$src/consumer" -B "$tmp/b" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$tmp/b" > /dev/null
LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/b/consumer"
cmake -S "$src/consumer_c" -B "$tmp/c" -G Ninja -DCMAKE_PREFIX_PATH="$tmp/prefix" -DCMAKE_BUILD_TYPE=Release > /dev/null
cmake --build "$tmp/c" > /dev/null
LD_LIBRARY_PATH="$tmp/prefix/lib" "$tmp/c/consumer_c"
PKG_CONFIG_PATH="$tmp/prefix/lib/pkgconfig" pkg-config --exists imucal
PKG_CONFIG_PATH="$tmp/prefix/lib/pkgconfig" pkg-config --modversion imucal
