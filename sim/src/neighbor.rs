//! Neighbour search: a cell list that builds the Verlet pair list (pairs closer than
//! R_i + R_j + skin), and the O(N²) brute-force reference used by tests.
//!
//! Periodic in x and y, open in z. Pairs come out sorted by (i, j) with i < j (indices are the
//! tag order), each with the image shift s such that r_i − (r_j − s) is the minimum-image branch
//! vector; the shift stays valid until the next rebuild because nothing moves by more than half
//! the skin in between. Pairs of two non-mobile (wall) spheres are never listed.

/// One Verlet pair: indices, periodic image shift and the pair's contact constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pair {
    /// Lower index (tag order).
    pub i: u32,
    /// Higher index.
    pub j: u32,
    /// Shift added to r_i − r_j in x, m (0 or ±L_x).
    pub shift_x: f64,
    /// Shift added to r_i − r_j in y, m (0 or ±L_y).
    pub shift_y: f64,
    /// k_n of the pair, N/m^{3/2}.
    pub k_n: f64,
    /// η_n of the pair, N s/m^{5/4}.
    pub eta_n: f64,
}

/// Minimum-image displacement in one periodic dimension.
#[inline(always)]
pub fn min_image(d: f64, l: f64) -> f64 {
    if d > 0.5 * l {
        d - l
    } else if d < -0.5 * l {
        d + l
    } else {
        d
    }
}

/// The spheres and the box a pair search looks at.
#[derive(Clone, Copy, Debug)]
pub struct Space<'a> {
    /// Centres, wrapped into [0, L) in x and y, m.
    pub pos: &'a [[f64; 3]],
    /// Radii, m.
    pub radius: &'a [f64],
    /// False for wall spheres (no wall–wall pairs).
    pub mobile: &'a [bool],
    /// Box lengths in x and y (periodic), m.
    pub lx: f64,
    /// See `lx`.
    pub ly: f64,
    /// Verlet skin: pairs closer than R_i + R_j + skin, m.
    pub skin_m: f64,
}

/// Scratch of the cell list, kept between rebuilds to avoid reallocations.
#[derive(Debug, Default, Clone)]
pub struct CellList {
    cell_of: Vec<u32>,
    cell_start: Vec<u32>,
    cell_items: Vec<u32>,
    row: Vec<(u32, f64, f64)>,
    /// Cells along x, y, z of the last binning.
    dims: [usize; 3],
}

impl CellList {
    /// Bytes held by the scratch arrays.
    pub fn heap_bytes(&self) -> usize {
        use crate::capacity_bytes as cap;
        cap(&self.cell_of) + cap(&self.cell_start) + cap(&self.cell_items) + cap(&self.row)
    }

    /// Builds the (i < j) pair list of spheres closer than R_i + R_j + `skin_m`.
    /// Positions must be wrapped into [0, L) in x and y. `mobile[i]` false marks wall spheres.
    /// Calls `emit(i, j, shift_x, shift_y)` in sorted (i, j) order.
    pub fn build(&mut self, space: &Space<'_>, emit: impl FnMut(u32, u32, f64, f64)) {
        self.bin(space);
        let mut row = std::mem::take(&mut self.row);
        self.search(0..space.pos.len(), space, &mut row, emit);
        self.row = row;
    }

    /// Sorts the spheres into cells no smaller than the largest reach (the first part of
    /// [`Self::build`]; [`Self::search`] then finds the pairs of any range of spheres).
    pub fn bin(&mut self, space: &Space<'_>) {
        let (pos, radius, lx, ly, skin_m) =
            (space.pos, space.radius, space.lx, space.ly, space.skin_m);
        let n = pos.len();
        if n == 0 {
            self.dims = [1, 1, 1];
            self.cell_start.clear();
            self.cell_start.extend([0, 0]);
            self.cell_of.clear();
            self.cell_items.clear();
            return;
        }
        let r_max = radius.iter().cloned().fold(0.0f64, f64::max);
        let cutoff = 2.0 * r_max + skin_m;
        let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in pos {
            zmin = zmin.min(p[2]);
            zmax = zmax.max(p[2]);
        }
        let nx = ((lx / cutoff).floor() as usize).max(1);
        let ny = ((ly / cutoff).floor() as usize).max(1);
        let nz = (((zmax - zmin) / cutoff).floor() as usize).max(1);
        let (cx, cy, cz) = (
            nx as f64 / lx,
            ny as f64 / ly,
            nz as f64 / (zmax - zmin).max(1e-300),
        );
        let ncell = nx * ny * nz;
        self.cell_of.clear();
        self.cell_of.reserve(n);
        for p in pos {
            let ix = ((p[0] * cx) as usize).min(nx - 1);
            let iy = ((p[1] * cy) as usize).min(ny - 1);
            let iz = (((p[2] - zmin) * cz) as usize).min(nz - 1);
            self.cell_of.push(((iz * ny + iy) * nx + ix) as u32);
        }
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        let mut fill: Vec<u32> = self.cell_start[..ncell].to_vec();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.cell_items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        self.dims = [nx, ny, nz];
    }

