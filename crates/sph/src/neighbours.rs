//! Neighbour search: a cell grid rebuilt every step by a counting sort, and per-particle
//! neighbour lists, in blocks of `CHUNK` particles whose buffers are refilled in place every
//! step, that every pass of the step reuses (the gradient pass prunes them to the force pairs).
//!
//! Each particle's own smoothing length is respected: the cell size comes from a typical
//! support, and the few particles whose support is wider (see [`PointIndex`]) are found through
//! a coarse grid of their own. One large particle at a dry front therefore does not enlarge every
//! particle's search, which is what made a single global cell size of 2 h_max slow.

use rayon::prelude::*;

/// Particles per block of neighbour lists: one parallel task, and one list buffer that is
/// refilled in place every step (no allocation once the buffers have grown).
pub const CHUNK: usize = 256;
/// Cells per search radius: cells of half a radius make a query scan 5 x 5 cells of a quarter
/// of the area each, about 30 % fewer candidates than 3 x 3 cells of a full radius.
const CELLS_PER_RADIUS: usize = 2;

#[derive(Debug, Default, Clone)]
pub struct CellGrid {
    pub origin: [f64; 2],
    pub cell_size: f64,
    /// 1 / cell_size: a query multiplies where it would divide (the scan is a hair wider than
    /// its disc, so the rounding cannot drop a cell).
    inv_cell_size: f64,
    pub nx: usize,
    pub ny: usize,
    /// Start of each cell's points in `points` (len nx * ny + 1).
    pub cell_start: Vec<u32>,
    /// Point indices sorted by cell (stable: increasing index within a cell).
    pub points: Vec<u32>,
    /// Scratch: the cell of each point, then the fill position of each cell.
    cell_ids: Vec<u32>,
    fill: Vec<u32>,
    /// Coordinates and squared query radius of `points`, in the same order (filled by
    /// [`PointIndex`]: the radius it was built with, or a smaller one from
    /// [`PointIndex::set_query_radius`]): a query streams through them instead of gathering
    /// from the particle arrays, and compares squares (max(r, r_j)² = max(r², r_j²), the same
    /// bits, one product fewer per candidate).
    sorted_x: Vec<f64>,
    sorted_y: Vec<f64>,
    sorted_radius2: Vec<f64>,
    /// The largest query radius of `points`: a query need not reach farther than this or its
    /// own radius.
    largest_radius: f64,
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
    /// The bounds and the cell of every point are found in parallel, the counting sort itself is
    /// serial (a few operations per point).
    #[inline(never)]
    pub fn build(&mut self, x: &[f64], y: &[f64], which: Option<&[u32]>, cell_size: f64) {
        let n = which.map_or(x.len(), |w| w.len());
        let index = |k: usize| which.map_or(k, |w| w[k] as usize);
        let inf = f64::INFINITY;
        let (mut x0, mut y0, mut x1, mut y1) = (0..n)
            .into_par_iter()
            .with_min_len(4096)
            .fold(
                || (inf, inf, -inf, -inf),
                |(a, b, c, d), k| {
                    let i = index(k);
                    (a.min(x[i]), b.min(y[i]), c.max(x[i]), d.max(y[i]))
                },
            )
            .reduce(
                || (inf, inf, -inf, -inf),
                |p, q| (p.0.min(q.0), p.1.min(q.1), p.2.max(q.2), p.3.max(q.3)),
            );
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
        self.inv_cell_size = 1.0 / size;
        let cells = self.nx * self.ny;
        let mut cell_ids = std::mem::take(&mut self.cell_ids);
        cell_ids.resize(n, 0);
        {
            let grid = &*self;
            cell_ids
                .par_iter_mut()
                .with_min_len(4096)
                .enumerate()
                .for_each(|(k, c)| {
                    let i = index(k);
                    *c = grid.cell_of(x[i], y[i]) as u32;
                });
        }
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for &c in &cell_ids {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.points.clear();
        self.points.resize(n, 0);
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start[..cells]);
        for (k, &c) in cell_ids.iter().enumerate() {
            let slot = &mut self.fill[c as usize];
            self.points[*slot as usize] = index(k) as u32;
            *slot += 1;
        }
        self.cell_ids = cell_ids;
    }

