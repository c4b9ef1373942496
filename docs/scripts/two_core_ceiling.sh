#!/bin/bash
# docs/measurements.md §23: what two cores give this engine. Per tile, per round: one thread
# alone, two threads in one process, and two one-thread processes side by side (their summed
# particle-steps/s is the most any two-thread scheme could reach on this machine, since they
# share nothing but the hardware). Steps per run: ≈ 3–4 s each, so the side-by-side runs overlap
# for all but their start-up.
# usage: docs/scripts/two_core_ceiling.sh [ROUNDS] [BINARY]
set -e
rounds=${1:-3}
bin=${2:-target/release/granrheo}
ps() { python3 -c "import json,sys; print(json.load(sys.stdin)['particle_steps_per_s'])"; }
for spec in 1x1:20000 2x3:4000; do
  tile=${spec%%:*}; steps=${spec##*:}
  for r in $(seq 1 "$rounds"); do
    one=$("$bin" bench engine --threads 1 --steps $steps --tile $tile --json | ps)
    two=$("$bin" bench engine --threads 2 --steps $steps --tile $tile --json | ps)
    a=$(mktemp); b=$(mktemp)
    "$bin" bench engine --threads 1 --steps $steps --tile $tile --json | ps > "$a" &
    "$bin" bench engine --threads 1 --steps $steps --tile $tile --json | ps > "$b"
    wait
    python3 - "$tile" "$r" "$one" "$two" "$(cat "$a")" "$(cat "$b")" <<'PY'
import sys
tile, r, one, two, a, b = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:])
print(f"{tile} round {r}: 1 thread {one:.4g}, 2 threads {two:.4g} ({two/one:.2f}x), "
      f"two 1-thread processes {a:.4g} + {b:.4g} = {(a+b)/one:.2f}x one alone")
PY
    rm -f "$a" "$b"
  done
done
