//! The walls' part of a step, on the glued spheres: the top wall's force, its half kicks and its
//! drift, and both walls' spheres moved with their walls. Written once for the serial step and
//! for the domain jobs of the force pass, which run it on their own spheres (`kin[s - base]`,
//! `ft[s - base]`), so that the bits are the same either way.

use crate::force_pass::Kin;
use crate::integrator;
use crate::vec3::Vec3;
use crate::wall::TopWallMode;

/// The walls' state that a step carries on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WallState {
    /// Height of the top wall's reference plane, m.
    pub z_top_m: f64,
    /// The top wall's ż, m/s.
    pub vz_top_m_s: f64,
    /// z force of the spheres on the top wall from the last force pass, N.
    pub top_fz_n: f64,
}

/// Which spheres are glued into the walls.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallSpheres {
    /// Sphere indices of the bottom and top walls, increasing.
    pub bottom: Vec<u32>,
    pub top: Vec<u32>,
    /// Per sphere (all of them), its height above the top wall's reference plane (top wall
    /// spheres; 0 for the others), m.
    pub top_dz_m: Vec<f64>,
}

/// What the walls' part of a step needs besides the spheres.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WallMotion<'a> {
    pub mode: TopWallMode,
    pub lx_m: f64,
    pub ly_m: f64,
    pub dt_s: f64,
    /// Wall speed U (the walls move at ±U/2 in x), m/s.
    pub wall_speed_m_s: f64,
    pub spheres: &'a WallSpheres,
    pub pos_at_build: &'a [Vec3],
}

/// The top wall's ż turned non-finite by its half kick (the value).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NonFiniteWall(pub f64);

impl WallMotion<'_> {
    /// After the force pass: the top wall's force (summed over its spheres in index order),
    /// its second half kick, and its spheres' velocities.
    pub fn finish_top(
        &self,
        st: &mut WallState,
        kin: &mut [Kin],
        ft: &[[f64; 6]],
        base: usize,
    ) -> Result<(), NonFiniteWall> {
        let mut fz = 0.0;
        for &t in &self.spheres.top {
            fz += ft[t as usize - base][2];
        }
        st.top_fz_n = fz;
        if let TopWallMode::Pressure { .. } = self.mode {
            st.vz_top_m_s = self.half_kick(st.vz_top_m_s, fz);
            if !st.vz_top_m_s.is_finite() {
                return Err(NonFiniteWall(st.vz_top_m_s));
            }
        }
        let half_u = 0.5 * self.wall_speed_m_s;
        for &t in &self.spheres.top {
            kin[t as usize - base].vel = [half_u, 0.0, st.vz_top_m_s];
        }
        Ok(())
    }

    /// The next step's first half kick and drift of the top wall, and its spheres moved with
    /// it; returns their largest squared displacement since the last rebuild.
    pub fn start_top(&self, st: &mut WallState, kin: &mut [Kin], base: usize) -> f64 {
        let dt = self.dt_s;
        st.vz_top_m_s = self.half_kick(st.vz_top_m_s, st.top_fz_n);
        st.z_top_m += st.vz_top_m_s * dt;
        let half_u = 0.5 * self.wall_speed_m_s;
        let mut md2 = 0.0f64;
        for &t in &self.spheres.top {
            let t = t as usize;
            let k = &mut kin[t - base];
            k.pos[0] += half_u * dt;
            k.pos[2] = st.z_top_m + self.spheres.top_dz_m[t];
            k.vel = [half_u, 0.0, st.vz_top_m_s];
            md2 = md2.max(integrator::displacement2(&k.pos, &self.pos_at_build[t]));
        }
        md2
    }

    /// Both walls' part of the next step's first half ([`Self::start_top`],
    /// [`Self::start_bottom`]); returns their spheres' largest squared displacement.
    pub fn start(&self, st: &mut WallState, kin: &mut [Kin], base: usize) -> f64 {
        self.start_top(st, kin, base)
            .max(self.start_bottom(kin, base))
    }

    /// The bottom wall's spheres moved by one step; returns their largest squared displacement
    /// since the last rebuild.
    pub fn start_bottom(&self, kin: &mut [Kin], base: usize) -> f64 {
        let half_u = 0.5 * self.wall_speed_m_s;
        let mut md2 = 0.0f64;
        for &b in &self.spheres.bottom {
            let b = b as usize;
            let k = &mut kin[b - base];
            k.pos[0] -= half_u * self.dt_s;
            md2 = md2.max(integrator::displacement2(&k.pos, &self.pos_at_build[b]));
        }
        md2
    }

    fn half_kick(&self, vz_m_s: f64, fz_n: f64) -> f64 {
        self.mode
            .half_kick(vz_m_s, fz_n, self.lx_m, self.ly_m, 0.5 * self.dt_s)
    }
}
