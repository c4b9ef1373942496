//! A granrheo case as a runnable LAMMPS input: the starting state as a data file and a deck
//! that shears it as our engine does (`pair_style granular`, both walls as rigid bodies).
//!
//! The mapping of our contact law onto LAMMPS's `hertz/material … damping tsuji tangential
//! mindlin` pins three conventions (read in LAMMPS 20220106's GRANULAR sources, Debian's package):
//! - `damping tsuji` takes a restitution and turns it into α with Tsuji's polynomial
//!   α(e) = 1.2728 − 4.2783e + 11.087e² − 22.348e³ + 27.467e⁴ − 18.022e⁵ + 4.8218e⁶; we pass
//!   the root of α(e) = α ([`tsuji_restitution_for_alpha`]; e = 0.1141… for α = 0.9);
//! - `tangential mindlin` would use G_eff = [(2−ν)/G + (2−ν)/G]⁻¹; we pass k_t = 8 G_eff with
//!   our G_eff = G/2 explicitly;
//! - η_t = x_t η_n with x_t = √(k_t/k_n) = √(6 G_eff / E_eff), our η_t.
//!
//! What LAMMPS cannot switch off is listed in the README written beside the deck
//! ([`readme`]).

use std::fmt::Write as _;

use granrheo_analysis::records::{SnapshotFrame, SphereColumns, WallSeries};
use granrheo_sim::{Packing, ShearSpec, SphereKind};

use crate::manifest::Case;

/// Tsuji's polynomial α(e) as LAMMPS's `damping tsuji` evaluates it.
pub fn tsuji_alpha_of_restitution(e: f64) -> f64 {
    let c = [1.2728, -4.2783, 11.087, -22.348, 27.467, -18.022, 4.8218];
    c.iter().rev().fold(0.0, |acc, &k| acc * e + k)
}

