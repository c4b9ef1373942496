"""Two damping ratios on the same cases (issue 9, docs/measurements.md §18).

Usage: python3 docs/scripts/wall_damping_compare.py DAMPED/observed.parquet LOW/observed.parquet

For every case of LOW also in DAMPED (same case id): trusted, detected onset, μ_eff and φ_s of
both with the difference in combined se, and the mean shift over all cases. Needs pandas and
pyarrow.
"""
import pandas as pd, numpy as np, sys
a=pd.read_parquet(sys.argv[1]).set_index('case_id')
b=pd.read_parquet(sys.argv[2]).set_index('case_id')
rows=[]
print("| case | trusted 0.5 / 0.05 | onset 0.5 / 0.05 | μ_eff 0.5 | μ_eff 0.05 | Δ/σ | φ_s 0.5 | φ_s 0.05 | Δ/σ |")
print("|---|---|---|---|---|---|---|---|---|")
zs=[];zp=[];rel=[]
for cid in b.index:
    x,y=a.loc[cid],b.loc[cid]
    z=(y.mu_eff-x.mu_eff)/np.hypot(x.mu_eff_se,y.mu_eff_se); w=(y.phi_s-x.phi_s)/np.hypot(x.phi_s_se,y.phi_s_se)
    zs.append(z); zp.append(w); rel.append(y.mu_eff/x.mu_eff-1)
    print(f"| {cid} | {'yes' if x.trusted else 'no'} / {'yes' if y.trusted else 'no'} | {x.onset_strain:.2f} / {y.onset_strain:.2f} | {x.mu_eff:.4f} ± {x.mu_eff_se:.4f} | {y.mu_eff:.4f} ± {y.mu_eff_se:.4f} | {z:+.2f} | {x.phi_s:.4f} ± {x.phi_s_se:.4f} | {y.phi_s:.4f} ± {y.phi_s_se:.4f} | {w:+.2f} |")
zs=np.array(zs); rel=np.array(rel)
print(f"\n{len(zs)} cases: mean Δμ_eff/σ = {zs.mean():+.2f} (its se {1/np.sqrt(len(zs)):.2f}), mean relative shift {rel.mean()*100:+.2f} % ± {rel.std(ddof=1)/np.sqrt(len(rel))*100:.2f} %; mean Δφ_s/σ = {np.mean(zp):+.2f}; trusted {int(a.loc[b.index].trusted.sum())} → {int(b.trusted.sum())} of {len(b)}; median onset {a.loc[b.index].onset_strain.median():.2f} → {b.onset_strain.median():.2f}")
