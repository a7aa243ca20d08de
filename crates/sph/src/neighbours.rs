//! Neighbour search: a cell grid rebuilt every step by a counting sort, and per-particle
//! neighbour lists (CSR) that every pass of the step reuses.
//!
//! Each particle's own smoothing length is respected: the cell size comes from a typical
//! support, and the few particles whose support is wider (see [`PointIndex`]) are found through
//! a coarse grid of their own. One large particle at a dry front therefore does not enlarge every
//! particle's search, which is what made a single global cell size of 2 h_max slow.

use rayon::prelude::*;

/// Particles per parallel chunk when building lists.
const CHUNK: usize = 512;

#[derive(Debug, Default, Clone)]
pub struct CellGrid {
    pub origin: [f64; 2],
    pub cell_size: f64,
    pub nx: usize,
    pub ny: usize,
    /// Start of each cell's points in `points` (len nx * ny + 1).
    pub cell_start: Vec<u32>,
    /// Point indices sorted by cell.
    pub points: Vec<u32>,
}

impl CellGrid {
    #[inline]
    pub fn cell_coords(&self, x: f64, y: f64) -> (usize, usize) {
        let cx = (((x - self.origin[0]) / self.cell_size) as isize).clamp(0, self.nx as isize - 1)
            as usize;
        let cy = (((y - self.origin[1]) / self.cell_size) as isize).clamp(0, self.ny as isize - 1)
            as usize;
        (cx, cy)
    }

    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> usize {
        let (cx, cy) = self.cell_coords(x, y);
        cy * self.nx + cx
    }

