"""Chained against from-packing starts on the same (μ_p, I) (issue 9).

Usage: python3 docs/scripts/chain_compare.py CHAINED/observed.parquet PACKING/observed.parquet

For every case of the chained campaign: where it started, the detected steady-state onset
(strain from the start of its own run) in both campaigns, the strain it sampled and why it
stopped, and μ_eff and φ_s of both with their difference in units of the combined se.
Needs pandas and pyarrow.
"""
import sys

import numpy as np
import pandas as pd

c = pd.read_parquet(sys.argv[1]).set_index("case_id")
p = pd.read_parquet(sys.argv[2]).set_index("case_id")
print("| case | start | onset chained | onset from packing | sampled | stop | μ_eff chained | μ_eff packing | Δ/σ | φ_s chained | φ_s packing | Δ/σ |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
zs, zp, oc, op = [], [], [], []
for cid in c.index:
    a, b = c.loc[cid], p.loc[cid]
    z = (a.mu_eff - b.mu_eff) / np.hypot(a.mu_eff_se, b.mu_eff_se)
    y = (a.phi_s - b.phi_s) / np.hypot(a.phi_s_se, b.phi_s_se)
    if a.start_from != "packing":
        zs.append(z)
        zp.append(y)
        oc.append(a.onset_strain)
        op.append(b.onset_strain)
    print(f"| {cid} | {a.start_from} | {a.onset_strain:.2f} | {b.onset_strain:.2f} | {a.strain_sampled:.2f} | {a.stop_reason} | "
          f"{a.mu_eff:.4f} ± {a.mu_eff_se:.4f} | {b.mu_eff:.4f} ± {b.mu_eff_se:.4f} | {z:+.2f} | "
          f"{a.phi_s:.4f} ± {a.phi_s_se:.4f} | {b.phi_s:.4f} ± {b.phi_s_se:.4f} | {y:+.2f} |")
rms = lambda v: float(np.sqrt(np.mean(np.square(v))))
print(f"\nchained cases: {len(zs)}; rms Δμ_eff/σ = {rms(zs):.2f}, rms Δφ_s/σ = {rms(zp):.2f}; "
      f"median detected onset {np.median(oc):.2f} strain chained against {np.median(op):.2f} from the packing")
