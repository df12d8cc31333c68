#!/usr/bin/env bash
# Records the golden tables: tests/golden/record.sh IMPSPH_BINARY [DEST] (DEST defaults to this
# folder). Run it only from a commit whose results are the reference, and write that commit into
# SOURCE (the test prints it on a mismatch).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
exe=$(realpath "$1")
dest=${2:-$here}
archs=$("$exe" info | sed -n 's/.*(available: \(.*\))/\1/p')
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
while IFS='|' read -r name args restart; do
  name=$(echo "$name" | xargs); args=$(echo "$args" | xargs); restart=$(echo "${restart:-}" | xargs)
  [[ -z "$name" || "$name" == \#* ]] && continue
  # Residuals are the IMP's iterations: an explicit scheme refuses --log-residuals.
  log=--log-residuals
  [[ " $args " =~ \ --scheme\ (rk4|heun|symplectic)\  ]] && log=
  for arch in $archs; do
    out="$dest/$arch/$name"
    rm -rf "$out" "$work/a" "$work/b"
    mkdir -p "$out"
    if [[ -n "$restart" ]]; then
      IMPSPH_SIMD=$arch "$exe" run $args --quiet $log --checkpoint-every "$restart" --out "$work/a"
      IMPSPH_SIMD=$arch "$exe" run --restart "$work/a/$(printf 'checkpoint_%06d.impsph' "$restart")" --quiet --out "$work/b"
      src="$work/b"
    else
      IMPSPH_SIMD=$arch "$exe" run $args --quiet $log --out "$work/a"
      src="$work/a"
    fi
    cp "$src/energy.csv" "$src/solver.csv" "$out/"
    # An explicit run's log is its header alone (the test reads it so).
    if [[ -n "$log" ]]; then cp "$src/residuals.csv" "$out/"; else echo "step,iter,residual" > "$out/residuals.csv"; fi
  done
done < "$here/cases.txt"
