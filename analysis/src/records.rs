//! Column-oriented inputs of the analysis: the wall time series of a shear run and its
//! snapshots. These mirror what the engine records (`granrheo_sim::record`) without depending
//! on the engine; the pipeline fills them from the cached Parquet columns.
//!
//! Sign conventions: wall forces are the total contact forces *on the wall's glued spheres from
//! the mobile spheres*, N. Under compression the top wall is pushed up (`top_force_z_n > 0`) and
//! the bottom wall down (`bottom_force_z_n < 0`); the top wall moves in +x, so the material drags
//! it back (`top_force_x_n < 0`) and drags the bottom wall forward (`bottom_force_x_n > 0`).

use crate::error::AnalysisError;

/// Sphere kind code: free sphere.
pub const KIND_MOBILE: u8 = 0;
/// Sphere kind code: glued to the bottom wall.
pub const KIND_BOTTOM_WALL: u8 = 1;
/// Sphere kind code: glued to the top wall.
pub const KIND_TOP_WALL: u8 = 2;

/// Scalar samples of a shear run, one row per sample, in time order.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct WallSeries {
    /// Time, s.
    pub time_s: Vec<f64>,
    /// Shear strain U_w t / H₀.
    pub strain: Vec<f64>,
    /// Gap H between the walls' reference planes, m.
    pub height_m: Vec<f64>,
    /// Contact force on the top wall from mobile spheres, x component, N.
    pub top_force_x_n: Vec<f64>,
    /// Contact force on the top wall, y component, N.
    pub top_force_y_n: Vec<f64>,
    /// Contact force on the top wall, z component, N.
    pub top_force_z_n: Vec<f64>,
    /// Contact force on the bottom wall from mobile spheres, x component, N.
    pub bottom_force_x_n: Vec<f64>,
    /// Contact force on the bottom wall, y component, N.
    pub bottom_force_y_n: Vec<f64>,
    /// Contact force on the bottom wall, z component, N.
    pub bottom_force_z_n: Vec<f64>,
    /// Translational kinetic energy of the mobile spheres, J.
    pub kinetic_translational_j: Vec<f64>,
    /// Rotational kinetic energy of the mobile spheres, J.
    pub kinetic_rotational_j: Vec<f64>,
    /// Number of touching pairs, wall contacts included.
    pub contacts: Vec<u64>,
    /// Bulk Cauchy stress of the mobile region, row-major (xx, xy, xz, yx, …), Pa,
    /// compression positive (Love–Weber Σ f_i l_j / V with f on i and l = r_i − r_j, plus the
    /// kinetic part), when the engine recorded it.
    pub bulk_stress_pa: Option<Vec<[f64; 9]>>,
}

impl WallSeries {
    /// Number of samples (rows).
    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    /// True when there are no samples.
    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// Checks that every column has as many rows as `time_s`.
    pub fn validate(&self) -> Result<(), AnalysisError> {
        let need = self.time_s.len();
        let columns: [(&'static str, usize); 11] = [
            ("strain", self.strain.len()),
            ("height_m", self.height_m.len()),
            ("top_force_x_n", self.top_force_x_n.len()),
            ("top_force_y_n", self.top_force_y_n.len()),
            ("top_force_z_n", self.top_force_z_n.len()),
            ("bottom_force_x_n", self.bottom_force_x_n.len()),
            ("bottom_force_y_n", self.bottom_force_y_n.len()),
            ("bottom_force_z_n", self.bottom_force_z_n.len()),
            (
                "kinetic_translational_j",
                self.kinetic_translational_j.len(),
            ),
            ("kinetic_rotational_j", self.kinetic_rotational_j.len()),
            ("contacts", self.contacts.len()),
        ];
        for (column, have) in columns {
            if have != need {
                return Err(AnalysisError::ColumnLength { column, have, need });
            }
        }
        if let Some(bulk) = &self.bulk_stress_pa {
            if bulk.len() != need {
                return Err(AnalysisError::ColumnLength {
                    column: "bulk_stress_pa",
                    have: bulk.len(),
                    need,
                });
            }
        }
        Ok(())
    }
}

/// Sphere columns of one snapshot (one row per sphere, wall spheres included).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SphereColumns {
    /// Stable identity.
    pub tag: Vec<u32>,
    /// Kind code: [`KIND_MOBILE`], [`KIND_BOTTOM_WALL`] or [`KIND_TOP_WALL`].
    pub kind: Vec<u8>,
    /// Radius, m.
    pub radius_m: Vec<f64>,
    /// Position, m (x, y wrapped into [0, L)).
    pub pos_m: Vec<[f64; 3]>,
    /// Velocity, m/s.
    pub vel_m_s: Vec<[f64; 3]>,
    /// Angular velocity, rad/s.
    pub omega_rad_s: Vec<[f64; 3]>,
}