    fn fill_sorted(&mut self, x: &[f64], y: &[f64], radius: &[f64]) {
        let points = &self.points;
        for (out, from) in [(&mut self.sorted_x, x), (&mut self.sorted_y, y)] {
            out.clear();
            out.par_extend(
                points
                    .par_iter()
                    .with_min_len(4096)
                    .map(|&p| from[p as usize]),
            );
        }
        self.fill_radius(radius);
    }

    fn fill_radius(&mut self, radius: &[f64]) {
        self.sorted_radius2.clear();
        self.sorted_radius2.par_extend(
            self.points
                .par_iter()
                .with_min_len(4096)
                .map(|&p| radius[p as usize] * radius[p as usize]),
        );
        self.largest_radius = self
            .points
            .par_iter()
            .with_min_len(4096)
            .map(|&p| radius[p as usize])
            .reduce(|| 0.0, f64::max);
    }

    /// Write to `out` from `*used` on every point j with |(x, y) - x_j| < max(r, radius_j),
    /// all of which lie within `reach` (>= r), and advance `*used` past them: only the cells a
    /// disc of radius `reach` touches are scanned, row by row. `out` only grows (its length is
    /// the buffer's, `*used` the entries in use). Without a branch per candidate: every
    /// candidate is written, and the write position advances only for a hit (about half of
    /// them are, which no branch predictor can guess).
    #[inline]
    fn append_within(
        &self,
        (x, y, r): (f64, f64, f64),
        reach: f64,
        out: &mut Vec<u32>,
        used: &mut usize,
    ) {
        // A hair wider than the disc, so rounding cannot drop a cell it touches.
        let reach = reach * (1.0 + 1e-9);
        let r2 = r * r;
        let (ox, oy, cs) = (self.origin[0], self.origin[1], self.cell_size);
        let per_cell = self.inv_cell_size;
        let (lo, hi) = ((y - reach - oy) * per_cell, (y + reach - oy) * per_cell);
        if !(hi >= 0.0 && lo < self.ny as f64) {
            return;
        }
        let (j0, j1) = (cell_index(lo, self.ny - 1), cell_index(hi, self.ny - 1));
        for j in j0..=j1 {
            let (y0, y1) = (oy + j as f64 * cs, oy + (j + 1) as f64 * cs);
            let gap = if y < y0 {
                y0 - y
            } else if y > y1 {
                y - y1
            } else {
                0.0
            };
            let half = (reach * reach - gap * gap).max(0.0).sqrt() * (1.0 + 1e-9);
            let (lo, hi) = ((x - half - ox) * per_cell, (x + half - ox) * per_cell);
            if !(hi >= 0.0 && lo < self.nx as f64) {
                continue;
            }
            let (c0, c1) = (cell_index(lo, self.nx - 1), cell_index(hi, self.nx - 1));
            let row = j * self.nx;
            let a = self.cell_start[row + c0] as usize;
            let b = self.cell_start[row + c1 + 1] as usize;
            let candidates = self.sorted_x[a..b]
                .iter()
                .zip(&self.sorted_y[a..b])
                .zip(&self.sorted_radius2[a..b])
                .zip(&self.points[a..b]);
            let need = *used + (b - a);
            if need > out.len() {
                // A little beyond the need: the buffer's length is resident memory.
                out.resize(need + 64, 0);
            }
            let slots = &mut out[*used..need];
            let mut hits = 0;
            for (((&xj, &yj), &rj2), &p) in candidates {
                let (dx, dy) = (x - xj, y - yj);
                let reach2 = if rj2 > r2 { rj2 } else { r2 };
                slots[hits] = p;
                hits += (dx * dx + dy * dy < reach2) as usize;
            }
            *used += hits;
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

/// The cell of coordinate `f` (in cells) clamped to 0..=last: `(f.max(0.0) as usize).min(last)`,
/// the same cell, through an i32 (a float converts to usize, and `f64::max` handles NaN, in
/// several instructions more: 7 % of the list building's).
#[inline(always)]
fn cell_index(f: f64, last: usize) -> usize {
    let c = f as i32;
    if c <= 0 {
        0
    } else {
        (c as usize).min(last)
    }
}

/// Points on a hierarchy of grids: level k holds the points whose search radius is at most
/// R_k = c·2^k (and more than c·2^(k-1)), on cells of R_k / 2, c being a typical radius. A query
/// of radius r scans the cells within max(r, the level's largest query radius) on every level,
/// so the few wide supports of thin water at fronts never widen every particle's search.
#[derive(Debug, Default, Clone)]
pub struct PointIndex {
    levels: Vec<CellGrid>,
    /// R_k of each level (for [`Self::for_each_candidate`]).
    reach: Vec<f64>,
    members: Vec<Vec<u32>>,
}

impl PointIndex {
    /// `radius[i]` is point i's search radius (2 H); `cell_size` the typical one.
    #[inline(never)]
    pub fn build(&mut self, x: &[f64], y: &[f64], radius: &[f64], cell_size: f64) {
        for m in &mut self.members {
            m.clear();
        }
        let largest = radius.par_iter().cloned().reduce(|| 0.0, f64::max);
        if largest <= cell_size {
            // One level holds every point (a near-uniform flow): no membership pass. Coarser
            // levels left from earlier steps are emptied, their buffers kept.
            if self.levels.is_empty() {
                self.levels.push(CellGrid::default());
            }
            self.reach.clear();
            for (k, grid) in self.levels.iter_mut().enumerate() {
                self.reach.push(cell_size * (1u64 << k) as f64);
                grid.points.clear();
            }
            self.levels[0].build(x, y, None, cell_size / CELLS_PER_RADIUS as f64);
            self.levels[0].fill_sorted(x, y, radius);
            return;
        }
        for (i, &r) in radius.iter().enumerate() {
            // The smallest k with r <= c 2^k (at most 30), by doubling: exact, where
            // ceil(log2(r / c)) (two calls into libm per point) could round across a level.
            let (mut level, mut level_reach) = (0, cell_size);
            while r > level_reach && level < 30 {
                level += 1;
                level_reach *= 2.0;
            }
            if self.members.len() <= level {
                self.members.resize(level + 1, Vec::new());
            }
            self.members[level].push(i as u32);
        }
        self.levels.resize(self.members.len(), CellGrid::default());
        self.reach.clear();
        for (k, grid) in self.levels.iter_mut().enumerate() {
            let reach = cell_size * (1u64 << k) as f64;
            self.reach.push(reach);
            let which = if k == 0 && self.members[0].len() == radius.len() {
                None
            } else {
                Some(&self.members[k][..])
            };
            grid.build(x, y, which, reach / CELLS_PER_RADIUS as f64);
            grid.fill_sorted(x, y, radius);
        }
    }

    /// Replace the radii that [`Self::append_within`] tests against (`radius[i]` for point
    /// i, at most the radius it was built with) and keep the grids: the lists then come out
    /// in the same order, less the pairs the smaller radii leave out.
    #[inline(never)]
    pub fn set_query_radius(&mut self, radius: &[f64]) {
        for grid in &mut self.levels {
            if !grid.points.is_empty() {
                grid.fill_radius(radius);
            }
        }
    }

    /// Write to `out` from `*used` on every point j with |(x, y) - x_j| < max(r, radius_j),
    /// level by level, cell by cell, and advance `*used` past them (`out` only grows). Only
    /// the cells within max(r, the level's largest radius) are scanned, in the grid's order.
    #[inline]
    pub fn append_within(&self, x: f64, y: f64, r: f64, out: &mut Vec<u32>, used: &mut usize) {
        for grid in &self.levels {
            if grid.points.is_empty() {
                continue;
            }
            grid.append_within((x, y, r), r.max(grid.largest_radius), out, used);
        }
    }

    /// Every point j that may lie within max(r, radius_j) of (x, y) (and more).
    #[inline]
    pub fn for_each_candidate(&self, x: f64, y: f64, r: f64, mut f: impl FnMut(usize)) {
        for (grid, &reach) in self.levels.iter().zip(&self.reach) {
            if grid.points.is_empty() {
                continue;
            }
            let rings = (r.max(reach) / grid.cell_size).ceil() as usize;
            grid.for_each_candidate(x, y, rings, &mut f);
        }
    }
}

/// The lists of one block of `CHUNK` consecutive particles.
#[derive(Debug, Default, Clone)]
pub struct ListBlock {
    /// Start of each particle's list in `list` (len CHUNK + 1 or fewer for the last block).
    start: Vec<u32>,
    /// Entries in use from each start (lists can be pruned in place).
    len: Vec<u32>,
    /// The lists, one after the other; the buffer only grows (entries past the last list's
    /// end are left from earlier steps).
    list: Vec<u32>,
}

impl ListBlock {
    #[inline]
    pub fn of(&self, k: usize) -> &[u32] {
        let a = self.start[k] as usize;
        &self.list[a..a + self.len[k] as usize]
    }

    /// Particle k's list, to edit in place (with [`Self::set_len`] to shorten it).
    #[inline]
    pub fn entries_mut(&mut self, k: usize) -> &mut [u32] {
        let a = self.start[k] as usize;
        &mut self.list[a..a + self.len[k] as usize]
    }

    /// Keep the first `len` entries of particle k's list (at most its length).
    #[inline]
    pub fn set_len(&mut self, k: usize, len: usize) {
        debug_assert!(len <= self.len[k] as usize);
        self.len[k] = len as u32;
    }

    /// Keep only the entries of particle k's list for which `keep` holds (order kept). Every
    /// entry is written back and the write position advances only for those kept: no branch.
    #[inline]
    pub fn retain(&mut self, k: usize, mut keep: impl FnMut(u32) -> bool) {
        let a = self.start[k] as usize;
        let len = self.len[k] as usize;
        let list = &mut self.list[a..a + len];
        let mut w = 0;
        for r in 0..len {
            let j = list[r];
            let kept = keep(j);
            list[w] = j;
            w += kept as usize;
        }
        self.len[k] = w as u32;
    }
}

/// Neighbour lists for the first `n` points (the real particles), in blocks of `CHUNK`.
#[derive(Debug, Default, Clone)]
pub struct NeighbourLists {
    pub blocks: Vec<ListBlock>,
}

impl NeighbourLists {
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        self.blocks[i / CHUNK].of(i % CHUNK)
    }

    /// For each of the first `n` points, every point j (itself included) with
    /// |x_i - x_j| < max(radius_i, radius_j), in the order the index yields them. `radius`
    /// must be the index's query radius (the one it was built with, or set since).
    #[inline(never)]
    pub fn build(&mut self, index: &PointIndex, x: &[f64], y: &[f64], radius: &[f64], n: usize) {
        self.blocks
            .resize_with(n.div_ceil(CHUNK), ListBlock::default);
        self.blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, block)| {
                let range = c * CHUNK..((c + 1) * CHUNK).min(n);
                block.start.clear();
                block.len.clear();
                let mut used = 0;
                for i in range {
                    let before = used;
                    block.start.push(before as u32);
                    index.append_within(x[i], y[i], radius[i], &mut block.list, &mut used);
                    block.len.push((used - before) as u32);
                }
                block.start.push(used as u32);
            });
    }
}

