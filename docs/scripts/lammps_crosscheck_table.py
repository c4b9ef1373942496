# Table of `granrheo lammps import` results (crosscheck.toml in each case directory) against the
# targets of issue 10: |Δμ_eff| ≤ 2 se + 0.01 and |Δφ_s| ≤ 0.005.
# Usage: python3 docs/scripts/lammps_crosscheck_table.py LXDIR
import os, sys, tomllib

root = sys.argv[1]
print("| case | μ_eff LAMMPS | μ_eff granrheo | Δμ (target) | φ_s LAMMPS | φ_s granrheo | Δφ_s | Θ LAMMPS | Θ granrheo | H LAMMPS / ours (mm) | LAMMPS s |")
print("|---|---|---|---|---|---|---|---|---|---|---|")
for case in sorted(os.listdir(root)):
    path = os.path.join(root, case, "crosscheck.toml")
    if not os.path.exists(path):
        continue
    c = tomllib.load(open(path, "rb"))
    mu, phi, th, h = c["mu_eff"], c.get("phi_s"), c.get("theta"), c["height_m"]
    dmu = mu["lammps"] - mu["granrheo"]
    se = (mu["lammps_se"] ** 2 + mu["granrheo_se"] ** 2) ** 0.5
    ok_mu = abs(dmu) <= 2 * se + 0.01
    row = f"| {case} | {mu['lammps']:.4f} ± {mu['lammps_se']:.4f} | {mu['granrheo']:.4f} ± {mu['granrheo_se']:.4f} | {dmu:+.4f} ({'ok' if ok_mu else 'MISSED'}) "
    if phi:
        dphi = phi["lammps"] - phi["granrheo"]
        row += f"| {phi['lammps']:.4f} | {phi['granrheo']:.4f} | {dphi:+.4f} ({'ok' if abs(dphi) <= 0.005 else 'MISSED'}) "
        row += f"| {th['lammps']:.2e} | {th['granrheo']:.2e} "
    else:
        row += "| – | – | – | – | – "
    secs = open(os.path.join(root, case, "done")).read().strip() if os.path.exists(os.path.join(root, case, "done")) else "–"
    row += f"| {h['lammps']*1e3:.3f} / {h['granrheo']*1e3:.3f} | {secs} |"
    print(row)
