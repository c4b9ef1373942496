//! FIRE, the fast inertial relaxation engine (Bitzek, Koskinen, Gähler, Moseler & Gumbsch,
//! Phys. Rev. Lett. 97, 170201, 2006), as the pack stage's settling dynamics.
//!
//! After every velocity-Verlet step, with the power P = Σ (F·v + T·ω) of the mobile spheres
//! plus the top wall's (F_z − σ_n L_x L_y − c_w ż) ż — the rate of work of every force (the
//! contacts' elastic and damping forces, the load σ_n L_x L_y and the wall's damping) on every
//! degree of freedom:
//! - P > 0 (downhill): the velocities are steered towards the force, v ← (1 − a) v + a |v| F̂;
//!   after [`DOWNHILL_STEPS_BEFORE_EASING`] downhill steps in a row a shrinks by
//!   [`MIX_DECAY`] per step (more inertia once the descent is straight);
//! - P ≤ 0 (uphill): every mobile sphere and the wall stop, and a returns to [`MIX_START`].
//!
//! The time step grows on long descents and is cut at a halt as published, but between two
//! bounds of our own: the manifest's dt (a floor, as FIRE 2.0 has one; Guénolé et al., Comput.
//! Mater. Sci. 175, 109584, 2020) and twice that within the engine's measured stability bound
//! (`pack::fire_dt_max_fraction`; the 2006 paper lets dt grow to ≈ 10 MD steps, which a Hertz
//! contact at the stability limit does not allow). The sums run
//! over spheres in tag order on the synchronised state, so the result is bitwise the same at
//! any thread count.

use crate::system::System;

/// Mixing a at the start and after every halt (the published 0.1).
pub const MIX_START: f64 = 0.1;
/// a ← a · MIX_DECAY per downhill step once eased (the published 0.99).
pub const MIX_DECAY: f64 = 0.99;
/// Downhill steps in a row before a starts to shrink and dt to grow (the published N_min = 5).
pub const DOWNHILL_STEPS_BEFORE_EASING: u64 = 5;
/// dt ← dt · DT_GROWTH per eased downhill step, up to the descent's largest step (the
/// published 1.1).
pub const DT_GROWTH: f64 = 1.1;
/// dt ← dt · DT_CUT at a halt (the published 0.5), down to the descent's first step (a floor the
/// 2006 scheme does not have).
pub const DT_CUT: f64 = 0.5;

/// The state of a FIRE descent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fire {
    mix: f64,
    /// The step's bounds, s; the step itself is the system's (`System::dt_s`).
    dt_min_s: f64,
    dt_max_s: f64,
    /// Downhill steps in a row: the steps since the last halt (or since the start).
    downhill_steps: u64,
}

impl Fire {
    /// A descent that has not taken a step, from the system's step `dt_s` (s), which may grow
    /// up to `dt_max_s` (s; at most what the contact law is stable at).
    pub fn new(dt_s: f64, dt_max_s: f64) -> Fire {
        Fire {
            mix: MIX_START,
            dt_min_s: dt_s,
            dt_max_s: dt_max_s.max(dt_s),
            downhill_steps: 0,
        }
    }

    /// Steps since the last halt: a kinetic-energy test means "still" only when the system
    /// has been free to move for a while (right after a halt every velocity is zero).
    pub fn steps_since_halt(&self) -> u64 {
        self.downhill_steps
    }

    /// FIRE's velocity update after one synchronised step of `sys`.
    pub fn after_step(&mut self, sys: &mut System) {
        let d = sys.descent_power();
        if d.power_w > 0.0 {
            sys.steer_velocities(self.mix, &d);
            self.downhill_steps += 1;
            if self.downhill_steps > DOWNHILL_STEPS_BEFORE_EASING {
                self.mix *= MIX_DECAY;
                sys.set_dt_s((sys.dt_s() * DT_GROWTH).min(self.dt_max_s));
            }
        } else {
            sys.halt();
            self.mix = MIX_START;
            sys.set_dt_s((sys.dt_s() * DT_CUT).max(self.dt_min_s));
            self.downhill_steps = 0;
        }
    }
}
