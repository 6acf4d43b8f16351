#!/usr/bin/env bash
# Installs every build and test dependency of imucal from Debian packages.
# Idempotent: apt-get skips what is already installed. Needs root (or sudo).
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libceres-dev libgeographiclib-dev
  libusb-1.0-0-dev libncurses-dev
  libcli11-dev nlohmann-json3-dev libfmt-dev libmatio-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-venv python3-dev pybind11-dev
  clang libclang-rt-14-dev
  chromium fonts-dejavu-core tmux
)

SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if ((${#missing[@]})); then
  echo "imucal: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "imucal: all Debian packages present" >&2
fi
