"""The wall layer as a systematic (issue 9).

Usage: python3 docs/scripts/wall_layer_compare.py DEFAULT/observed.parquet DENSE/observed.parquet

For every case of the DENSE campaign that the DEFAULT campaign also ran (same case id: same
μ_p, I, replica and seed), the two layers' μ_eff, φ_s, Z_c and Θ, and the replica-mean relative
shift dense − default with its error in σ. Needs pandas and pyarrow.
"""
import sys

import numpy as np
import pandas as pd

a = pd.read_parquet(sys.argv[1]).set_index("case_id")
b = pd.read_parquet(sys.argv[2]).set_index("case_id")
common = [c for c in b.index if c in a.index]
points = sorted({c.rsplit("_r", 1)[0] for c in common})
print("| μ_p, I | quantity | default layer | dense layer | dense − default | in σ | relative |")
print("|---|---|---|---|---|---|---|")
for q in ["mu_eff", "phi_s", "z_c", "theta"]:
    for p in points:
        ids = [c for c in common if c.rsplit("_r", 1)[0] == p]
        def mean_se(t):
            v = t.loc[ids, q].to_numpy()
            s = t.loc[ids, q + "_se"].to_numpy()
            return v.mean(), np.sqrt(np.sum(s**2)) / len(s)
        (ma, sa), (mb, sb) = mean_se(a), mean_se(b)
        d = mb - ma
        print(f"| {p} | {q} | {ma:.4f} ± {sa:.4f} | {mb:.4f} ± {sb:.4f} | {d:+.4f} | {d / np.hypot(sa, sb):+.1f} | {d / ma * 100:+.1f} % |")