impl SphereColumns {
    /// Number of spheres.
    pub fn len(&self) -> usize {
        self.tag.len()
    }

    /// True when the snapshot carries no spheres.
    pub fn is_empty(&self) -> bool {
        self.tag.is_empty()
    }

    fn validate(&self) -> Result<(), AnalysisError> {
        let need = self.tag.len();
        let columns: [(&'static str, usize); 5] = [
            ("sphere.kind", self.kind.len()),
            ("sphere.radius_m", self.radius_m.len()),
            ("sphere.pos_m", self.pos_m.len()),
            ("sphere.vel_m_s", self.vel_m_s.len()),
            ("sphere.omega_rad_s", self.omega_rad_s.len()),
        ];
        for (column, have) in columns {
            if have != need {
                return Err(AnalysisError::ColumnLength { column, have, need });
            }
        }
        let mut tags = self.tag.clone();
        tags.sort_unstable();
        if let Some(w) = tags.windows(2).find(|w| w[0] == w[1]) {
            return Err(AnalysisError::InvalidInput {
                name: "sphere.tag",
                value: format!("{} (twice)", w[0]),
                allowed: "unique tags",
            });
        }
        if let Some(&k) = self.kind.iter().find(|&&k| k > KIND_TOP_WALL) {
            return Err(AnalysisError::InvalidInput {
                name: "sphere.kind",
                value: format!("{k}"),
                allowed: "0 (mobile), 1 (bottom wall) or 2 (top wall)",
            });
        }
        Ok(())
    }

    /// Index of each tag, sorted by tag, for look-ups by [`SphereColumns::index_of`].
    pub fn tag_index(&self) -> TagIndex {
        let mut pairs: Vec<(u32, usize)> = self.tag.iter().copied().zip(0..).collect();
        pairs.sort_unstable();
        TagIndex { pairs }
    }
}

/// Sorted (tag, row) pairs of a snapshot's spheres.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TagIndex {
    pairs: Vec<(u32, usize)>,
}

impl TagIndex {
    /// Row of `tag`, or [`AnalysisError::UnknownTag`].
    pub fn row(&self, tag: u32) -> Result<usize, AnalysisError> {
        self.pairs
            .binary_search_by_key(&tag, |&(t, _)| t)
            .map(|i| self.pairs[i].1)
            .map_err(|_| AnalysisError::UnknownTag { tag })
    }
}

/// Contact columns of one snapshot (one row per touching pair). Forces act on `tag_i`; the
/// opposite force acts on `tag_j`.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct ContactColumns {
    /// First sphere of the pair.
    pub tag_i: Vec<u32>,
    /// Second sphere of the pair.
    pub tag_j: Vec<u32>,
    /// Normal force magnitude (positive = repulsive), N.
    pub f_n_n: Vec<f64>,
    /// Tangential force on i, N.
    pub f_t_n: Vec<[f64; 3]>,
    /// Overlap δ, m.
    pub delta_m: Vec<f64>,
    /// Branch vector r_i − r_j (minimum image), m.
    pub branch_m: Vec<[f64; 3]>,
}

impl ContactColumns {
    /// Number of contacts.
    pub fn len(&self) -> usize {
        self.tag_i.len()
    }

    /// True when the snapshot carries no contacts.
    pub fn is_empty(&self) -> bool {
        self.tag_i.is_empty()
    }

