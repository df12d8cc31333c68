#!/usr/bin/env bash
# Installs the Debian packages impsph needs, if any are missing (run as root, or with sudo).
set -euo pipefail
packages=(g++ cmake make libxsimd-dev libeigen3-dev libcli11-dev libfmt-dev nlohmann-json3-dev
          libgtest-dev libbenchmark-dev libbenchmark-tools python3-matplotlib python3-numpy python3-scipy valgrind
          libopenmpi-dev openmpi-bin zlib1g-dev pybind11-dev python3-pybind11 python3-pytest python3-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "impsph setup: installing ${missing[*]}" >&2
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi
