"""Replica calibration of the observe stage's standard errors (issue 9).

Usage: python3 docs/scripts/replica_calibration.py RESULTS/<campaign>/observed.parquet

Pairs the cases that differ only in their replica (`_r0`, `_r1`: independent packings) and,
for each observable with an `_se` column, prints every pair's (a - b) / sqrt(se_a^2 + se_b^2)
and the rms over the pairs: 1 when the standard errors are right (the issue asks for
[0.7, 1.4]). Needs pandas and pyarrow.
"""
import sys

import numpy as np
import pandas as pd

QUANTITIES = ["mu_eff", "phi_s", "phi_gap", "z_c", "theta", "phi_nr", "inertial_number"]

t = pd.read_parquet(sys.argv[1])
t["point"] = t.case_id.str.replace(r"_r\d+$", "", regex=True)
pairs = [g for _, g in t.groupby("point", sort=False) if len(g) == 2]
print(f"{len(pairs)} replica pairs\n")
print("| quantity | pairs | rms (a − b)/σ | in [0.7, 1.4] | per pair |")
print("|---|---|---|---|---|")
for q in QUANTITIES:
    z = np.array([(g[q].iloc[0] - g[q].iloc[1]) / np.hypot(g[q + "_se"].iloc[0], g[q + "_se"].iloc[1]) for g in pairs])
    z = z[np.isfinite(z)]
    rms = float(np.sqrt(np.mean(z**2)))
    ok = "yes" if 0.7 <= rms <= 1.4 else "**no**"
    print(f"| {q} | {len(z)} | {rms:.2f} | {ok} | {' '.join(f'{v:+.2f}' for v in z)} |")
