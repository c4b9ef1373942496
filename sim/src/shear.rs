//! The shear stage: from a packing, the bottom wall moves at −U_w/2 and the top wall at
//! +U_w/2 in x while the top wall keeps σ_n; the run lasts strain_total = U_w t / H₀.
//!
//! Start ([`ShearStart`]): from a packing, every mobile sphere gets the packing's velocity plus
//! the linear profile u_x(z) = U_w (z − z_mid)/H₀ (z_mid the mid-plane between the walls) and
//! contact history is empty (the pack stage's springs are not carried over). From an earlier
//! run's final state (a chained case) the old profile is swapped for the new one, u_x +=
//! (U_w − U_old)(z − z_mid)/H₀, and its springs are kept. The top wall starts with the start's
//! ż. Wall mass and damping as in `wall::TopWallMode::pressure_control`.
//!
//! The recorder may end the run after any sample ([`Recorder::should_stop`]), may take a
//! checkpoint after any sample at which the run goes on ([`Recorder::checkpoint_due`]; the run
//! continues from it through [`resume_shear`]), and receives the final state when the spec
//! asks for it.
//!
//! Recorded (only on request): scalar samples every `sample_every_steps` steps (step > 0), the
//! bulk Love–Weber stress σ = (Σ_contacts f ⊗ b + Σ_mobile m u′ ⊗ u′)/(L_x L_y H),
//! compressive positive, u′ = u − u_x(z) e_x with the current H, only when asked; snapshots
//! every `snapshot_every_steps` steps with particles and/or contacts.

use crate::checkpoint::SystemCheckpoint;
use crate::contact::ContactLaw;
use crate::error::SimError;
use crate::material::{rayleigh_time_s, resolve_alpha};
use crate::record::{
    Packing, Recorder, Sample, ShearStart, ShearSummary, Snapshot, SphereKind, Spring,
};
use crate::spec::ShearSpec;
use crate::system::{System, SystemConfig};
use crate::validate::validate_shear;
use crate::wall::TopWallMode;

fn check_packing(p: &Packing, skin: f64) -> Result<(f64, f64), SimError> {
    let bad = |reason: String| Err(SimError::InvalidPacking { reason });
    if !(p.lx_m > 0.0 && p.ly_m > 0.0 && p.z_top_m > p.z_bottom_m) {
        return bad(format!(
            "box {} × {} m with walls at {} and {} m",
            p.lx_m, p.ly_m, p.z_bottom_m, p.z_top_m
        ));
    }
    let mut d_min = f64::INFINITY;
    let mut d_max = 0.0f64;
    let mut n_mobile = 0usize;
    let mut n_top = 0usize;
    for s in &p.spheres {
        if !(s.radius_m > 0.0 && s.radius_m.is_finite()) {
            return bad(format!("sphere tag {} has radius {}", s.tag, s.radius_m));
        }
        d_max = d_max.max(2.0 * s.radius_m);
        match s.kind {
            SphereKind::Mobile => {
                n_mobile += 1;
                d_min = d_min.min(2.0 * s.radius_m);
            }
            SphereKind::TopWall => n_top += 1,
            SphereKind::BottomWall => {}
        }
    }
    if n_mobile == 0 || n_top == 0 {
        return bad(format!("{n_mobile} mobile and {n_top} top-wall spheres"));
    }
    let reach = 2.0 * (d_max + skin);
    if p.lx_m <= reach || p.ly_m <= reach {
        return bad(format!(
            "box {} × {} m not larger than 2 (d_max + skin) = {reach} m",
            p.lx_m, p.ly_m
        ));
    }
    Ok((d_min, n_top as f64))
}

/// The shear stage's system at its first step, with the number of steps the run takes
/// (validation included). `shear` runs exactly this system; tests and benchmarks use it to
/// step the same cell by hand.
pub fn shear_system(packing: &Packing, spec: &ShearSpec) -> Result<(System, u64), SimError> {
    validate_shear(spec)?;
    shear_system_unchecked(packing, &[], 0.0, spec)
}

/// [`shear_system`] from any start (a packing or an earlier run's final state).
pub fn shear_system_from(start: &ShearStart, spec: &ShearSpec) -> Result<(System, u64), SimError> {
    validate_shear(spec)?;
    if !start.wall_speed_m_s.is_finite() {
        return Err(SimError::InvalidPacking {
            reason: format!("start sheared at U_w = {} m/s", start.wall_speed_m_s),
        });
    }
    shear_system_unchecked(&start.packing, &start.springs, start.wall_speed_m_s, spec)
}