/// The places some particle's support may reach, as flags on a coarse grid: a bin is flagged
/// where a disc |x − x_i| < r_i overlaps it (the disc's bounding square of bins, so the flags
/// cover a little more than the discs: what they leave out no disc reaches).
///
/// Why: the ghosts are found for the largest search radius of the step, and at a thin front
/// one particle's radius can be ten times the typical one; every particle that far from a
/// wall then made ghosts that no support reached (EA test 3 at 2 m: 5,452 ghosts of which 432
/// were in a list, for 2,300 particles). The cover tells which of them to keep.
#[derive(Debug, Default, Clone)]
pub struct SupportCover {
    origin: [f64; 2],
    inv_bin: f64,
    nx: usize,
    ny: usize,
    flags: Vec<bool>,
}

impl SupportCover {
    /// Clear the cover and lay it over the box `[x0, y0, x1, y1]` in square bins of `bin` m,
    /// coarser if that would take more than `max_bins` bins.
    pub fn reset(&mut self, [x0, y0, x1, y1]: [f64; 4], bin: f64, max_bins: usize) {
        let (width, height) = ((x1 - x0).max(0.0), (y1 - y0).max(0.0));
        let mut bin = bin;
        loop {
            self.nx = (width / bin) as usize + 1;
            self.ny = (height / bin) as usize + 1;
            if self.nx.saturating_mul(self.ny) <= max_bins.max(1) {
                break;
            }
            bin *= 1.5;
        }
        self.origin = [x0, y0];
        self.inv_bin = 1.0 / bin;
        self.flags.clear();
        self.flags.resize(self.nx * self.ny, false);
    }

