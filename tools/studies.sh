#!/usr/bin/env bash
# Regenerates every study under docs/ (tables, reports, figures) from a built impsph: about two
# hours on 2 cores (the paper's own set-up, "paper", is 40 minutes of it; "fair" runs one thread,
# one run at a time, for its wall times). STUDIES="impact cost" runs some of them; the runs themselves go to WORK (default
# out/studies), only their tables, reports and figures are copied into docs/.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
impsph="${BUILD_DIR:-$root/build}/driver/impsph"
work="${WORK:-$root/out/studies}"
study() { OMP_WAIT_POLICY=PASSIVE /usr/bin/python3 "$root/tools/study.py" --impsph "$impsph" "$@"; }
# The top-level files of a study's output (not its runs/) into a docs folder.
publish() { mkdir -p "$2"; find "$1" -maxdepth 1 -type f -exec cp {} "$2/" \; ; }

for s in ${STUDIES:-impact cost defaults stability dispersion accuracy scaling fair paper}; do
  echo "== $s ($(date -u +%H:%M:%S))"
  case $s in
    impact) study impact --out "$work/impact" --threads 1
            cp "$work/impact/"*.png "$root/docs/" ;;
    cost) study cost --out "$work/cost" --threads 2 && publish "$work/cost" "$root/docs" ;;
    defaults) study defaults --out "$work/defaults" --jobs 2 && publish "$work/defaults" "$root/docs" ;;
    stability) study stability --out "$work/stability" --jobs 2 && publish "$work/stability" "$root/docs" ;;
    dispersion) study dispersion --out "$work/dispersion" --jobs 2 && publish "$work/dispersion" "$root/docs" ;;
    accuracy) study accuracy --out "$work/accuracy" --nx 32 --scenes normal-impact,acoustic-wave,taylor-green \
                --machs 0.1,0.01 --t-flow 0.1 --tols "" --iter-caps "" --jobs 2
              publish "$work/accuracy" "$root/docs/accuracy"
              for d in "$work/accuracy"/*_ma*/; do publish "$d" "$root/docs/accuracy/$(basename "$d")"; done ;;
    scaling) study scaling --out "$work/scaling" --threads 2 && publish "$work/scaling" "$root/docs" ;;
    fair) study fair --out "$work/fair" --docs "$root/docs/fair" ;;
    paper) study impact --out "$work/paper" --preset aquagpusph --jobs 2 --threads 1 --docs "$root/docs/paper_preset" ;;
    *) echo "unknown study $s" >&2; exit 2 ;;
  esac
done
