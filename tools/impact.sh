#!/usr/bin/env bash
# The main job: installs what is missing, builds, runs the normal impact with the old and the new
# IMP at CFL 10 and writes the paper's Fig. 1 and Fig. 2 (PNG) under OUT (default out/impact).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/tools/setup.sh"
"$root/tools/build.sh"
exec /usr/bin/python3 "$root/tools/study.py" --impsph "${BUILD_DIR:-$root/build}/driver/impsph" \
  impact --out "${OUT:-$root/out/impact}" "$@"
