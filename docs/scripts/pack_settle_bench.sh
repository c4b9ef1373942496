#!/bin/bash
# The pack stage's settling, inertial against FIRE, in one invocation (docs/measurements.md §25).
#
#   docs/scripts/pack_settle_bench.sh MANIFEST CASE_ID [THREADS [ROUNDS [FIRE_APPROACH]]]
#
# Packs CASE_ID's packing of MANIFEST with `pack_settle = "inertial"` and then "fire" (with the
# approach overlap FIRE_APPROACH, default the manifest's), ROUNDS times alternated (default 1),
# at THREADS engine threads (default the manifest's; "" for it), and prints
# pack_probe's line for each (steps, wall time, φ of the central half, Z, Z_nr) and a last line
# with the ratios of steps and of wall time. Steps are deterministic; wall time is not.
set -euo pipefail
unset PACK_TRACE                     # its trace lines would break the parsing below
manifest=$(realpath "$1")
case_id=$2
threads=${3:-}
rounds=${4:-1}
fire_approach=${5:-}
cd "$(dirname "$0")/../.."
cargo build --release --quiet --example pack_probe
probe=target/release/examples/pack_probe
m=$manifest
if [ -n "$threads" ]; then
    grep -q '^threads = ' "$manifest" || { echo "$manifest has no 'threads = ' line in [numerics]" >&2; exit 2; }
    m=$(mktemp --suffix=.toml)
    trap 'rm -f "$m"' EXIT
    sed "s/^threads = .*/threads = $threads/" "$manifest" > "$m"
fi
declare -A steps wall
for r in $(seq 1 "$rounds"); do
    for settle in inertial fire; do
        if [ "$settle" = fire ] && [ -n "$fire_approach" ]; then
            tol=$(sed -nE 's/^pack_ke_tolerance *= *([^ #]+).*/\1/p' "$m")
            line=$("$probe" "$m" "$case_id" fire "$tol" "$fire_approach")
        else
            line=$("$probe" "$m" "$case_id" "$settle")
        fi
        echo "round $r: $line"
        s=$(sed -E 's/.*total ([0-9]+) steps ([0-9.]+) s;.*/\1 \2/' <<< "$line")
        steps[$settle]=$(( ${steps[$settle]:-0} + ${s% *} ))
        wall[$settle]=$(awk -v a="${wall[$settle]:-0}" -v b="${s#* }" 'BEGIN { print a + b }')
    done
done
awk -v si="${steps[inertial]}" -v sf="${steps[fire]}" -v wi="${wall[inertial]}" -v wf="${wall[fire]}" \
    'BEGIN { printf "inertial/fire: steps %d/%d = %.2fx, wall %.1f/%.1f s = %.2fx\n", si, sf, si / sf, wi, wf, wi / wf }'
