#!/usr/bin/env bash
# The test command: installs what is missing (setup.sh: OpenMPI included), builds, runs the whole
# test suite (the distributed runs under mpirun -np 2 and -np 3 among it).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/tools/setup.sh"
"$root/tools/build.sh"
cd "${BUILD_DIR:-$root/build}"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1  # CI runs as root
ctest --output-on-failure -j "$(nproc)"