    /// Build over the points `which` (all when `None`) with cell size `cell_size` (> 0).
    pub fn build(&mut self, x: &[f64], y: &[f64], which: Option<&[u32]>, cell_size: f64) {
        let n = which.map_or(x.len(), |w| w.len());
        let index = |k: usize| which.map_or(k, |w| w[k] as usize);
        let (mut x0, mut y0, mut x1, mut y1) = (
            f64::INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NEG_INFINITY,
        );
        for k in 0..n {
            let i = index(k);
            x0 = x0.min(x[i]);
            x1 = x1.max(x[i]);
            y0 = y0.min(y[i]);
            y1 = y1.max(y[i]);
        }
        if n == 0 {
            (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
        }
        self.origin = [x0, y0];
        // Cap the grid's size so a few far-flung points cannot blow up memory.
        let cap = 4 * n.max(1024);
        let mut size = cell_size;
        loop {
            self.nx = ((x1 - x0) / size) as usize + 1;
            self.ny = ((y1 - y0) / size) as usize + 1;
            if self.nx.saturating_mul(self.ny) <= cap {
                break;
            }
            size *= 1.5;
        }
        self.cell_size = size;
        let cells = self.nx * self.ny;
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        let cell_ids: Vec<u32> = (0..n)
            .map(|k| self.cell_of(x[index(k)], y[index(k)]) as u32)
            .collect();
        for &c in &cell_ids {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.points.clear();
        self.points.resize(n, 0);
        let mut fill: Vec<u32> = self.cell_start[..cells].to_vec();
        for (k, &c) in cell_ids.iter().enumerate() {
            self.points[fill[c as usize] as usize] = index(k) as u32;
            fill[c as usize] += 1;
        }
    }

    /// Every point in the cells within `rings` of the cell containing (x, y).
    #[inline]
    pub fn for_each_candidate(&self, x: f64, y: f64, rings: usize, mut f: impl FnMut(usize)) {
        if self.points.is_empty() {
            return;
        }
        let (cx, cy) = self.cell_coords(x, y);
        for j in cy.saturating_sub(rings)..=(cy + rings).min(self.ny - 1) {
            let row = j * self.nx;
            let a = self.cell_start[row + cx.saturating_sub(rings)] as usize;
            let b = self.cell_start[row + (cx + rings).min(self.nx - 1) + 1] as usize;
            for &p in &self.points[a..b] {
                f(p as usize);
            }
        }
    }
}

/// Points on a hierarchy of grids: level k holds the points whose search radius is at most
/// c·2^k (and more than c·2^(k-1)), on cells of that size, c being a typical radius. A query
/// scans one ring of cells (more if its own radius is larger) on every level, so the few wide
/// supports of thin water at fronts never widen every particle's search.
#[derive(Debug, Default, Clone)]
pub struct PointIndex {
    levels: Vec<CellGrid>,
    members: Vec<Vec<u32>>,
}

impl PointIndex {
    /// `radius[i]` is point i's search radius (2 H); `cell_size` the typical one.
    pub fn build(&mut self, x: &[f64], y: &[f64], radius: &[f64], cell_size: f64) {
        for m in &mut self.members {
            m.clear();
        }
        for (i, &r) in radius.iter().enumerate() {
            let level = if r <= cell_size {
                0
            } else {
                ((r / cell_size).log2().ceil() as usize).min(30)
            };
            if self.members.len() <= level {
                self.members.resize(level + 1, Vec::new());
            }
            self.members[level].push(i as u32);
        }
        self.levels.resize(self.members.len(), CellGrid::default());
        for (k, grid) in self.levels.iter_mut().enumerate() {
            grid.build(x, y, Some(&self.members[k]), cell_size * (1u64 << k) as f64);
        }
    }

    /// Every point j that may lie within max(r, radius_j) of (x, y) (and more).
    #[inline]
    pub fn for_each_candidate(&self, x: f64, y: f64, r: f64, mut f: impl FnMut(usize)) {
        for grid in &self.levels {
            let rings = ((r / grid.cell_size).ceil() as usize).max(1);
            grid.for_each_candidate(x, y, rings, &mut f);
        }
    }
}

/// Neighbour lists in CSR form for the first `n` points (the real particles).
#[derive(Debug, Default, Clone)]
pub struct NeighbourLists {
    pub start: Vec<u32>,
    pub list: Vec<u32>,
}

impl NeighbourLists {
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.list[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// For each of the first `n` points, every point j (itself included) with
    /// |x_i - x_j| < max(radius_i, radius_j).
    pub fn build(&mut self, index: &PointIndex, x: &[f64], y: &[f64], radius: &[f64], n: usize) {
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(n);
                let mut counts = Vec::with_capacity(range.len());
                let mut list = Vec::with_capacity(range.len() * 32);
                for i in range {
                    let before = list.len();
                    let (xi, yi, ri) = (x[i], y[i], radius[i]);
                    index.for_each_candidate(xi, yi, ri, |j| {
                        let (dx, dy) = (xi - x[j], yi - y[j]);
                        let r = ri.max(radius[j]);
                        if dx * dx + dy * dy < r * r {
                            list.push(j as u32);
                        }
                    });
                    counts.push((list.len() - before) as u32);
                }
                (counts, list)
            })
            .collect();
        self.start.clear();
        self.start.reserve(n + 1);
        self.start.push(0);
        self.list.clear();
        let mut total = 0u32;
        for (counts, list) in &chunks {
            for &c in counts {
                total += c;
                self.start.push(total);
            }
            self.list.extend_from_slice(list);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_match_brute_force_with_mixed_radii() {
        // A lattice with a few large-support points.
        let mut x = Vec::new();
        let mut y = Vec::new();
        let mut radius = Vec::new();
        for j in 0..20 {
            for i in 0..30 {
                x.push(i as f64 * 0.5 + 0.01 * ((i * j) % 7) as f64);
                y.push(j as f64 * 0.5);
                radius.push(if (i + j) % 37 == 0 { 4.0 } else { 1.2 });
            }
        }
        let mut index = PointIndex::default();
        index.build(&x, &y, &radius, 1.2);
        let mut lists = NeighbourLists::default();
        lists.build(&index, &x, &y, &radius, x.len());
        for i in 0..x.len() {
            let mut got: Vec<u32> = lists.of(i).to_vec();
            got.sort();
            let want: Vec<u32> = (0..x.len())
                .filter(|&j| {
                    let r = radius[i].max(radius[j]);
                    (x[i] - x[j]).powi(2) + (y[i] - y[j]).powi(2) < r * r
                })
                .map(|j| j as u32)
                .collect();
            assert_eq!(got, want, "particle {i}");
        }
    }
}
