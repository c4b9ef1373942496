#!/bin/bash
# docs/measurements.md §23: the reference cell against itself tiled 2 × 3 (12 000 mobile
# spheres in the same state), one thread, alternated round by round.
# usage: docs/scripts/large_cell_bench.sh [ROUNDS] [BINARY]
set -e
rounds=${1:-4}
bin=${2:-target/release/granrheo}
field() { python3 -c "import json,sys; d=json.load(sys.stdin); print(d['particle_steps_per_s'], d['ns_per_contact'])"; }
for r in $(seq 1 "$rounds"); do
  small=$("$bin" bench engine --threads 1 --steps 3000 --tile 1x1 --json | field)
  large=$("$bin" bench engine --threads 1 --steps 3000 --tile 2x3 --json | field)
  python3 - "$r" $small $large <<'PY'
import sys
r, ps, ns, pl, nl = sys.argv[1], *map(float, sys.argv[2:])
print(f"round {r}: 1x1 {ps:.4g} p-steps/s ({ns:.1f} ns/contact), 2x3 {pl:.4g} ({nl:.1f}), ratio {pl/ps:.3f}")
PY
done
