# Compares LAMMPS runs of exported smoke cases (samples.txt) with granrheo's own time series,
# the same estimator on both: mu = <tau>/<sigma> over strain >= DISCARD, from the bottom wall
# (pure contact forces in both codes). Usage: python3 docs/scripts/lammps_compare.py RESULTS LXDIR
# (RESULTS holds a smoke run; LXDIR one directory per case written by `granrheo lammps export`
# and run there with `lmp -in in.granrheo`). Needs pandas and pyarrow.
import sys, os, re, tomllib
import numpy as np, pandas as pd
res, lx = sys.argv[1], sys.argv[2]
DISCARD = 1.5
arts = tomllib.load(open(f'{res}/smoke/artifacts.toml', 'rb'))
obs = pd.read_parquet(f'{res}/smoke/observed.parquet').set_index('case_id')
print('| case | μ_eff LAMMPS | μ_eff granrheo (same estimator) | observe μ_eff ± se | Δ | H LAMMPS / ours (mm) |')
print('|---|---|---|---|---|---|')
for c in sorted(os.listdir(lx)):
    d = np.loadtxt(f'{lx}/{c}/samples.txt')
    t, H, tx, tz, bx, bz = d.T
    deck = open(f'{lx}/{c}/in.granrheo').read()
    U = 2 * float(re.search(r'velocity top set (\S+)', deck).group(1))
    strain = U * t / H[0]
    m = strain >= DISCARD
    mu_l = np.mean(bx[m]) / np.mean(-bz[m])
    sh = pd.read_parquet(f"{res}/{arts['cases'][c]['shear']}/timeseries.parquet")
    mm = sh['strain'].values >= DISCARD
    mu_g = np.mean(sh['bottom_force_x_n'][mm]) / np.mean(-sh['bottom_force_z_n'][mm])
    print(f"| {c} | {mu_l:.4f} | {mu_g:.4f} | {obs.loc[c,'mu_eff']:.4f} ± {obs.loc[c,'mu_eff_se']:.4f} | {100*(mu_l/mu_g-1):+.1f} % | {np.mean(H[m])*1e3:.3f} / {np.mean(sh['height_m'][mm])*1e3:.3f} |")