    fn validate(&self) -> Result<(), AnalysisError> {
        let need = self.tag_i.len();
        let columns: [(&'static str, usize); 5] = [
            ("contact.tag_j", self.tag_j.len()),
            ("contact.f_n_n", self.f_n_n.len()),
            ("contact.f_t_n", self.f_t_n.len()),
            ("contact.delta_m", self.delta_m.len()),
            ("contact.branch_m", self.branch_m.len()),
        ];
        for (column, have) in columns {
            if have != need {
                return Err(AnalysisError::ColumnLength { column, have, need });
            }
        }
        Ok(())
    }

    /// Force on sphere i of contact `c` (normal along the unit branch vector plus tangential), N.
    pub fn force_on_i(&self, c: usize) -> [f64; 3] {
        let l = self.branch_m[c];
        let norm = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        let ft = self.f_t_n[c];
        let fnn = self.f_n_n[c];
        if norm > 0.0 {
            [
                fnn * l[0] / norm + ft[0],
                fnn * l[1] / norm + ft[1],
                fnn * l[2] / norm + ft[2],
            ]
        } else {
            ft
        }
    }
}

/// One snapshot of a shear run: geometry, spheres and contacts (either may be empty when not
/// recorded).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct SnapshotFrame {
    /// Time, s.
    pub time_s: f64,
    /// Strain.
    pub strain: f64,
    /// Periodic length in x, m.
    pub lx_m: f64,
    /// Periodic length in y, m.
    pub ly_m: f64,
    /// Bottom wall's reference plane z, m.
    pub z_bottom_m: f64,
    /// Top wall's reference plane z, m.
    pub z_top_m: f64,
    /// Relative wall speed U_w, m/s.
    pub wall_speed_m_s: f64,
    /// Spheres (empty unless particles were recorded).
    pub spheres: SphereColumns,
    /// Contacts (empty unless contacts were recorded).
    pub contacts: ContactColumns,
}

impl SnapshotFrame {
    /// Checks column lengths, kind codes, unique tags and the geometry.
    pub fn validate(&self) -> Result<(), AnalysisError> {
        self.spheres.validate()?;
        self.contacts.validate()?;
        crate::error::require_positive("lx_m", self.lx_m)?;
        crate::error::require_positive("ly_m", self.ly_m)?;
        let gap = self.z_top_m - self.z_bottom_m;
        if !(gap.is_finite() && gap > 0.0) {
            return Err(AnalysisError::InvalidInput {
                name: "z_top_m - z_bottom_m",
                value: format!("{gap}"),
                allowed: "finite and > 0",
            });
        }
        Ok(())
    }

    /// Gap between the walls' reference planes, m.
    pub fn height_m(&self) -> f64 {
        self.z_top_m - self.z_bottom_m
    }

    /// True when the snapshot has particle states.
    pub fn has_spheres(&self) -> bool {
        !self.spheres.is_empty()
    }

    /// True when the snapshot has a contact list (and the particle states it refers to).
    pub fn has_contacts(&self) -> bool {
        !self.contacts.is_empty() && !self.spheres.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_spheres(tags: [u32; 2]) -> SnapshotFrame {
        let mut s = SphereColumns::default();
        for t in tags {
            s.tag.push(t);
            s.kind.push(KIND_MOBILE);
            s.radius_m.push(1e-3);
            s.pos_m.push([0.0, 0.0, 1e-3]);
            s.vel_m_s.push([0.0; 3]);
            s.omega_rad_s.push([0.0; 3]);
        }
        SnapshotFrame {
            lx_m: 0.01,
            ly_m: 0.01,
            z_top_m: 0.01,
            spheres: s,
            ..SnapshotFrame::default()
        }
    }

    #[test]
    fn frame_validation_catches_bad_columns() {
        assert_eq!(two_spheres([3, 7]).validate(), Ok(()));
        assert!(matches!(
            two_spheres([3, 3]).validate(),
            Err(AnalysisError::InvalidInput {
                name: "sphere.tag",
                ..
            })
        ));
        let mut f = two_spheres([3, 7]);
        f.spheres.radius_m.pop();
        assert_eq!(
            f.validate(),
            Err(AnalysisError::ColumnLength {
                column: "sphere.radius_m",
                have: 1,
                need: 2
            })
        );
        let mut f = two_spheres([3, 7]);
        f.spheres.kind[1] = 9;
        assert!(f.validate().is_err());
        let mut f = two_spheres([3, 7]);
        f.z_top_m = -1.0;
        assert!(f.validate().is_err());
    }

    #[test]
    fn force_on_i_adds_normal_and_tangential_parts() {
        let c = ContactColumns {
            tag_i: vec![1],
            tag_j: vec![2],
            f_n_n: vec![2.0],
            f_t_n: vec![[0.0, 0.5, 0.0]],
            delta_m: vec![1e-6],
            branch_m: vec![[0.0, 0.0, -2e-3]],
        };
        assert_eq!(c.force_on_i(0), [0.0, 0.5, -2.0]);
    }
}