/// [`shear_system`] without the spec validation: only for the stability probes, which must
/// run past the measured dt bounds to find them.
pub(crate) fn shear_system_unchecked(
    packing: &Packing,
    springs: &[Spring],
    start_wall_speed_m_s: f64,
    spec: &ShearSpec,
) -> Result<(System, u64), SimError> {
    let (d_min, n_top) = check_packing(packing, spec.numerics.skin_m)?;
    let c = &spec.contact;
    let alpha = resolve_alpha(c.dissipation, c.normal_floor).ok_or(SimError::InvalidParameter {
        parameter: "contact.dissipation",
        value: f64::NAN,
        allowed: "a restitution reachable with this normal floor".into(),
    })?;
    let law = ContactLaw::new(c, alpha);
    let material = c.material;
    let dt = spec.numerics.dt_fraction * rayleigh_time_s(&material, d_min);
    let (lx, ly) = (packing.lx_m, packing.ly_m);
    let area = lx * ly;
    let h0 = packing.z_top_m - packing.z_bottom_m;
    let z_mid = 0.5 * (packing.z_top_m + packing.z_bottom_m);
    let u_w = spec.wall_speed_m_s;
    // From a packing U_old = 0 and U_w − 0 is U_w exactly: the profile's bits do not change.
    let du = u_w - start_wall_speed_m_s;
    let mut spheres = packing.spheres.clone();
    let (mut mass_sum, mut d_sum, mut n_mobile) = (0.0, 0.0, 0usize);
    for s in &mut spheres {
        if s.kind == SphereKind::Mobile {
            s.vel_m_s[0] += du * (s.pos_m[2] - z_mid) / h0;
            mass_sum += crate::material::sphere_mass_kg(&material, s.radius_m);
            d_sum += 2.0 * s.radius_m;
            n_mobile += 1;
        }
    }
    let mean_mass = mass_sum / n_mobile as f64;
    let d_mean = d_sum / n_mobile as f64;
    let top_wall = TopWallMode::pressure_control(
        &spec.wall,
        &law,
        mean_mass,
        n_top as usize,
        d_mean,
        area,
        h0,
        spec.sigma_n_pa,
    );
    let load = spec.sigma_n_pa * area;
    let ke_limit = 100.0 * (load * h0 + n_mobile as f64 * mean_mass * u_w * u_w);
    let cfg = SystemConfig {
        lx_m: lx,
        ly_m: ly,
        material,
        law,
        dt_s: dt,
        skin_m: spec.numerics.skin_m,
        threads: spec.numerics.threads,
        max_overlap_fraction: spec.numerics.max_overlap_fraction,
        kinetic_energy_limit_j: ke_limit,
        wall_speed_m_s: u_w,
        top_wall,
        z_bottom_m: packing.z_bottom_m,
        z_top_m: packing.z_top_m,
        top_wall_vz_m_s: packing.top_wall_vz_m_s,
        wall_contact_mass: spec.wall.contact_mass,
    };
    // A packing start is what it always was (bit for bit); a chained start is taken as given.
    let sys = if springs.is_empty() && start_wall_speed_m_s == 0.0 {
        System::new(cfg, &spheres)?
    } else {
        System::from_state(cfg, &spheres, springs)?
    };
    let total_steps = (spec.strain_total * h0 / (u_w * dt)).ceil() as u64;
    Ok((sys, total_steps))
}

/// Runs the shear stage (module docs).
pub fn shear(
    packing: &Packing,
    spec: &ShearSpec,
    recorder: &mut dyn Recorder,
) -> Result<ShearSummary, SimError> {
    validate_shear(spec)?;
    let (sys, total_steps) = shear_system_unchecked(packing, &[], 0.0, spec)?;
    run_shear(sys, total_steps, packing, spec, recorder)
}

/// Runs the shear stage from any start (module docs): a packing, or a chained case's
/// upstream final state.
pub fn shear_from(
    start: &ShearStart,
    spec: &ShearSpec,
    recorder: &mut dyn Recorder,
) -> Result<ShearSummary, SimError> {
    let (sys, total_steps) = shear_system_from(start, spec)?;
    run_shear(sys, total_steps, &start.packing, spec, recorder)
}

/// Continues a run from a checkpoint it handed its recorder ([`Recorder::on_checkpoint`]):
/// `start` and `spec` as that run's, and a recorder holding what that run had recorded up to
/// the checkpoint. Everything recorded from here on, and the summary, is bitwise what the
/// run would have produced had it never stopped.
pub fn resume_shear(
    start: &ShearStart,
    spec: &ShearSpec,
    recorder: &mut dyn Recorder,
    checkpoint: &SystemCheckpoint,
) -> Result<ShearSummary, SimError> {
    let (mut sys, total_steps) = shear_system_from(start, spec)?;
    if checkpoint.step >= total_steps {
        return Err(SimError::InvalidCheckpoint {
            reason: format!(
                "checkpoint at step {} of a run of {total_steps} steps",
                checkpoint.step
            ),
        });
    }
    sys.restore(checkpoint)?;
    run_shear(sys, total_steps, &start.packing, spec, recorder)
}