/// The restitution to hand LAMMPS's `damping tsuji` so that it uses `alpha`: the root of
/// α(e) = alpha in (0, 1) by bisection (α(e) decreases from 1.2728 at e = 0 to ≈ 0 at e = 1).
/// `None` when alpha is outside the polynomial's range.
pub fn tsuji_restitution_for_alpha(alpha: f64) -> Option<f64> {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    let f = |e: f64| tsuji_alpha_of_restitution(e) - alpha;
    if f(lo) * f(hi) > 0.0 {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(lo) * f(mid) <= 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// LAMMPS type of a sphere: 1 mobile, 2 bottom wall, 3 top wall.
pub fn atom_type(kind: SphereKind) -> u8 {
    match kind {
        SphereKind::Mobile => 1,
        SphereKind::BottomWall => 2,
        SphereKind::TopWall => 3,
    }
}

/// The shear stage's starting state: the start's velocities with the linear profile swapped
/// for the case's, (U_w − U_start)(z − z_mid)/H₀ in x, as the engine does (U_start = 0 for a
/// packing, the upstream case's U_w for a chained start).
fn start_velocity(
    p: &Packing,
    spec: &ShearSpec,
    start_wall_speed_m_s: f64,
    s: &granrheo_sim::SphereState,
) -> [f64; 3] {
    let mut v = s.vel_m_s;
    if s.kind == SphereKind::Mobile {
        let h0 = p.z_top_m - p.z_bottom_m;
        let z_mid = 0.5 * (p.z_top_m + p.z_bottom_m);
        v[0] += (spec.wall_speed_m_s - start_wall_speed_m_s) * (s.pos_m[2] - z_mid) / h0;
    }
    v
}

/// `data.lammps` (atom_style sphere): the case's starting state, exact to the last digit
/// (floats in shortest round-trip form). `start_wall_speed_m_s` is the U_w the start's
/// velocities carry (0 for a packing).
pub fn data_file(
    label: &str,
    packing: &Packing,
    spec: &ShearSpec,
    start_wall_speed_m_s: f64,
) -> String {
    let rho = spec.contact.material.density_kg_m3;
    let d_max = packing
        .spheres
        .iter()
        .map(|s| 2.0 * s.radius_m)
        .fold(0.0, f64::max);
    let mut t = String::new();
    let _ = writeln!(
        t,
        "LAMMPS data file: granrheo {label} (starting state of its shear run)\n"
    );
    let _ = writeln!(t, "{} atoms\n3 atom types\n", packing.spheres.len());
    let _ = writeln!(t, "0 {:?} xlo xhi", packing.lx_m);
    let _ = writeln!(t, "0 {:?} ylo yhi", packing.ly_m);
    let _ = writeln!(
        t,
        "{:?} {:?} zlo zhi\n",
        packing.z_bottom_m - d_max,
        packing.z_top_m + 2.0 * d_max
    );
    let _ = writeln!(t, "Atoms # sphere\n");
    for s in &packing.spheres {
        let _ = writeln!(
            t,
            "{} {} {:?} {:?} {:?} {:?} {:?}",
            s.tag + 1,
            atom_type(s.kind),
            2.0 * s.radius_m,
            rho,
            s.pos_m[0],
            s.pos_m[1],
            s.pos_m[2]
        );
    }
    let _ = writeln!(t, "\nVelocities\n");
    for s in &packing.spheres {
        let v = start_velocity(packing, spec, start_wall_speed_m_s, s);
        let w = s.omega_rad_s;
        let _ = writeln!(
            t,
            "{} {:?} {:?} {:?} {:?} {:?} {:?}",
            s.tag + 1,
            v[0],
            v[1],
            v[2],
            w[0],
            w[1],
            w[2]
        );
    }
    t
}

/// The numbers the deck uses, derived once (and checked by tests without LAMMPS).
#[derive(Clone, Debug, PartialEq)]
pub struct DeckParameters {
    /// Young's modulus E, Pa.
    pub youngs_pa: f64,
    /// Poisson ratio.
    pub poisson: f64,
    /// The restitution LAMMPS's Tsuji polynomial maps to our α.
    pub tsuji_restitution: f64,
    /// k_t = 8 G_eff, Pa (G_eff = G/2).
    pub k_t_pa: f64,
    /// x_t = √(6 G_eff / E_eff).
    pub x_t: f64,
    /// μ_p.
    pub mu_p: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Neighbour skin, m.
    pub skin_m: f64,
    /// Relative wall speed U_w, m/s (walls at ∓U_w/2).
    pub wall_speed_m_s: f64,
    /// Load per top-wall sphere, σ_n L_x L_y / n_top, N.
    pub load_per_top_sphere_n: f64,
    /// Our wall damping c_w spread over the top-wall spheres (on z only), N s/m each.
    pub damping_per_top_sphere_n_s_m: f64,
    /// Steps of the shear run.
    pub steps: u64,
    /// Steps between samples.
    pub sample_every_steps: u64,
    /// Steps between particle snapshots (0: none).
    pub snapshot_every_steps: u64,
}

/// The deck's parameters for `case` starting from `packing`.
pub fn deck_parameters(case: &Case, packing: &Packing) -> Result<DeckParameters, String> {
    deck_parameters_for(&case.shear_spec(packing), packing)
}

/// The deck's parameters for a shear run of `spec` from `packing` (the benchmark's reference
/// cell is not a manifest case).
pub fn deck_parameters_for(spec: &ShearSpec, packing: &Packing) -> Result<DeckParameters, String> {
    let spec = *spec;
    let m = spec.contact.material;
    let alpha =
        granrheo_sim::material::resolve_alpha(spec.contact.dissipation, spec.contact.normal_floor)
            .ok_or("no α for this dissipation")?;
    let tsuji_restitution = tsuji_restitution_for_alpha(alpha)
        .ok_or_else(|| format!("α = {alpha} is outside LAMMPS's Tsuji polynomial range"))?;
    let g = m.youngs_pa / (2.0 * (1.0 + m.poisson));
    let g_eff = 0.5 * g;
    let e_eff = m.youngs_pa / (2.0 * (1.0 - m.poisson * m.poisson));
    let (system, steps) = granrheo_sim::shear_system(packing, &spec).map_err(|e| e.to_string())?;
    let n_top = packing
        .spheres
        .iter()
        .filter(|s| s.kind == SphereKind::TopWall)
        .count()
        .max(1);
    let area = packing.lx_m * packing.ly_m;
    let damping = match system.config().top_wall {
        granrheo_sim::TopWallMode::Pressure { damping_n_s_m, .. } => damping_n_s_m,
        _ => 0.0,
    };
    Ok(DeckParameters {
        youngs_pa: m.youngs_pa,
        poisson: m.poisson,
        tsuji_restitution,
        k_t_pa: 8.0 * g_eff,
        x_t: (6.0 * g_eff / e_eff).sqrt(),
        mu_p: spec.contact.mu_p,
        dt_s: system.config().dt_s,
        skin_m: spec.numerics.skin_m,
        wall_speed_m_s: spec.wall_speed_m_s,
        load_per_top_sphere_n: spec.sigma_n_pa * area / n_top as f64,
        damping_per_top_sphere_n_s_m: damping / n_top as f64,
        steps,
        sample_every_steps: spec.record.sample_every_steps.max(1),
        snapshot_every_steps: if spec.record.snapshot_particles {
            spec.record.snapshot_every_steps
        } else {
            0
        },
    })
}

/// `in.granrheo`: shears the data file's state as our engine does. `-var nsteps N` overrides
/// the run length (default: the case's full shear run).
pub fn deck(label: &str, p: &DeckParameters) -> String {
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# granrheo {} as a LAMMPS run (written by granrheo {}).\n\
         # Run inside this directory: lmp -in in.granrheo [-var nsteps N]\n\
         # Conventions that differ from granrheo and their expected size: README.md here.",
        label,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        t,
        "variable nsteps index {}   # the case's whole shear run",
        p.steps
    );
    let _ = writeln!(
        t,
        "units si\natom_style sphere\nboundary p p m\nnewton off\ncomm_modify vel yes"
    );
    let _ = writeln!(t, "read_data data.lammps");
    let _ = writeln!(
        t,
        "group mobile type 1\ngroup bottom type 2\ngroup top type 3"
    );
    let _ = writeln!(t, "neighbor {:?} bin", p.skin_m);
    let _ = writeln!(
        t,
        "neigh_modify delay 0 every 1 check yes exclude type 2 2 exclude type 3 3 exclude type 2 3"
    );
    let _ = writeln!(t, "pair_style granular");
    let _ = writeln!(
        t,
        "# hertz/material E e ν: e = {:?} is the root of LAMMPS's Tsuji polynomial at our α;\n\
         # mindlin k_t = 8 G_eff (G_eff = G/2) and x_t = √(6 G_eff / E_eff) give our k_t and η_t.",
        p.tsuji_restitution
    );
    let _ = writeln!(
        t,
        "pair_coeff * * hertz/material {:?} {:?} {:?} damping tsuji tangential mindlin {:?} {:?} {:?}",
        p.youngs_pa, p.tsuji_restitution, p.poisson, p.k_t_pa, p.x_t, p.mu_p
    );
    let _ = writeln!(t, "timestep {:?}", p.dt_s);
    let half = 0.5 * p.wall_speed_m_s;
    let _ = writeln!(
        t,
        "# Walls: rigid bodies. Bottom fully prescribed at -U_w/2; top at +U_w/2 in x, free in z\n\
         # under -σ_n L_x L_y spread over its spheres, with our wall damping c_w on z."
    );
    let _ = writeln!(t, "velocity bottom set {:?} 0 0 units box", -half);
    let _ = writeln!(t, "velocity top set {half:?} 0 0 units box");
    // The load and our wall damping c_w act on z only (fix viscous would also drag x), as one
    // per-sphere force: −σ_n L_x L_y / n_top − (c_w / n_top) v_z.
    let _ = writeln!(
        t,
        "variable load_z atom {:?}-{:?}*vz",
        -p.load_per_top_sphere_n, p.damping_per_top_sphere_n_s_m
    );
    let _ = writeln!(t, "fix load top addforce 0 0 v_load_z");
    let _ = writeln!(
        t,
        "fix bottom_body bottom rigid single force * off off off torque * off off off"
    );
    let _ = writeln!(
        t,
        "fix top_body top rigid single force * off off on torque * off off off"
    );
    let _ = writeln!(t, "fix move mobile nve/sphere");
    let _ = writeln!(
        t,
        "# Samples: the summed per-sphere forces on each wall (contact forces from the mobile\n\
         # spheres, normal and tangential; the top wall's z adds the load and damping force),\n\
         # and the gap H between the wall planes (m). compute group/group is not used: with\n\
         # pair granular it sums only the central (normal) part of each contact force."
    );
    let _ = writeln!(t, "compute f_top top reduce sum fx fz");
    let _ = writeln!(t, "compute f_bottom bottom reduce sum fx fz");
    let _ = writeln!(t, "variable H equal xcm(top,z)-xcm(bottom,z)");
    let _ = writeln!(t, "variable t equal time");
    let _ = writeln!(
        t,
        "fix samples all print {} \"${{t}} $H $(c_f_top[1]) $(c_f_top[2]) $(c_f_bottom[1]) $(c_f_bottom[2])\" file samples.txt screen no title \"# time_s height_m top_force_x_n top_force_z_with_load_n bottom_force_x_n bottom_force_z_n\"",
        p.sample_every_steps
    );
    if p.snapshot_every_steps > 0 {
        let _ = writeln!(
            t,
            "# Snapshots as our engine records them (every sphere, sorted by id = tag + 1), read\n\
             # back by `granrheo lammps import` through our observe stage (φ_s, Θ)."
        );
        let _ = writeln!(
            t,
            "dump snaps all custom {} {SNAPSHOTS_DUMP} id type radius x y z vx vy vz omegax omegay omegaz",
            p.snapshot_every_steps
        );
        let _ = writeln!(t, "dump_modify snaps sort id format float %.17g");
    }
    let _ = writeln!(t, "thermo {}", p.sample_every_steps.max(100));
    let _ = writeln!(
        t,
        "thermo_style custom step time v_H c_f_bottom[1] c_f_bottom[2] ke"
    );
    let _ = writeln!(t, "thermo_modify lost error norm no");
    let _ = writeln!(t, "run ${{nsteps}}");
    t
}

/// `README.md` beside the deck: how to run it, and every convention that still differs.
pub fn readme(label: &str, p: &DeckParameters) -> String {
    format!(
        "# granrheo {id} for LAMMPS\n\n\
         `data.lammps` is the starting state of the case's shear run (the cached packing with the\n\
         engine's initial linear velocity profile): mobile spheres type 1, bottom-wall spheres\n\
         type 2, top-wall spheres type 3; exact positions, diameters, density and velocities.\n\
         Tangential springs start empty in both codes. `in.granrheo` shears it for\n\
         {steps} steps of dt = {dt:e} s (override: `lmp -in in.granrheo -var nsteps N`) and writes\n\
         `samples.txt` every {every} steps (wall contact forces, gap H){dump}.\n\n\
         ```sh\nlmp -in in.granrheo -var nsteps 2000\n```\n\n\
         `granrheo lammps import MANIFEST CASE --results DIR -o THIS_DIR` then reads the run\n\
         through our observe stage beside our own run of the case (`crosscheck.toml`).\n\n\
         ## Mapped exactly\n\n\
         - Hertz normal force, Tsuji damping with α from e = {e} (the root of LAMMPS's Tsuji\n\
           polynomial at our α), Mindlin tangential spring k_t = 8 G_eff = {kt:e} Pa, η_t = x_t η_n\n\
           with x_t = {xt}, Coulomb friction μ_p = {mu}.\n\
         - Walls as rigid bodies: their contacts take the body's mass in m_eff, as granrheo's\n\
           default `geometry.wall_contact_mass = \"body\"` does. Bottom wall prescribed at\n\
           −U_w/2 = {hb:e} m/s; top wall at +U_w/2 in x, free in z under σ_n L_x L_y\n\
           ({load:e} N per sphere), with our wall damping c_w on z (`fix addforce` of an\n\
           atom-style variable, {damp:e} N s/m per sphere).\n\
         - Same dt and neighbour skin; intra-wall pairs excluded.\n\n\
         ## Conventions LAMMPS cannot switch off (expected size)\n\n\
         - The Coulomb cap uses |F_n| including the damping force (ours: the elastic part): they\n\
           differ only while a sliding contact is loading or unloading fast, a fraction α√(δ̇²…)\n\
           of F_n; a per-cent-level effect on μ_eff at I ≳ 0.1, less at low I.\n\
         - The torque lever arm is R − δ/2 (ours: R): δ/R ≲ 1e-3 at κ ≥ 1e4, so ≲ 0.1 % in the\n\
           torques.\n\
         - The relative tangential velocity uses full radii (ours too at the contact point): no\n\
           difference beyond round-off.\n\
         - No overlap guard: granrheo stops a run whose overlap exceeds\n\
           `numerics.max_overlap_fraction`; LAMMPS runs on.\n\
         - The top wall's mass is the sum of its spheres' masses; granrheo's is\n\
           `geometry.wall_mass_factor` × that (1 in the shipped manifests).\n",
        id = label,
        steps = p.steps,
        dt = p.dt_s,
        every = p.sample_every_steps,
        dump = if p.snapshot_every_steps > 0 {
            format!(
                ", and every sphere every {} steps into `{SNAPSHOTS_DUMP}` (our snapshots)",
                p.snapshot_every_steps
            )
        } else {
            String::new()
        },
        e = p.tsuji_restitution,
        kt = p.k_t_pa,
        xt = p.x_t,
        mu = p.mu_p,
        hb = -0.5 * p.wall_speed_m_s,
        load = p.load_per_top_sphere_n,
        damp = p.damping_per_top_sphere_n_s_m,
    )
}

/// The samples file the deck writes (`fix print … file samples.txt`).
pub const SAMPLES_FILE: &str = "samples.txt";

/// The snapshots the deck dumps (`dump custom`, one frame per snapshot interval).
pub const SNAPSHOTS_DUMP: &str = "snapshots.dump";

/// What reading the dump needs from the run's start: the box, the wall planes, U_w, dt, H₀.
#[derive(Clone, Copy, Debug)]
pub struct DumpGeometry {
    /// Periodic lengths, m.
    pub lx_m: f64,
    /// Periodic length in y, m.
    pub ly_m: f64,
    /// Bottom wall plane (fixed in z), m.
    pub z_bottom_m: f64,
    /// Mean z of the top wall's spheres minus its plane, m (the wall is rigid: constant).
    pub top_offset_m: f64,
    /// Relative wall speed, m/s.
    pub wall_speed_m_s: f64,
    /// Time step, s.
    pub dt_s: f64,
    /// Initial gap H₀, m.
    pub initial_height_m: f64,
}

impl DumpGeometry {
    /// The geometry of a run from `packing` at `wall_speed_m_s` with step `dt_s`.
    pub fn of(packing: &Packing, wall_speed_m_s: f64, dt_s: f64) -> Self {
        let top: Vec<f64> = packing
            .spheres
            .iter()
            .filter(|s| s.kind == SphereKind::TopWall)
            .map(|s| s.pos_m[2])
            .collect();
        let mean_top = top.iter().sum::<f64>() / top.len().max(1) as f64;
        DumpGeometry {
            lx_m: packing.lx_m,
            ly_m: packing.ly_m,
            z_bottom_m: packing.z_bottom_m,
            top_offset_m: mean_top - packing.z_top_m,
            wall_speed_m_s,
            dt_s,
            initial_height_m: packing.z_top_m - packing.z_bottom_m,
        }
    }
}

/// The frames of the deck's dump ([`SNAPSHOTS_DUMP`]) as our observe stage reads snapshots:
/// tag = id − 1, kind = type − 1, time = step dt, strain = U_w t / H₀, the top plane from the
/// mean z of the top wall's spheres. Errors name the line.
pub fn dump_frames(text: &str, g: &DumpGeometry) -> Result<Vec<SnapshotFrame>, String> {
    const COLUMNS: &str = "id type radius x y z vx vy vz omegax omegay omegaz";
    let mut frames = Vec::new();
    let mut last_step: Option<u64> = None;
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty());
    while let Some((n, line)) = lines.next() {
        expect_item(n, line, "ITEM: TIMESTEP")?;
        let (step_n, step_line) = next_line(&mut lines, "the timestep")?;
        let step: u64 = parse_line((step_n, step_line))?;
        if last_step.is_some_and(|last| step <= last) {
            return Err(format!(
                "line {}: timestep {step} does not increase (the previous frame is at {})",
                step_n + 1,
                last_step.unwrap_or_default()
            ));
        }
        last_step = Some(step);
        let (n, line) = next_line(&mut lines, "ITEM: NUMBER OF ATOMS")?;
        expect_item(n, line, "ITEM: NUMBER OF ATOMS")?;
        let count: usize = parse_line(next_line(&mut lines, "the number of atoms")?)?;
        let (n, line) = next_line(&mut lines, "ITEM: BOX BOUNDS")?;
        expect_item(n, line.get(..16).unwrap_or(line), "ITEM: BOX BOUNDS")?;
        for _ in 0..3 {
            next_line(&mut lines, "a box bound")?;
        }
        let (n, line) = next_line(&mut lines, "ITEM: ATOMS")?;
        expect_item(n, line, &format!("ITEM: ATOMS {COLUMNS}"))?;
        let mut s = SphereColumns::default();
        let (mut top_z, mut n_top) = (0.0, 0usize);
        for _ in 0..count {
            let (n, line) = next_line(&mut lines, "an atom line")?;
            let v: Vec<f64> = line
                .split_whitespace()
                .map(str::parse)
                .collect::<Result<_, _>>()
                .map_err(|e| format!("line {}: {e}: `{line}`", n + 1))?;
            let whole = |x: f64, lo: f64, hi: f64| x.fract() == 0.0 && (lo..=hi).contains(&x);
            if v.len() != 12
                || v.iter().any(|x| !x.is_finite())
                || !whole(v[0], 1.0, f64::from(u32::MAX))
                || !whole(v[1], 1.0, 3.0)
                || v[2] <= 0.0
            {
                return Err(format!(
                    "line {}: expected 12 finite numbers ({COLUMNS}) with a whole id ≥ 1, type 1, 2 or 3 and a positive radius, found `{line}`",
                    n + 1
                ));
            }
            let kind = v[1] as u8 - 1;
            if kind == crate::stages::pack::kind_code(SphereKind::TopWall) {
                top_z += v[5];
                n_top += 1;
            }
            s.tag.push(v[0] as u32 - 1);
            s.kind.push(kind);
            s.radius_m.push(v[2]);
            s.pos_m.push([v[3], v[4], v[5]]);
            s.vel_m_s.push([v[6], v[7], v[8]]);
            s.omega_rad_s.push([v[9], v[10], v[11]]);
        }
        if n_top == 0 {
            return Err(format!(
                "the frame at step {step} has no top-wall sphere (type 3)"
            ));
        }
        let time_s = step as f64 * g.dt_s;
        frames.push(SnapshotFrame {
            time_s,
            strain: g.wall_speed_m_s * time_s / g.initial_height_m,
            lx_m: g.lx_m,
            ly_m: g.ly_m,
            z_bottom_m: g.z_bottom_m,
            z_top_m: top_z / n_top as f64 - g.top_offset_m,
            wall_speed_m_s: g.wall_speed_m_s,
            spheres: s,
            contacts: Default::default(),
        });
    }
    Ok(frames)
}

