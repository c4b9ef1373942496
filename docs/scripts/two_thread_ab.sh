#!/bin/bash
# Two builds of granrheo against each other at 1 and 2 engine threads, alternated within each
# round (A 1 thread, B 1 thread, A 2 threads, B 2 threads), so that the host's phases hit both.
# With PROBE (target/release/examples/core_link_probe), each round also prints the round trip
# of one cache line between the two cores before and after it: ~80 ns in the host's good
# phase, ~500 ns in its slow one (docs/measurements.md §27).
# usage: docs/scripts/two_thread_ab.sh BIN_A BIN_B [ROUNDS [STEPS [PROBE]]]
set -euo pipefail
A=$1; B=$2; R=${3:-6}; S=${4:-10000}; P=${5:-}
rate() { "$1" bench engine --threads "$2" --steps "$S" --json | grep -o '"particle_steps_per_s":[0-9.]*' | cut -d: -f2; }
trip() { if [ -n "$P" ]; then "$P" 0 | grep -o '[0-9]* ns'; else echo "-"; fi; }
for r in $(seq "$R"); do
  t0=$(trip)
  a1=$(rate "$A" 1); b1=$(rate "$B" 1); a2=$(rate "$A" 2); b2=$(rate "$B" 2)
  t1=$(trip)
  python3 -c "print('round $r: A %.3e / %.3e (%.2fx)  B %.3e / %.3e (%.2fx)  B/A at 2 threads %.2f  [round trip $t0 / $t1]' % ($a1,$a2,$a2/$a1,$b1,$b2,$b2/$b1,$b2/$a2))"
done
