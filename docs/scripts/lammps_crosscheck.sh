#!/usr/bin/env bash
# The engine against LAMMPS from identical starts (issue 10, docs/measurements.md §19).
# Usage: bash docs/scripts/lammps_crosscheck.sh GRANRHEO MANIFEST RESULTS [RANKS]
# Runs the campaign with granrheo, exports every case (`granrheo lammps export`: the same
# starting state and a deck), runs each deck with Debian's lmp (RANKS MPI ranks, default 2;
# a finished case is not rerun), reads both back through our observe stage (`granrheo lammps
# import`: μ_eff, σ_n, τ, I, and φ_s, φ_gap, Θ from the dumped snapshots), and prints the
# table of docs/measurements.md §19 (docs/scripts/lammps_crosscheck_table.py).
set -euo pipefail
B=$1
M=$2
R=$3
NP=${4:-2}
"$B" run "$M" --results "$R" --quiet
for c in $("$B" plan "$M" --results "$R" | awk '$1 == "shear" {print $2}'); do
  d="$R/lammps/$c"
  if [ ! -f "$d/done" ]; then
    "$B" lammps export "$M" "$c" --results "$R" -o "$d" >/dev/null
    start=$(date +%s)
    (cd "$d" && mpirun --allow-run-as-root -np "$NP" lmp -in in.granrheo > lmp.out)
    echo "$(( $(date +%s) - start ))" > "$d/done"
  fi
  "$B" lammps import "$M" "$c" --results "$R" -o "$d" >/dev/null
done
python3 "$(dirname "$0")/lammps_crosscheck_table.py" "$R/lammps"