/// The next (numbered) line of a dump, or an error saying what was expected there.
fn next_line<'a>(
    lines: &mut impl Iterator<Item = (usize, &'a str)>,
    what: &str,
) -> Result<(usize, &'a str), String> {
    lines
        .next()
        .ok_or_else(|| format!("the dump ends where {what} was expected"))
}

/// Checks that dump line `n` is the item header `want`.
fn expect_item(n: usize, line: &str, want: &str) -> Result<(), String> {
    if line.trim() == want {
        Ok(())
    } else {
        Err(format!("line {}: expected `{want}`, found `{line}`", n + 1))
    }
}

/// A line holding one number.
fn parse_line<T: std::str::FromStr>((n, line): (usize, &str)) -> Result<T, String>
where
    T::Err: std::fmt::Display,
{
    line.trim()
        .parse()
        .map_err(|e| format!("line {}: `{line}`: {e}", n + 1))
}

/// The wall series of a LAMMPS run from its `samples.txt` (columns: time_s, height_m,
/// top_force_x_n, top_force_z_with_load_n, bottom_force_x_n, bottom_force_z_n; `#` lines are
/// comments), with strain U_w t / H₀. LAMMPS's top-wall z force includes the applied load, so
/// both walls' z forces are taken from the bottom wall (top = −bottom): `comparable_series`
/// does the same to our series, so that one estimator reads both. y forces are not written
/// by the deck and are zero. Errors name the line.
pub fn samples_series(text: &str, wall_speed_m_s: f64) -> Result<WallSeries, String> {
    let mut s = WallSeries::default();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|e| format!("line {}: {e}: `{line}`", n + 1))?;
        if v.len() != 6 || v.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "line {}: expected 6 finite numbers (time_s height_m top_force_x_n top_force_z_with_load_n bottom_force_x_n bottom_force_z_n), found `{line}`",
                n + 1
            ));
        }
        if v[1] <= 0.0 {
            return Err(format!(
                "line {}: height_m must be positive, found {}",
                n + 1,
                v[1]
            ));
        }
        if s.time_s.last().is_some_and(|&t| v[0] <= t) {
            return Err(format!(
                "line {}: time_s {} does not increase (the previous sample is at {})",
                n + 1,
                v[0],
                s.time_s.last().unwrap()
            ));
        }
        s.time_s.push(v[0]);
        s.height_m.push(v[1]);
        s.top_force_x_n.push(v[2]);
        s.top_force_y_n.push(0.0);
        s.top_force_z_n.push(-v[5]);
        s.bottom_force_x_n.push(v[4]);
        s.bottom_force_y_n.push(0.0);
        s.bottom_force_z_n.push(v[5]);
        s.kinetic_translational_j.push(0.0);
        s.kinetic_rotational_j.push(0.0);
        s.contacts.push(0);
    }
    let Some(&h0) = s.height_m.first() else {
        return Err("no samples".into());
    };
    s.strain = s.time_s.iter().map(|t| wall_speed_m_s * t / h0).collect();
    Ok(s)
}

