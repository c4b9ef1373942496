//! Contact-network observables of one snapshot: coordination number Z_c, the solid fraction
//! of non-rattlers φ_NR and the rattler fraction.
//!
//! - Z_c: the mean number of contacts (listed touching pairs, wall spheres included as
//!   partners) per mobile sphere whose centre lies in the bulk slab.
//! - A non-rattler is a mobile sphere with at least `min_contacts` contacts (3 in the paper);
//!   φ_NR is the non-rattlers' volume inside the slab (exact cap volumes) over the slab's
//!   volume, and the rattler fraction is the share of slab spheres (centres in the slab) with
//!   fewer contacts.

use crate::error::AnalysisError;
use crate::records::{SnapshotFrame, KIND_MOBILE};
use crate::slab::{sphere_slab_volume, Slab};

/// Number of contacts of every sphere row of a snapshot.
pub fn contact_counts(frame: &SnapshotFrame) -> Result<Vec<u32>, AnalysisError> {
    let index = frame.spheres.tag_index();
    let mut counts = vec![0u32; frame.spheres.len()];
    let c = &frame.contacts;
    for k in 0..c.len() {
        counts[index.row(c.tag_i[k])?] += 1;
        counts[index.row(c.tag_j[k])?] += 1;
    }
    Ok(counts)
}

/// Contact-network observables of one snapshot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NetworkStats {
    /// Coordination number Z_c in the slab.
    pub z_c: f64,
    /// Solid fraction of non-rattlers in the slab.
    pub phi_nr: f64,
    /// Fraction of slab spheres with fewer than `min_contacts` contacts.
    pub rattler_fraction: f64,
    /// Mobile spheres with centres in the slab.
    pub n_spheres: usize,
}

/// Z_c, φ_NR and the rattler fraction of `frame` in `slab` (see the module docs). NaN values
/// when no mobile centre lies in the slab.
pub fn network_stats(
    frame: &SnapshotFrame,
    slab: Slab,
    min_contacts: u32,
) -> Result<NetworkStats, AnalysisError> {
    let counts = contact_counts(frame)?;
    let s = &frame.spheres;
    let mut n = 0usize;
    let mut contacts_sum = 0u64;
    let mut rattlers = 0usize;
    let mut nr_volume = 0.0;
    for i in (0..s.len()).filter(|&i| s.kind[i] == KIND_MOBILE) {
        let z = s.pos_m[i][2];
        if counts[i] >= min_contacts {
            nr_volume += sphere_slab_volume(z, s.radius_m[i], slab);
        }
        if slab.contains(z) {
            n += 1;
            contacts_sum += u64::from(counts[i]);
            if counts[i] < min_contacts {
                rattlers += 1;
            }
        }
    }
    let volume = frame.lx_m * frame.ly_m * slab.thickness_m();
    let (z_c, rattler_fraction) = if n > 0 {
        (contacts_sum as f64 / n as f64, rattlers as f64 / n as f64)
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(NetworkStats {
        z_c,
        phi_nr: if volume > 0.0 {
            nr_volume / volume
        } else {
            f64::NAN
        },
        rattler_fraction,
        n_spheres: n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::{ContactColumns, SphereColumns, KIND_BOTTOM_WALL};
    use std::f64::consts::PI;

    #[test]
    fn hand_built_graph_gives_hand_counted_z_c_and_phi_nr() {
        // Slab 1 ≤ z ≤ 9 in a 10 × 10 box. Mobile spheres (radius 0.5) 0..=4 at z = 5, sphere
        // 5 at z = 1 (half inside), sphere 6 at z = 9.6 (centre outside, cap inside), wall
        // sphere 7 at z = 0. Contacts: 0–1, 0–2, 0–3, 1–2, 1–3, 2–3 (a tetrahedron: 0..3 have
        // 3 each), 0–4, 5–7 (wall), 5–0, 6–4.
        let z = [5.0, 5.0, 5.0, 5.0, 5.0, 1.0, 9.6, 0.0];
        let mut s = SphereColumns::default();
        for (i, &zi) in z.iter().enumerate() {
            s.tag.push(10 + i as u32);
            s.kind.push(if i == 7 {
                KIND_BOTTOM_WALL
            } else {
                KIND_MOBILE
            });
            s.radius_m.push(0.5);
            s.pos_m.push([i as f64, 0.0, zi]);
            s.vel_m_s.push([0.0; 3]);
            s.omega_rad_s.push([0.0; 3]);
        }
        let pairs = [
            (0, 1),
            (0, 2),
            (0, 3),
            (1, 2),
            (1, 3),
            (2, 3),
            (0, 4),
            (5, 7),
            (5, 0),
            (6, 4),
        ];
        let mut c = ContactColumns::default();
        for (i, j) in pairs {
            c.tag_i.push(10 + i);
            c.tag_j.push(10 + j);
            c.f_n_n.push(1.0);
            c.f_t_n.push([0.0; 3]);
            c.delta_m.push(1e-6);
            c.branch_m.push([0.0, 0.0, 1.0]);
        }
        let frame = SnapshotFrame {
            lx_m: 10.0,
            ly_m: 10.0,
            z_bottom_m: 0.0,
            z_top_m: 10.0,
            spheres: s,
            contacts: c,
            ..SnapshotFrame::default()
        };
        let slab = Slab {
            z_low_m: 1.0,
            z_high_m: 9.0,
        };
        let st = network_stats(&frame, slab, 3).unwrap();
        // Counts: 0 → 5, 1 → 3, 2 → 3, 3 → 3, 4 → 2, 5 → 2, 6 → 1. Slab centres: 0..=5.
        assert_eq!(st.n_spheres, 6);
        assert!((st.z_c - 18.0 / 6.0).abs() < 1e-15);
        assert!((st.rattler_fraction - 2.0 / 6.0).abs() < 1e-15);
        // Non-rattlers 0..=3, all whole inside: 4 · (4/3)π 0.5³ over 10·10·8.
        let expected = 4.0 * 4.0 / 3.0 * PI * 0.125 / 800.0;
        assert!(
            (st.phi_nr - expected).abs() < 1e-15,
            "phi_nr = {}",
            st.phi_nr
        );
    }

    #[test]
    fn unknown_tag_is_a_typed_error() {
        let mut frame = SnapshotFrame {
            lx_m: 1.0,
            ly_m: 1.0,
            z_top_m: 1.0,
            ..SnapshotFrame::default()
        };
        frame.contacts.tag_i.push(1);
        frame.contacts.tag_j.push(2);
        assert_eq!(
            contact_counts(&frame),
            Err(AnalysisError::UnknownTag { tag: 1 })
        );
    }
}