    /// The pairs (i, j > i) of the spheres i in `spheres`, as [`Self::build`] emits them, from
    /// the last [`Self::bin`] of the same positions; `row` is scratch. Takes `&self`, so that
    /// several threads can search disjoint ranges at once.
    pub fn search(
        &self,
        spheres: std::ops::Range<usize>,
        space: &Space<'_>,
        row: &mut Vec<(u32, f64, f64)>,
        mut emit: impl FnMut(u32, u32, f64, f64),
    ) {
        let Space {
            pos,
            radius,
            mobile,
            lx,
            ly,
            skin_m,
        } = *space;
        let [nx, ny, nz] = self.dims;
        // The distinct neighbour cells of cell c along an axis of m cells (at most 3; no heap
        // allocation, as this runs three times per sphere and rebuild).
        let offsets = |m: usize, c: usize, periodic: bool| -> ([usize; 3], usize) {
            let mut v = [0usize; 3];
            let mut len = 0usize;
            for d in [-1i64, 0, 1] {
                let k = c as i64 + d;
                let k = if periodic {
                    k.rem_euclid(m as i64)
                } else if k < 0 || k >= m as i64 {
                    continue;
                } else {
                    k
                };
                if !v[..len].contains(&(k as usize)) {
                    v[len] = k as usize;
                    len += 1;
                }
            }
            (v, len)
        };
        let mut neigh_cells: Vec<u32> = Vec::with_capacity(27);
        for i in spheres {
            let c = self.cell_of[i] as usize;
            let ix = c % nx;
            let iy = (c / nx) % ny;
            let iz = c / (nx * ny);
            neigh_cells.clear();
            let (oz, lz_o) = offsets(nz, iz, false);
            let (oy, ly_o) = offsets(ny, iy, true);
            let (ox, lx_o) = offsets(nx, ix, true);
            for &kz in &oz[..lz_o] {
                for &ky in &oy[..ly_o] {
                    for &kx in &ox[..lx_o] {
                        neigh_cells.push(((kz * ny + ky) * nx + kx) as u32);
                    }
                }
            }
            let pi = pos[i];
            let ri = radius[i];
            row.clear();
            for &nc in &neigh_cells {
                let (a, b) = (
                    self.cell_start[nc as usize],
                    self.cell_start[nc as usize + 1],
                );
                for &j in &self.cell_items[a as usize..b as usize] {
                    if (j as usize) <= i || (!mobile[i] && !mobile[j as usize]) {
                        continue;
                    }
                    let pj = pos[j as usize];
                    let raw_x = pi[0] - pj[0];
                    let raw_y = pi[1] - pj[1];
                    let dx = min_image(raw_x, lx);
                    let dy = min_image(raw_y, ly);
                    let dz = pi[2] - pj[2];
                    let reach = ri + radius[j as usize] + skin_m;
                    if dx * dx + dy * dy + dz * dz < reach * reach {
                        row.push((j, dx - raw_x, dy - raw_y));
                    }
                }
            }
            row.sort_unstable_by_key(|e| e.0);
            for &(j, sx, sy) in row.iter() {
                emit(i as u32, j, sx, sy);
            }
        }
    }
}

/// Brute-force reference: every (i < j) pair, not both walls, with minimum-image distance below
/// R_i + R_j + `reach_extra_m`, sorted. Positions need not be wrapped.
pub fn brute_force_pairs(
    pos: &[[f64; 3]],
    radius: &[f64],
    mobile: &[bool],
    lx: f64,
    ly: f64,
    reach_extra_m: f64,
) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            if !mobile[i] && !mobile[j] {
                continue;
            }
            let dx = min_image((pos[i][0] - pos[j][0]).rem_euclid(lx), lx);
            let dy = min_image((pos[i][1] - pos[j][1]).rem_euclid(ly), ly);
            let dz = pos[i][2] - pos[j][2];
            let reach = radius[i] + radius[j] + reach_extra_m;
            if dx * dx + dy * dy + dz * dz < reach * reach {
                out.push((i as u32, j as u32));
            }
        }
    }
    out
}