/// Our series made comparable with [`samples_series`]: the top wall's z force replaced by the
/// bottom's (negated), y forces and the bulk stress dropped.
pub fn comparable_series(mut s: WallSeries) -> WallSeries {
    s.top_force_z_n = s.bottom_force_z_n.iter().map(|f| -f).collect();
    s.top_force_y_n.iter_mut().for_each(|f| *f = 0.0);
    s.bottom_force_y_n.iter_mut().for_each(|f| *f = 0.0);
    s.bulk_stress_pa = None;
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> DumpGeometry {
        DumpGeometry {
            lx_m: 0.01,
            ly_m: 0.01,
            z_bottom_m: 0.0,
            top_offset_m: 1e-4,
            wall_speed_m_s: 0.5,
            dt_s: 1e-6,
            initial_height_m: 0.02,
        }
    }

    const HEADER: &str = "ITEM: NUMBER OF ATOMS\n3\nITEM: BOX BOUNDS pp pp mm\n0 0.01\n0 0.01\n-0.003 0.03\nITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz\n";

    #[test]
    fn the_dump_reads_back_as_our_snapshot_frames() {
        let frame = |step: u64, z_top: f64| {
            format!(
                "ITEM: TIMESTEP\n{step}\n{HEADER}1 2 0.001 0.001 0.002 0 -0.25 0 0 0 0 0\n2 1 0.0011 0.005 0.005 0.01 0.1 0.2 -0.3 1 2 3\n3 3 0.00125 0.009 0.001 {z_top:?} 0.25 0 0.01 0 0 0\n"
            )
        };
        let text = format!("{}{}", frame(0, 0.0201), frame(4000, 0.0211));
        let frames = dump_frames(&text, &geometry()).unwrap();
        assert_eq!(frames.len(), 2);
        let f = &frames[1];
        assert_eq!(f.spheres.tag, vec![0, 1, 2]);
        assert_eq!(f.spheres.kind, vec![1, 0, 2]);
        assert_eq!(f.spheres.radius_m[2], 0.00125);
        assert_eq!(f.spheres.vel_m_s[1], [0.1, 0.2, -0.3]);
        assert_eq!(f.spheres.omega_rad_s[1], [1.0, 2.0, 3.0]);
        assert!((f.time_s - 4e-3).abs() < 1e-15);
        assert!((f.strain - 0.5 * 4e-3 / 0.02).abs() < 1e-12);
        assert!((f.z_top_m - 0.021).abs() < 1e-12, "{}", f.z_top_m);
        assert!(f.validate().is_ok());
        // A short atom line is named by its line number.
        let bad = frame(0, 0.0201).replace("0.25 0 0.01 0 0 0", "0.25 0 0.01 0 0");
        let e = dump_frames(&bad, &geometry()).unwrap_err();
        assert!(
            e.starts_with("line 12:") && e.contains("12 finite numbers"),
            "{e}"
        );
        let cut = &frame(0, 0.0201)[..60];
        let e = dump_frames(cut, &geometry()).unwrap_err();
        assert!(e.contains("ends where"), "{e}");
        // An id of 0 (it would wrap), a fractional id, a type 4 and a zero radius are refused
        // at their line, and so is a timestep that does not increase.
        for (from, to) in [
            ("\n1 2 0.001", "\n0 2 0.001"),
            ("\n1 2 0.001", "\n1.7 2 0.001"),
            ("\n1 2 0.001", "\n1 4 0.001"),
            ("\n1 2 0.001", "\n1 2 0 "),
        ] {
            let bad = frame(0, 0.0201).replacen(from, to, 1);
            let e = dump_frames(&bad, &geometry()).unwrap_err();
            assert!(e.starts_with("line 10:"), "{to}: {e}");
        }
        let back = format!("{}{}", frame(4000, 0.0201), frame(4000, 0.0211));
        let e = dump_frames(&back, &geometry()).unwrap_err();
        assert!(e.contains("timestep 4000 does not increase"), "{e}");
    }

    #[test]
    fn samples_need_a_positive_height_and_increasing_times() {
        let ok = "# header\n0.0 0.02 0.1 -1 -0.1 1\n0.1 0.0201 0.1 -1 -0.1 1\n";
        let s = samples_series(ok, 0.5).unwrap();
        assert_eq!(s.time_s, vec![0.0, 0.1]);
        assert!((s.strain[1] - 0.5 * 0.1 / 0.02).abs() < 1e-12);
        let e = samples_series(&ok.replace("0.1 0.0201", "0.1 0"), 0.5).unwrap_err();
        assert!(e.starts_with("line 3:") && e.contains("height_m"), "{e}");
        let e = samples_series(&ok.replace("0.1 0.0201", "0.0 0.0201"), 0.5).unwrap_err();
        assert!(
            e.starts_with("line 3:") && e.contains("does not increase"),
            "{e}"
        );
    }

    #[test]
    fn tsuji_root_for_the_papers_alpha_is_the_documented_value() {
        let e = tsuji_restitution_for_alpha(0.9).unwrap();
        assert!((e - 0.1141429738).abs() < 1e-9, "{e}");
        assert!((tsuji_alpha_of_restitution(e) - 0.9).abs() < 1e-12);
        // e = 0.25 maps to α ≈ 0.64 in LAMMPS's polynomial (ECOSYSTEM.md).
        assert!((tsuji_alpha_of_restitution(0.25) - 0.64).abs() < 0.01);
        assert_eq!(tsuji_restitution_for_alpha(2.0), None);
    }
}