fn run_shear(
    mut sys: System,
    total_steps: u64,
    packing: &Packing,
    spec: &ShearSpec,
    recorder: &mut dyn Recorder,
) -> Result<ShearSummary, SimError> {
    let (h0, u_w, dt) = (
        packing.z_top_m - packing.z_bottom_m,
        spec.wall_speed_m_s,
        sys.dt_s(),
    );
    let rec = spec.record;
    let progress_every = (total_steps / 100).max(1);
    let next_multiple =
        |s: u64, every: u64| s.checked_div(every).map_or(u64::MAX, |q| (q + 1) * every);
    let mut stopped_early = false;
    while sys.step_index() < total_steps {
        let s = sys.step_index();
        let target = next_multiple(s, rec.sample_every_steps)
            .min(next_multiple(s, rec.snapshot_every_steps))
            .min(next_multiple(s, progress_every))
            .min(total_steps);
        sys.advance(target - s)?;
        let now = sys.step_index();
        let strain = u_w * sys.time_s() / h0;
        let sampled = rec.sample_every_steps > 0 && now.is_multiple_of(rec.sample_every_steps);
        if sampled {
            recorder.on_sample(&sample(&sys, rec.bulk_stress, u_w, strain));
        }
        if rec.snapshot_every_steps > 0
            && now.is_multiple_of(rec.snapshot_every_steps)
            && (rec.snapshot_particles || rec.snapshot_contacts)
        {
            recorder.on_snapshot(&Snapshot {
                step: now,
                time_s: sys.time_s(),
                strain,
                z_bottom_m: packing.z_bottom_m,
                z_top_m: sys.z_top_m(),
                spheres: if rec.snapshot_particles {
                    sys.spheres(true)
                } else {
                    Vec::new()
                },
                contacts: if rec.snapshot_contacts {
                    sys.contacts()
                } else {
                    Vec::new()
                },
            });
        }
        // Asked after the snapshot of the same step, so that an early stop keeps it.
        if sampled && now < total_steps && recorder.should_stop() {
            stopped_early = true;
            recorder.on_progress(1.0);
            break;
        }
        if sampled && now < total_steps && recorder.checkpoint_due(strain) {
            recorder.on_checkpoint(&sys.checkpoint());
        }
        if now.is_multiple_of(progress_every) || now == total_steps {
            recorder.on_progress((strain / spec.strain_total).min(1.0));
        }
    }
    if rec.final_state {
        recorder.on_final_state(&final_state(&sys, packing, u_w));
    }
    Ok(ShearSummary {
        steps: sys.step_index(),
        dt_s: dt,
        initial_height_m: h0,
        neighbour_rebuilds: sys.neighbour_rebuilds(),
        stopped_early,
    })
}

/// The run's last state as the start of a chained run.
fn final_state(sys: &System, start: &Packing, wall_speed_m_s: f64) -> ShearStart {
    let (kt, _) = sys.kinetic_energy_j();
    ShearStart {
        packing: Packing {
            lx_m: start.lx_m,
            ly_m: start.ly_m,
            z_bottom_m: start.z_bottom_m,
            z_top_m: sys.z_top_m(),
            top_wall_vz_m_s: sys.top_wall_vz_m_s(),
            spheres: sys.spheres(true),
            steps: sys.step_index(),
            final_kinetic_energy_j: kt,
        },
        springs: sys
            .springs()
            .into_iter()
            .map(|((tag_i, tag_j), xi_m)| Spring { tag_i, tag_j, xi_m })
            .collect(),
        wall_speed_m_s,
    }
}

/// One scalar sample of the current (synchronised) state.
pub fn sample(sys: &System, bulk_stress: bool, wall_speed_m_s: f64, strain: f64) -> Sample {
    let cfg = sys.config();
    let z_b = cfg.z_bottom_m;
    let z_t = sys.z_top_m();
    let height = z_t - z_b;
    let (kt, kr) = sys.kinetic_energy_j();
    let (contacts, max_overlap) = sys.contact_stats();
    let bulk = if bulk_stress {
        let mut s = sys.contact_virial_n_m();
        let z_mid = 0.5 * (z_t + z_b);
        let masses = sys.masses_kg();
        for (k, sp) in sys.spheres(false).iter().enumerate() {
            if sp.kind != SphereKind::Mobile {
                continue;
            }
            let u = [
                sp.vel_m_s[0] - wall_speed_m_s * (sp.pos_m[2] - z_mid) / height,
                sp.vel_m_s[1],
                sp.vel_m_s[2],
            ];
            for a in 0..3 {
                for b in 0..3 {
                    s[3 * a + b] += masses[k] * u[a] * u[b];
                }
            }
        }
        let v = cfg.lx_m * cfg.ly_m * height;
        for x in &mut s {
            *x /= v;
        }
        Some(s)
    } else {
        None
    };
    Sample {
        step: sys.step_index(),
        time_s: sys.time_s(),
        strain,
        height_m: height,
        top_force_n: sys.wall_force_n(SphereKind::TopWall),
        bottom_force_n: sys.wall_force_n(SphereKind::BottomWall),
        kinetic_translational_j: kt,
        kinetic_rotational_j: kr,
        contacts,
        max_overlap_m: max_overlap,
        bulk_stress_pa: bulk,
    }
}
