//! Velocity Verlet for one body at a time: the half kick of v and ω from the last forces and
//! torques, the drift of the position, and the displacement since the last pair-list build
//! (which decides the next rebuild). Which bodies step and in which order (fused into the force
//! pass or not) is `system`'s and `force_pass`'s business; the arithmetic is written only here
//! (the top wall's kick only in its drive, `wall::TopWallMode::half_kick`), so that every path
//! takes the same bits.
//!
//! Components are independent: kicking all three and then drifting all three gives the same
//! bits as interleaving them component by component.

use crate::force_pass::Kin;
use crate::vec3::{norm2, Vec3};

/// Half kick: v += F · `inv_mass_h`, ω += T · `inv_inertia_h`, where `inv_mass_h` = (dt/2)/m
/// and `inv_inertia_h` = (dt/2)/I; `ft` holds F (0..3, N) and T (3..6, N m).
#[inline(always)]
pub(crate) fn half_kick(k: &mut Kin, ft: &[f64; 6], inv_mass_h: f64, inv_inertia_h: f64) {
    for c in 0..3 {
        k.vel[c] += ft[c] * inv_mass_h;
        k.omega[c] += ft[c + 3] * inv_inertia_h;
    }
}

/// Drift: r += v dt.
#[inline(always)]
pub(crate) fn drift(k: &mut Kin, dt: f64) {
    for c in 0..3 {
        k.pos[c] += k.vel[c] * dt;
    }
}

/// |r − r_build|², m².
#[inline(always)]
pub(crate) fn displacement2(pos: &Vec3, built: &Vec3) -> f64 {
    norm2([pos[0] - built[0], pos[1] - built[1], pos[2] - built[2]])
}
