#!/usr/bin/env python3
"""The paper-vs-ours table of a campaign's fits.toml (issue 9's closing table).

usage: docs/scripts/paper_vs_ours.py FITS.toml

One row per constant of the friction-dependent law: the fit group and variant it comes from,
the paper's value, ours ± se, d = (ours − paper)/σ with σ = √(se² + h²) (h: half a unit in the
paper's last printed digit) and the verdict, all as fits.toml records them.
"""
import math
import sys
import tomllib

ROWS = [
    ("μ_c", "mu_s_of_mu_p", "free_mu0", "mu_c"),
    ("Δμ", "mu_s_of_mu_p", "free_mu0", "delta_mu"),
    ("μ_0 (Eq. 3)", "mu_s_of_mu_p", "free_mu0", "mu_0"),
    ("φ_1", "phi_m_of_mu_p", "free_mu0", "phi_1"),
    ("Δφ", "phi_m_of_mu_p", "free_mu0", "delta_phi"),
    ("μ_0 (Eq. 4)", "phi_m_of_mu_p", "free_mu0", "mu_0"),
    ("μ_fl", "frictional_number", "best_collapse", "mu_fl"),
    ("β", "frictional_number", "best_collapse", "beta"),
    ("Δμ_m", "mu_of_M", "best_M", "delta_mu_m"),
    ("M_0", "mu_of_M", "best_M", "M0"),
    ("Θ transition (1/φ_s)", "theta", "inv_phi_s_transition", "theta_t"),
    ("Θ transition (1/φ)", "theta", "inv_phi_transition", "theta_t"),
]


def fmt(x):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4g}"


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    fits = tomllib.load(open(sys.argv[1], "rb"))
    print("| constant | fit | paper | ours ± se | d/σ | verdict |")
    print("|---|---|---|---|---|---|")
    for name, group, variant, param in ROWS:
        g = fits.get(group, {})
        fit = g.get(variant, {})
        p = fit.get("params", {}).get(param)
        where = f"{group}.{variant}"
        if p is None:
            status = fit.get("status") or g.get("status") or "absent"
            print(f"| {name} | {where} | | | | {status}: {fit.get('reason', g.get('reason', ''))} |")
            continue
        ours = f"{fmt(p.get('value'))} ± {fmt(p.get('se'))}"
        print(
            f"| {name} | {where} ({fit.get('status', '')}) | {fmt(p.get('paper'))} | {ours} "
            f"| {fmt(p.get('diff_sigma'))} | {p.get('verdict', '')} |"
        )


if __name__ == "__main__":
    main()