    /// The bins from coordinate `lo` to `hi` along an axis of `count` bins from `origin`,
    /// clamped to the grid; `None` if the range misses it.
    fn span(&self, lo: f64, hi: f64, origin: f64, count: usize) -> Option<(usize, usize)> {
        let (a, b) = ((lo - origin) * self.inv_bin, (hi - origin) * self.inv_bin);
        if !(b >= 0.0 && a < count as f64) {
            return None;
        }
        Some((a.max(0.0) as usize, (b as usize).min(count - 1)))
    }

    /// Flag the bins the disc of radius `r` about (x, y) overlaps.
    pub fn cover_disc(&mut self, x: f64, y: f64, r: f64) {
        let (Some((c0, c1)), Some((r0, r1))) = (
            self.span(x - r, x + r, self.origin[0], self.nx),
            self.span(y - r, y + r, self.origin[1], self.ny),
        ) else {
            return;
        };
        for row in r0..=r1 {
            self.flags[row * self.nx + c0..=row * self.nx + c1].fill(true);
        }
    }

    /// Whether a flagged bin holds (x, y): if not, no covered disc reaches it (nor any point
    /// off the box).
    pub fn covers(&self, x: f64, y: f64) -> bool {
        match (
            self.span(x, x, self.origin[0], self.nx),
            self.span(y, y, self.origin[1], self.ny),
        ) {
            (Some((c, _)), Some((r, _))) => self.flags[r * self.nx + c],
            _ => false,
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

    /// Every point inside a covered disc is covered, whatever the bins (coarsened here by the
    /// cap on their number), and a point far from every disc is not.
    #[test]
    fn the_support_cover_covers_its_discs() {
        let discs = [(3.0, 4.0, 2.5), (40.0, 10.0, 0.3), (-5.0, 30.0, 12.0)];
        for max_bins in [10_000, 50] {
            let mut cover = SupportCover::default();
            cover.reset([-20.0, -5.0, 60.0, 45.0], 1.0, max_bins);
            for &(x, y, r) in &discs {
                cover.cover_disc(x, y, r);
            }
            for k in 0..2000 {
                // Points on a spiral over the box.
                let (a, d) = (k as f64 * 0.37, k as f64 * 0.03);
                let (px, py) = (20.0 + d * a.cos(), 20.0 + d * a.sin());
                let inside = discs.iter().any(|&(x, y, r)| (px - x).hypot(py - y) < r);
                if inside {
                    assert!(cover.covers(px, py), "({px}, {py}) bins cap {max_bins}");
                }
            }
        }
        let mut cover = SupportCover::default();
        cover.reset([-20.0, -5.0, 60.0, 45.0], 1.0, 10_000);
        cover.cover_disc(3.0, 4.0, 2.5);
        assert!(!cover.covers(30.0, 30.0) && !cover.covers(3.0, 8.0));
        assert!(cover.covers(3.0, 4.0) && !cover.covers(100.0, 4.0));
    }
}
