//! Neighbour search: a cell grid rebuilt every step by a counting sort, and per-particle
//! neighbour lists (CSR) that every pass of the step reuses.
//!
//! Each particle's own smoothing length is respected: the cell size comes from a typical
//! support, and a particle whose support (or whose neighbours' supports) reach further searches a
//! wider ring of cells. One large particle at a dry front therefore does not enlarge every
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
    /// Rings of cells a search from this cell must cover so that every point whose support
    /// reaches into it is found.
    pub rings: Vec<u8>,
    pub max_rings: usize,
}

impl CellGrid {
    #[inline]
    pub fn cell_coords(&self, x: f64, y: f64) -> (usize, usize) {
        let cx = (((x - self.origin[0]) / self.cell_size) as isize).clamp(0, self.nx as isize - 1) as usize;
        let cy = (((y - self.origin[1]) / self.cell_size) as isize).clamp(0, self.ny as isize - 1) as usize;
        (cx, cy)
    }

    #[inline]
    pub fn cell_of(&self, x: f64, y: f64) -> usize {
        let (cx, cy) = self.cell_coords(x, y);
        cy * self.nx + cx
    }

    /// Build over points with positions (x, y) and search radii `radius` (= 2 H).
    /// `cell_size` must be positive.
    pub fn build(&mut self, x: &[f64], y: &[f64], radius: &[f64], cell_size: f64) {
        let n = x.len();
        let (mut x0, mut y0, mut x1, mut y1) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        for i in 0..n {
            x0 = x0.min(x[i]);
            x1 = x1.max(x[i]);
            y0 = y0.min(y[i]);
            y1 = y1.max(y[i]);
        }
        if n == 0 {
            (x0, y0, x1, y1) = (0.0, 0.0, 0.0, 0.0);
        }
        self.origin = [x0, y0];
        self.cell_size = cell_size;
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
        let cell_ids: Vec<u32> = (0..n).map(|i| self.cell_of(x[i], y[i]) as u32).collect();
        for &c in &cell_ids {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.points.clear();
        self.points.resize(n, 0);
        let mut fill: Vec<u32> = self.cell_start[..cells].to_vec();
        for (i, &c) in cell_ids.iter().enumerate() {
            self.points[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        // Rings: each cell needs at least one; a point whose radius spans k cells needs k rings
        // from its own cell and forces k rings on every cell within k of it.
        self.rings.clear();
        self.rings.resize(cells, 1);
        let mut cell_need = vec![1u8; cells];
        for i in 0..n {
            let k = ((radius[i] / self.cell_size).ceil() as usize).clamp(1, 255) as u8;
            let c = cell_ids[i] as usize;
            cell_need[c] = cell_need[c].max(k);
        }
        self.max_rings = 1;
        for c in 0..cells {
            let k = cell_need[c] as usize;
            if k <= 1 {
                continue;
            }
            self.max_rings = self.max_rings.max(k);
            let (cx, cy) = (c % self.nx, c / self.nx);
            for j in cy.saturating_sub(k)..=(cy + k).min(self.ny - 1) {
                for i in cx.saturating_sub(k)..=(cx + k).min(self.nx - 1) {
                    let r = &mut self.rings[j * self.nx + i];
                    *r = (*r).max(k as u8);
                }
            }
        }
    }

    /// Every point in the cells within `rings` of the cell containing (x, y).
    #[inline]
    pub fn for_each_candidate(&self, x: f64, y: f64, rings: usize, mut f: impl FnMut(usize)) {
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

    /// Rings to search around (x, y) for a query of radius `radius`.
    #[inline]
    pub fn rings_for(&self, x: f64, y: f64, radius: f64) -> usize {
        let own = (radius / self.cell_size).ceil() as usize;
        own.max(self.rings[self.cell_of(x, y)] as usize)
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
    pub fn build(&mut self, grid: &CellGrid, x: &[f64], y: &[f64], radius: &[f64], n: usize) {
        let chunks: Vec<(Vec<u32>, Vec<u32>)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(n);
                let mut counts = Vec::with_capacity(range.len());
                let mut list = Vec::with_capacity(range.len() * 32);
                for i in range {
                    let before = list.len();
                    let (xi, yi, ri) = (x[i], y[i], radius[i]);
                    let rings = grid.rings_for(xi, yi, ri);
                    grid.for_each_candidate(xi, yi, rings, |j| {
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
        let mut grid = CellGrid::default();
        grid.build(&x, &y, &radius, 1.2);
        let mut lists = NeighbourLists::default();
        lists.build(&grid, &x, &y, &radius, x.len());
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
