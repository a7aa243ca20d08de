//! Observers: point and line gauges, the maximum-depth grid, sampled from the particles by
//! kernel sums.

use crate::kernel::{unit_w_of, Shape, CUBIC_SPLINE, WENDLAND_1D, WENDLAND_2D};
use crate::sim::Simulation;
use floodsph_results::{GaugeKind, GaugeSample};
use floodsph_scenario::{Bed, Gauge, Grid, Prepared};
use rayon::prelude::*;

/// Depth (kernel sum over fluid and ghost particles, each with its own h) and Shepard-normalised
/// velocity at a point. `None` where no particle's support covers the point (dry). In 1D the
/// kernel sum is divided by the kernel's sum over the regular lattice through the two particles
/// on either side of the point, found in the same pass ([`LatticeSides::quadrature`]).
pub(crate) fn interpolate(sim: &Simulation, x: f64, y: f64) -> Option<(f64, f64, f64)> {
    let kernel = sim.kernel();
    let one_d = sim.params.dim == 1;
    let mut sums = PointSums::default();
    let mut sides = LatticeSides::NONE;
    for_each_reaching(sim, x, y, |j, w| {
        sums.add(sim, j, w);
        if one_d {
            sides.offer(x, sim.x[j], sim.smoothing_length[j]);
        }
    });
    let quadrature = if one_d && sums.shepard > 0.0 {
        sides.quadrature(x, &kernel)
    } else {
        1.0
    };
    sums.reading(sim, quadrature)
}

/// A reading's kernel sums at a point: Σ m W, Σ V W and Σ V W v.
#[derive(Debug, Default)]
struct PointSums {
    depth_mass: f64,
    shepard: f64,
    mom_x: f64,
    mom_y: f64,
}

impl PointSums {
    /// Add point j with kernel value `w` there.
    #[inline]
    fn add(&mut self, sim: &Simulation, j: usize, w: f64) {
        let volume = sim.mass[j] / sim.density[j];
        let (vx, vy) = sim.velocity_of(j);
        self.depth_mass += sim.mass[j] * w;
        self.shepard += volume * w;
        self.mom_x += volume * w * vx;
        self.mom_y += volume * w * vy;
    }

    /// Depth (the mass sum divided by `quadrature`) and Shepard velocity; `None` where dry.
    fn reading(&self, sim: &Simulation, quadrature: f64) -> Option<(f64, f64, f64)> {
        (self.shepard > 0.0).then(|| {
            (
                self.depth_mass / (quadrature * sim.params.density_per_depth),
                self.mom_x / self.shepard,
                self.mom_y / self.shepard,
            )
        })
    }
}

/// Each point (fluid, ghost, buffer) whose support covers (x, y) and that a reading there takes,
/// with its kernel at (x, y) times the share it is taken with (see
/// `Simulation::reading_share`).
#[inline]
fn for_each_reaching(sim: &Simulation, x: f64, y: f64, mut f: impl FnMut(usize, f64)) {
    let kernel = sim.kernel();
    let can_hide = sim.walls.can_hide();
    sim.cells.for_each_candidate(x, y, 0.0, |j| {
        let h = sim.smoothing_length[j];
        let r = crate::sim::norm(x - sim.x[j], y - sim.y[j]);
        if r >= 2.0 * h {
            return;
        }
        let share = if can_hide {
            sim.reading_share(j, x, y, !sim.walls.far_from_walls(x, y, r))
        } else {
            1.0
        };
        if share > 0.0 {
            f(j, kernel.w(r, h) * share);
        }
    });
}

/// The nearest point on each side of a place x whose support covers it: (position, h) of the
/// one at or left of x, and of the one right of it.
#[derive(Debug, Clone, Copy)]
struct LatticeSides {
    left: (f64, f64),
    right: (f64, f64),
}

impl LatticeSides {
    const NONE: LatticeSides = LatticeSides {
        left: (f64::NEG_INFINITY, 0.0),
        right: (f64::INFINITY, 0.0),
    };

    /// Take the point at `xj` with smoothing length `h` if it is nearer x than the one held.
    #[inline]
    fn offer(&mut self, x: f64, xj: f64, h: f64) {
        if (x - xj).abs() >= 2.0 * h {
            return;
        }
        if xj <= x {
            if xj > self.left.0 {
                self.left = (xj, h);
            }
        } else if xj < self.right.0 {
            self.right = (xj, h);
        }
    }

    /// The sum Σ_k W((k + f) s, h) s of the kernel over the regular lattice of spacing s
    /// through the two sides a and b (f = (x − x_a) / s, h interpolated between theirs). A
    /// kernel sum at x over such a lattice of uniform depth d is d times this, not d: with
    /// h = 1.2 s it is 1.0018 at a particle and 0.9992 midway, so an undivided 1D gauge read a
    /// uniform flow up to 0.26 % off depending on where it stood between particles, whatever
    /// the spacing (the error floor of the Stoker and M1 runs; BENCHMARKS.md, session 14). 1
    /// where there is no point on one side (a wet/dry front) or the two are more than a support
    /// apart (no lattice to speak of): the plain kernel sum then tapers the depth as before.
    fn quadrature(&self, x: f64, kernel: &crate::kernel::Kernel) -> f64 {
        let (left, right) = (self.left, self.right);
        let spacing = right.0 - left.0;
        if !spacing.is_finite() || spacing <= 0.0 {
            return 1.0;
        }
        let f = (x - left.0) / spacing;
        let h = left.1 + f * (right.1 - left.1);
        // Far apart (no lattice), or so close that the sum is 1 to a few parts in a million
        // (its swing falls as (s / π h)^4, 5e-6 at h = 8 s) and would take 2 h / s terms: two
        // points can be that close, as a particle next to a wall is to its own ghost.
        if spacing > 2.0 * h || h > 8.0 * spacing {
            return 1.0;
        }
        let reach = (2.0 * h / spacing).ceil() as i32 + 1;
        (-reach..=reach)
            .map(|k| kernel.w(((k as f64 + f) * spacing).abs(), h) * spacing)
            .sum()
    }
}

/// One sample per gauge, in the scenario's order. `wet_depth_m` decides which part of a line
/// gauge is wet (its mean level and depth).
pub(crate) fn sample_gauges(
    sim: &Simulation,
    gauges: &[Gauge],
    t: f64,
    wet_depth_m: f64,
) -> Vec<GaugeSample> {
    let one_d = sim.params.dim == 1;
    gauges
        .iter()
        .map(|g| {
            if let (Some(segment), false) = (&g.segment, one_d) {
                return sample_line(sim, segment, t, wet_depth_m);
            }
            let (x, y) = (
                g.x.unwrap_or(0.0),
                if one_d { 0.0 } else { g.y.unwrap_or(0.0) },
            );
            match interpolate(sim, x, y) {
                Some((depth, vx, vy)) if depth > 0.0 => GaugeSample {
                    t,
                    depth: Some(depth),
                    level: Some(depth + sim.bed.z(x, y)),
                    vx: Some(vx),
                    vy: if one_d { None } else { Some(vy) },
                    discharge: one_d.then_some(sim.params.channel_width_m * depth * vx),
                },
                _ => GaugeSample {
                    t,
                    depth: Some(0.0),
                    level: None,
                    vx: None,
                    vy: None,
                    discharge: None,
                },
            }
        })
        .collect()
}

/// Sample points per smallest smoothing length along a line gauge.
const LINE_SAMPLES_PER_H: f64 = 8.0;
/// At most this many sample points on one line gauge (a longer line is sampled more coarsely).
const MAX_LINE_SAMPLES: usize = 200_000;

/// Depth and unit discharge q = Σ_j m_j v_j W(r, h_j) / ρw at a point (fluid and ghost
/// particles, each with its own h).
///
/// q is the flux of the kernel-smoothed depth d̃ = Σ_j m_j W / ρw: for fixed h,
/// ∂d̃/∂t = −∇·q exactly, and a particle that crosses a line entirely contributes its whole
/// volume to ∫∫ q·n ds dt (the integral of the 2D kernel along any line through its support,
/// over its crossing, is 1). The Shepard-normalised velocity times the depth would not have that
/// property at the water's edge, where the normalisation inflates the thin tails.
fn depth_and_unit_discharge(sim: &Simulation, x: f64, y: f64) -> (f64, f64, f64) {
    let (mut depth_mass, mut qx, mut qy) = (0.0, 0.0, 0.0);
    for_each_reaching(sim, x, y, |j, w| {
        let mw = sim.mass[j] * w;
        let (vx, vy) = sim.velocity_of(j);
        depth_mass += mw;
        qx += mw * vx;
        qy += mw * vy;
    });
    let dpd = sim.params.density_per_depth;
    (depth_mass / dpd, qx / dpd, qy / dpd)
}

/// A line gauge: the discharge through the segment (m³/s, positive towards the left of the
/// direction from its first point to its second), by the midpoint rule on
/// [`LINE_SAMPLES_PER_H`] points per smallest smoothing length, and the mean water level and
/// depth over the part of the segment where the depth exceeds `wet_depth_m`. Where no part is
/// wet, level is empty and depth 0 (as at a dry point gauge); discharge is always given.
/// vx and vy are empty.
pub(crate) fn sample_line(
    sim: &Simulation,
    segment: &[[f64; 2]; 2],
    t: f64,
    wet_depth_m: f64,
) -> GaugeSample {
    let [[x0, y0], [x1, y1]] = *segment;
    let (dx, dy) = (x1 - x0, y1 - y0);
    let length = crate::sim::norm(dx, dy);
    // Left normal of the direction (dx, dy).
    let (nx, ny) = (-dy / length, dx / length);
    let h_min = sim.smoothing_length[..sim.n]
        .iter()
        .fold(f64::INFINITY, |a, &b| a.min(b));
    let per_h = if h_min.is_finite() && h_min > 0.0 {
        LINE_SAMPLES_PER_H / h_min
    } else {
        1.0
    };
    let samples = ((length * per_h).ceil() as usize).clamp(1, MAX_LINE_SAMPLES);
    let ds = length / samples as f64;
    // (q·n, wet, depth, level) per sample point, gathered in parallel and summed in order, so
    // the result does not depend on the number of threads.
    let points: Vec<(f64, bool, f64, f64)> = (0..samples)
        .into_par_iter()
        .map(|k| {
            let f = (k as f64 + 0.5) / samples as f64;
            let (x, y) = (x0 + f * dx, y0 + f * dy);
            if !sim.domain.contains(x, y) {
                return (0.0, false, 0.0, 0.0);
            }
            let (depth, qx, qy) = depth_and_unit_discharge(sim, x, y);
            let wet = depth > wet_depth_m;
            let level = if wet { depth + sim.bed.z(x, y) } else { 0.0 };
            (qx * nx + qy * ny, wet, depth, level)
        })
        .collect();
    let (mut discharge, mut wet_points, mut depth_sum, mut level_sum) = (0.0, 0usize, 0.0, 0.0);
    for &(qn, wet, depth, level) in &points {
        discharge += qn * ds;
        if wet {
            wet_points += 1;
            depth_sum += depth;
            level_sum += level;
        }
    }
    let wet = wet_points > 0;
    GaugeSample {
        t,
        depth: Some(if wet {
            depth_sum / wet_points as f64
        } else {
            0.0
        }),
        level: wet.then(|| level_sum / wet_points as f64),
        vx: None,
        vy: None,
        discharge: Some(discharge),
    }
}

pub(crate) fn gauge_kind(g: &Gauge) -> GaugeKind {
    if g.segment.is_some() {
        GaugeKind::Line
    } else {
        GaugeKind::Point
    }
}

/// The grid on which the maximum depth is kept: the terrain's grid by default, otherwise a grid
/// over the domain's bounds at `extent_cell_size_m` (default: the particle spacing). In 1D, one
/// row of square cells along the channel. NaN marks cells whose centre is outside the domain.
pub(crate) fn extent_grid(prepared: &Prepared, sim: &Simulation) -> Grid {
    let dim = prepared.scenario.dimensions;
    let requested = prepared.scenario.output.extent_cell_size_m;
    if let (Bed::Grid(g), None, 2) = (&prepared.bed, requested, dim) {
        return Grid {
            values: g
                .values
                .iter()
                .map(|z| if z.is_nan() { f64::NAN } else { 0.0 })
                .collect(),
            ..g.clone()
        };
    }
    let default = match &prepared.bed {
        Bed::Grid(g) => g.cell_size,
        _ => sim.params.spacing_m,
    };
    let cs = requested.unwrap_or(default);
    let [xmin, ymin, xmax, ymax] = sim.domain.bounds();
    let ncols = (((xmax - xmin) / cs).ceil() as usize).max(1);
    let nrows = if dim == 1 {
        1
    } else {
        (((ymax - ymin) / cs).ceil() as usize).max(1)
    };
    let mut grid = Grid {
        x0: xmin,
        y0: ymin,
        cell_size: cs,
        ncols,
        nrows,
        values: vec![0.0; ncols * nrows],
    };
    for row in 0..nrows {
        for col in 0..ncols {
            let (x, y) = (
                xmin + (col as f64 + 0.5) * cs,
                ymin + (row as f64 + 0.5) * cs,
            );
            let inside = if dim == 1 {
                sim.domain.contains(x, 0.0)
            } else {
                sim.domain.contains(x, y)
            };
            if !inside {
                grid.values[(nrows - 1 - row) * ncols + col] = f64::NAN;
            }
        }
    }
    grid
}

/// The result grids on the extent grid, updated after every step: the maximum depth, the time
/// the depth first exceeded `output.wet_depth_m` (the arrival time) and the maximum speed while
/// wet. NaN marks cells outside the domain in all three, and cells never wet in the last two.
///
/// The depth and velocity at a cell centre are those of [`interpolate`] (the kernel sum of fluid
/// and ghost particles, each with its own h, and the Shepard-normalised velocity), computed the
/// other way round: each point adds its kernel to the cells under its support, so only those
/// cells are touched and no neighbour search is made at the cell centres. The grid's rows are
/// cut into bands at least one support high; each point is listed (a sequential counting pass)
/// in the bands its support reaches, and each band, in parallel, sums its points into its own
/// cells: a gather per band, no locks or atomics, and each cell's sum runs over its points in
/// index order, whatever the number of threads.
pub(crate) struct ExtentGrids {
    pub max_depth: Grid,
    pub arrival_time: Grid,
    pub max_velocity: Grid,
    wet_depth_m: f64,
    one_d: bool,
    /// Storage rows (north first) per band.
    band_rows: usize,
    /// This step's Σ m W, Σ V W, Σ V W vx and Σ V W vy of each cell, band by band: a band's
    /// cells four times over, one sum after the other (so that the loop over a row's cells
    /// streams through four arrays); zero between updates.
    sums: Vec<f64>,
    /// The points whose support reaches each band (CSR).
    band_start: Vec<u32>,
    band_points: Vec<u32>,
    /// The first and last band each point's support reaches (first > last: none), found once
    /// for the counting and the filling pass.
    point_bands: Vec<(u32, u32)>,
}

/// The cells whose centres lie within [a - r, a + r] along one axis, as an inclusive range of
/// indices from the grid's origin `o` (cells of size `cs`, `n` of them); `None` if none.
#[inline]
fn centres_within(a: f64, r: f64, o: f64, cs: f64, n: usize) -> Option<(usize, usize)> {
    let lo = ceil((a - r - o) / cs - 0.5).max(0.0);
    let hi = floor((a + r - o) / cs - 0.5).min(n as f64 - 1.0);
    (lo <= hi).then_some((lo as usize, hi as usize))
}

/// Supports up to this many cells wide are scattered over their whole box (see `update`).
const WHOLE_ROWS_UP_TO: usize = 8;

/// Beyond this magnitude every f64 is an integer.
const INTEGRAL: f64 = 4_503_599_627_370_496.0;

/// `f64::floor`, inline: without SSE4.1 (the x86-64 baseline) `floor` and `ceil` are calls into
/// a software routine, and the grids made several per point and per row every step (about 2 %
/// of a thin-film run). Exact: the same value, up to the sign of a zero.
#[inline(always)]
fn floor(v: f64) -> f64 {
    if v.abs() < INTEGRAL {
        let t = v as i64 as f64;
        if t > v {
            t - 1.0
        } else {
            t
        }
    } else {
        v
    }
}

/// `f64::ceil`, inline (see [`floor`]).
#[inline(always)]
fn ceil(v: f64) -> f64 {
    if v.abs() < INTEGRAL {
        let t = v as i64 as f64;
        if t < v {
            t + 1.0
        } else {
            t
        }
    } else {
        v
    }
}

impl ExtentGrids {
    pub(crate) fn new(prepared: &Prepared, sim: &Simulation) -> ExtentGrids {
        let max_depth = extent_grid(prepared, sim);
        let never = Grid {
            values: vec![f64::NAN; max_depth.values.len()],
            ..max_depth.clone()
        };
        let support = 2.0 * sim.params.smoothing_ratio * sim.params.spacing_m;
        let band_rows = ((2.0 * support / max_depth.cell_size).ceil() as usize)
            .clamp(1, max_depth.nrows.max(1));
        ExtentGrids {
            sums: vec![0.0; 4 * max_depth.values.len()],
            arrival_time: never.clone(),
            max_velocity: never,
            max_depth,
            wet_depth_m: prepared.scenario.output.wet_depth_m(),
            one_d: sim.params.dim == 1,
            band_rows,
            band_start: Vec::new(),
            band_points: Vec::new(),
            point_bands: Vec::new(),
        }
    }

    /// Bring the grids up to date with the particles at time `sim.t`.
    pub(crate) fn update(&mut self, sim: &Simulation) {
        // The cells sum the run's kernel, its shape fixed per loop (see `add_row`).
        match sim.kernel().shape() {
            Shape::CubicSpline => self.update_with::<CUBIC_SPLINE>(sim),
            Shape::Wendland1d => self.update_with::<WENDLAND_1D>(sim),
            Shape::Wendland2d => self.update_with::<WENDLAND_2D>(sim),
        }
    }

    fn update_with<const SHAPE: u8>(&mut self, sim: &Simulation) {
        let g = &self.max_depth;
        let (ncols, nrows, cs, gx0, gy0) = (g.ncols, g.nrows, g.cell_size, g.x0, g.y0);
        if ncols == 0 || nrows == 0 || g.values.len() != ncols * nrows {
            return;
        }
        if self.one_d {
            self.update_1d::<SHAPE>(sim);
            return;
        }
        let points = sim.x.len();
        let bands = nrows.div_ceil(self.band_rows);
        let band_rows = self.band_rows;
        // Storage rows (0 = northernmost) whose cell centres are within `r` of `y`.
        let rows_of = |y: f64, r: f64| {
            let (lo, hi) = centres_within(y, r, gy0, cs, nrows)?;
            Some((nrows - 1 - hi, nrows - 1 - lo))
        };
        // Which bands each point's support reaches: count, then fill.
        let reach = |j: usize| {
            let r = 2.0 * sim.smoothing_length[j];
            let rows = rows_of(sim.y[j], r)?;
            centres_within(sim.x[j], r, gx0, cs, ncols)?;
            Some((rows.0 / band_rows, rows.1 / band_rows))
        };
        let mut point_bands = std::mem::take(&mut self.point_bands);
        point_bands.clear();
        point_bands.extend((0..points).map(|j| match reach(j) {
            Some((b0, b1)) => (b0 as u32, b1 as u32),
            None => (1, 0),
        }));
        let mut start = std::mem::take(&mut self.band_start);
        start.clear();
        start.resize(bands + 1, 0);
        for &(b0, b1) in &point_bands {
            for b in b0..=b1 {
                start[b as usize + 1] += 1;
            }
        }
        for b in 0..bands {
            start[b + 1] += start[b];
        }
        let mut listed = std::mem::take(&mut self.band_points);
        listed.clear();
        listed.resize(start[bands] as usize, 0);
        let mut fill: Vec<u32> = start[..bands].to_vec();
        for (j, &(b0, b1)) in point_bands.iter().enumerate() {
            for b in b0 as usize..=b1 as usize {
                listed[fill[b] as usize] = j as u32;
                fill[b] += 1;
            }
        }
        self.point_bands = point_bands;

        let sigma = sim.kernel().w(0.0, 1.0);
        let (t, wet_depth) = (sim.t, self.wet_depth_m);
        let dpd = sim.params.density_per_depth;
        let chunk = band_rows * ncols;
        let (start_ref, listed_ref) = (&start, &listed);
        let can_hide = sim.walls.can_hide();
        let ghosts = sim.n..sim.n + sim.ghost_source.len();
        let thinnest = sim.walls.thinnest_m();
        self.sums
            .par_chunks_mut(4 * chunk)
            .zip(self.max_depth.values.par_chunks_mut(chunk))
            .zip(self.arrival_time.values.par_chunks_mut(chunk))
            .zip(self.max_velocity.values.par_chunks_mut(chunk))
            .enumerate()
            .for_each(|(b, (((sums, max_depth), arrival), max_speed))| {
                let first_row = b * band_rows;
                let cells = sums.len() / 4;
                let band_end = first_row + cells / ncols;
                let mut sums = CellSums::split(sums, cells);
                let (mut k_lo, mut k_hi, mut c_lo, mut c_hi) = (usize::MAX, 0, usize::MAX, 0);
                for &j in &listed_ref[start_ref[b] as usize..start_ref[b + 1] as usize] {
                    let j = j as usize;
                    let (x, y, h) = (sim.x[j], sim.y[j], sim.smoothing_length[j]);
                    let r_max = 2.0 * h;
                    let Some((r0, r1)) = rows_of(y, r_max) else {
                        continue;
                    };
                    let Some((c0, c1)) = centres_within(x, r_max, gx0, cs, ncols) else {
                        continue;
                    };
                    let (r0, r1) = (r0.max(first_row), r1.min(band_end - 1));
                    if r0 > r1 {
                        continue;
                    }
                    (k_lo, k_hi, c_lo, c_hi) =
                        (k_lo.min(r0), k_hi.max(r1), c_lo.min(c0), c_hi.max(c1));
                    let mass = sim.mass[j];
                    let volume = mass / sim.density[j];
                    let (vx, vy) = sim.velocity_of(j);
                    // W(r, h) = W(r / h, 1) / h^D: no division per cell.
                    let inv_h = 1.0 / h;
                    let inv_hd = inv_h * inv_h;
                    let kernel = RowKernel {
                        x_first: 0.0,
                        cs,
                        dy2: 0.0,
                        inv_h,
                        mass_w: mass * sigma * inv_hd,
                        volume_w: volume * sigma * inv_hd,
                        velocity: (vx, vy),
                    };
                    // A point a wall may hide from some of its cells (see
                    // `Simulation::reaches`): every ghost, and water with a wall thinner than
                    // its support within reach. Its rows are masked cell by cell.
                    let masked = can_hide
                        && (ghosts.contains(&j)
                            || (r_max > thinnest && !sim.walls.far_from_walls(x, y, r_max)));
                    for k in r0..=r1 {
                        let dy = gy0 + ((nrows - 1 - k) as f64 + 0.5) * cs - y;
                        // A narrow support takes its box's whole row (the cells beyond the
                        // chord add an exact zero, and cost less than finding the chord), a
                        // wide one (thin water) only the chord's columns.
                        let (a, b) = if c1 - c0 < WHOLE_ROWS_UP_TO {
                            (c0, c1)
                        } else {
                            let half = (r_max * r_max - dy * dy).max(0.0).sqrt();
                            let Some((a, b)) = centres_within(x, half, gx0, cs, ncols) else {
                                continue;
                            };
                            (a.max(c0), b.min(c1))
                        };
                        if a > b {
                            continue;
                        }
                        let (first, len) = ((k - first_row) * ncols + a, b + 1 - a);
                        let x_first = gx0 + (a as f64 + 0.5) * cs - x;
                        let row = sums.part(first..first + len);
                        let kernel = RowKernel {
                            x_first,
                            dy2: dy * dy,
                            ..kernel
                        };
                        if masked {
                            row.add_row_where::<SHAPE>(kernel, |c| {
                                sim.reading_share(j, x + x_first + c as f64 * cs, y + dy, true)
                            });
                        } else {
                            row.add_row::<SHAPE>(kernel);
                        }
                    }
                }
                if k_lo > k_hi {
                    return;
                }
                for k in k_lo..=k_hi {
                    let cells = (k - first_row) * ncols + c_lo..(k - first_row) * ncols + c_hi + 1;
                    let maxima = Maxima {
                        depth: &mut max_depth[cells.clone()],
                        arrival: &mut arrival[cells.clone()],
                        speed: &mut max_speed[cells.clone()],
                    };
                    sums.part(cells).fold_into(maxima, dpd, wet_depth, t);
                }
            });
        self.band_start = start;
        self.band_points = listed;
    }

    /// [`Self::update`] along a channel: one row of cells, every point scattered in order and
    /// no bands (the same sums in the same order as the 2D path would make, so the same bits),
    /// which in 1D, with a handful of neighbours per particle, was a fifth of a step.
    fn update_1d<const SHAPE: u8>(&mut self, sim: &Simulation) {
        let g = &self.max_depth;
        let (ncols, cs, gx0) = (g.ncols, g.cell_size, g.x0);
        let sigma = sim.kernel().w(0.0, 1.0);
        let mut sums = CellSums::split(&mut self.sums[..4 * ncols], ncols);
        let (mut c_lo, mut c_hi) = (usize::MAX, 0);
        for j in 0..sim.x.len() {
            let (x, h) = (sim.x[j], sim.smoothing_length[j]);
            let Some((a, b)) = centres_within(x, 2.0 * h, gx0, cs, ncols) else {
                continue;
            };
            (c_lo, c_hi) = (c_lo.min(a), c_hi.max(b));
            let mass = sim.mass[j];
            let volume = mass / sim.density[j];
            let inv_h = 1.0 / h;
            let (mass_w, volume_w) = (mass * sigma * inv_h, volume * sigma * inv_h);
            let x_first = gx0 + (a as f64 + 0.5) * cs - x;
            sums.part(a..b + 1).add_row::<SHAPE>(RowKernel {
                x_first,
                cs,
                dy2: 0.0,
                inv_h,
                mass_w,
                volume_w,
                velocity: sim.velocity_of(j),
            });
        }
        if c_lo > c_hi {
            return;
        }
        let cells = c_lo..c_hi + 1;
        let maxima = Maxima {
            depth: &mut self.max_depth.values[cells.clone()],
            arrival: &mut self.arrival_time.values[cells.clone()],
            speed: &mut self.max_velocity.values[cells.clone()],
        };
        sums.part(cells).fold_into(
            maxima,
            sim.params.density_per_depth,
            self.wet_depth_m,
            sim.t,
        );
    }
}

/// One point's kernel along a row of cells: the first cell's centre `x_first` from the point
/// along x, the cells `cs` apart, all `dy2` (squared) across; the point's 1 / h, its mass and
/// volume times σ / h^D, and its velocity.
#[derive(Debug, Clone, Copy)]
struct RowKernel {
    x_first: f64,
    cs: f64,
    dy2: f64,
    inv_h: f64,
    mass_w: f64,
    volume_w: f64,
    velocity: (f64, f64),
}

/// A run of consecutive cells' kernel sums: Σ m W, Σ V W, Σ V W vx, Σ V W vy.
struct CellSums<'a> {
    mass: &'a mut [f64],
    volume: &'a mut [f64],
    volume_vx: &'a mut [f64],
    volume_vy: &'a mut [f64],
}

/// The same cells' maximum depth, arrival time and maximum speed.
struct Maxima<'a> {
    depth: &'a mut [f64],
    arrival: &'a mut [f64],
    speed: &'a mut [f64],
}

impl<'a> CellSums<'a> {
    /// The four sums of `cells` cells laid one after the other in `sums`.
    fn split(sums: &'a mut [f64], cells: usize) -> Self {
        let (mass, rest) = sums.split_at_mut(cells);
        let (volume, rest) = rest.split_at_mut(cells);
        let (volume_vx, volume_vy) = rest.split_at_mut(cells);
        CellSums {
            mass,
            volume,
            volume_vx,
            volume_vy,
        }
    }

    /// The same sums over a run of these cells.
    fn part(&mut self, cells: std::ops::Range<usize>) -> CellSums<'_> {
        CellSums {
            mass: &mut self.mass[cells.clone()],
            volume: &mut self.volume[cells.clone()],
            volume_vx: &mut self.volume_vx[cells.clone()],
            volume_vy: &mut self.volume_vy[cells],
        }
    }

    /// Add one point's kernel to these cells (see [`RowKernel`]), the kernel's shape `SHAPE` (a
    /// [`crate::kernel`] code) fixed at compile time: the loop over the cells reads no shape
    /// (the cubic spline's is the loop it always was).
    #[inline(always)]
    fn add_row<const SHAPE: u8>(self, kernel: RowKernel) {
        self.add_row_where::<SHAPE>(kernel, |_| 1.0);
    }

    /// As [`Self::add_row`], each cell (by index in the row) taking the share `share` of the
    /// kernel (what a point reaches past the walls, see `Simulation::reading_share`); with a
    /// share that is always 1, the same loop.
    #[inline(always)]
    fn add_row_where<const SHAPE: u8>(self, kernel: RowKernel, share: impl Fn(usize) -> f64) {
        let RowKernel {
            x_first,
            cs,
            dy2,
            inv_h,
            mass_w,
            volume_w,
            velocity: (vx, vy),
        } = kernel;
        let len = self.mass.len();
        let (m, v) = (self.mass, &mut self.volume[..len]);
        let (mx, my) = (&mut self.volume_vx[..len], &mut self.volume_vy[..len]);
        // W(q, 1) = σ f(q), f the kernel's branch-free unit shape. Indexed, over slices of
        // one length, with an i32 column (a usize converts to f64 in several instructions), so
        // that it can vectorize.
        for c in 0..len {
            let dx = x_first + (c as i32) as f64 * cs;
            let q = (dx * dx + dy2).sqrt() * inv_h;
            // Zero beyond the support (q >= 2): the chord's end cells may be.
            let s = share(c);
            let f = if s > 0.0 {
                unit_w_of::<SHAPE>(q) * s
            } else {
                0.0
            };
            let vw = volume_w * f;
            m[c] += mass_w * f;
            v[c] += vw;
            mx[c] += vw * vx;
            my[c] += vw * vy;
        }
    }

    /// Fold this step's sums into the maxima and zero them for the next step. A cell whose
    /// maximum depth is NaN lies outside the domain.
    #[inline(always)]
    fn fold_into(self, maxima: Maxima<'_>, density_per_depth: f64, wet_depth: f64, t: f64) {
        let len = self.mass.len();
        let (depth, arrival, speed) = (
            &mut maxima.depth[..len],
            &mut maxima.arrival[..len],
            &mut maxima.speed[..len],
        );
        for i in 0..len {
            let (mw, vw) = (self.mass[i], self.volume[i]);
            let (vwx, vwy) = (self.volume_vx[i], self.volume_vy[i]);
            (
                self.mass[i],
                self.volume[i],
                self.volume_vx[i],
                self.volume_vy[i],
            ) = (0.0, 0.0, 0.0, 0.0);
            if vw <= 0.0 || depth[i].is_nan() {
                continue;
            }
            let d = mw / density_per_depth;
            if d > depth[i] {
                depth[i] = d;
            }
            if d > wet_depth {
                if arrival[i].is_nan() {
                    arrival[i] = t;
                }
                let s = crate::sim::norm(vwx, vwy) / vw;
                if speed[i].is_nan() || s > speed[i] {
                    speed[i] = s;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use floodsph_scenario::{parse, prepare, FileAccess};

    /// Depth and Shepard velocity at a point, summed over every point it sees (no search, no
    /// shortcut past the walls).
    fn brute_force(sim: &Simulation, x: f64, y: f64) -> Option<(f64, f64, f64)> {
        let kernel = sim.kernel();
        let mut sums = PointSums::default();
        for j in 0..sim.x.len() {
            let h = sim.smoothing_length[j];
            let r = crate::sim::norm(x - sim.x[j], y - sim.y[j]);
            if r < 2.0 * h {
                let share = sim.reading_share(j, x, y, true);
                if share > 0.0 {
                    sums.add(sim, j, kernel.w(r, h) * share);
                }
            }
        }
        sums.reading(sim, 1.0)
    }

    /// A scenario's simulation at t = 0, with a pool of `threads` to step it in.
    fn simulation_of(json: &str, threads: usize) -> (Prepared, rayon::ThreadPool, Simulation) {
        let prepared = prepare(&parse(json).unwrap(), FileAccess::Denied).unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let sim = Simulation::from_scenario(&prepared, &pool).unwrap();
        (prepared, pool, sim)
    }

    /// The grids kept by scattering equal those of a brute-force kernel sum at every cell
    /// centre, step by step (to rounding: the sums run in another order).
    fn scatter_matches_gather(json: &str, steps: usize) {
        let (prepared, pool, mut sim) = simulation_of(json, 2);
        let mut grids = ExtentGrids::new(&prepared, &sim);
        let mut reference = extent_grid(&prepared, &sim);
        let mut missed_by_search = 0.0f64;
        let wet = prepared.scenario.output.wet_depth_m();
        let g = reference.clone();
        let mut arrival = vec![f64::NAN; g.values.len()];
        let mut speed = vec![f64::NAN; g.values.len()];
        let (mut wet_cells, mut compared) = (0, 0);
        for step in 0..=steps {
            if step > 0 {
                let dt = pool.install(|| sim.stable_dt());
                pool.install(|| sim.step(dt));
            }
            pool.install(|| grids.update(&sim));
            for row in 0..g.nrows {
                for col in 0..g.ncols {
                    let i = (g.nrows - 1 - row) * g.ncols + col;
                    if g.values[i].is_nan() {
                        continue;
                    }
                    let x = g.x0 + (col as f64 + 0.5) * g.cell_size;
                    let y = if sim.params.dim == 1 {
                        0.0
                    } else {
                        g.y0 + (row as f64 + 0.5) * g.cell_size
                    };
                    let searched = interpolate(&sim, x, y).map_or(0.0, |p| p.0);
                    if let Some((d, vx, vy)) = brute_force(&sim, x, y) {
                        missed_by_search = missed_by_search.max(d - searched);
                        if d > reference.values[i] {
                            reference.values[i] = d;
                        }
                        if d > wet {
                            if arrival[i].is_nan() {
                                arrival[i] = sim.t;
                            }
                            let v = crate::sim::norm(vx, vy);
                            if speed[i].is_nan() || v > speed[i] {
                                speed[i] = v;
                            }
                        }
                    }
                }
            }
            let close = |a: f64, b: f64| {
                (a.is_nan() && b.is_nan()) || (a - b).abs() <= 1e-9 * (1.0 + b.abs())
            };
            for i in 0..g.values.len() {
                let (a, b) = (grids.max_depth.values[i], reference.values[i]);
                assert!(close(a, b), "step {step} cell {i}: max depth {a} vs {b}");
                // A depth within rounding of the threshold may fall either side of it.
                let (a, b) = (grids.arrival_time.values[i], arrival[i]);
                let borderline = (reference.values[i] - wet).abs() < 1e-9;
                assert!(
                    close(a, b) || borderline,
                    "step {step} cell {i}: arrival {a} vs {b}"
                );
                let (a, b) = (grids.max_velocity.values[i], speed[i]);
                assert!(
                    close(a, b) || borderline,
                    "step {step} cell {i}: speed {a} vs {b}"
                );
                compared += 1;
                wet_cells += (!b.is_nan()) as usize;
            }
        }
        assert!(wet_cells > compared / 10, "{wet_cells} of {compared}");
        eprintln!(
            "depth missed by the neighbour search's candidates: at most {missed_by_search:e} m"
        );
    }

    /// The lattice sum through two points: the cubic spline's at h = 1.2 spacings (1.0018 at a
    /// particle, 0.9992 midway), 1 where there is no lattice, and no endless sum where the two
    /// points nearly coincide.
    #[test]
    fn lattice_sides_sum_the_kernel_over_their_lattice() {
        let kernel = crate::kernel::Kernel::cubic_spline(1);
        let sides = |a: f64, b: f64, h: f64| LatticeSides {
            left: (a, h),
            right: (b, h),
        };
        let at_particle = sides(0.0, 1.0, 1.2).quadrature(0.0, &kernel);
        let midway = sides(0.0, 1.0, 1.2).quadrature(0.5, &kernel);
        assert!((at_particle - 1.0018004).abs() < 1e-7, "{at_particle}");
        assert!((midway - 0.9992284).abs() < 1e-7, "{midway}");
        assert_eq!(LatticeSides::NONE.quadrature(0.5, &kernel), 1.0);
        assert_eq!(sides(0.0, 3.0, 1.2).quadrature(1.0, &kernel), 1.0);
        assert_eq!(sides(0.0, 1e-12, 1.2).quadrature(0.0, &kernel), 1.0);
    }

    /// A 1D gauge in water of uniform depth reads that depth wherever it stands between the
    /// particles; the plain kernel sum there swings by a quarter of a percent.
    #[test]
    fn a_1d_gauge_reads_uniform_water_exactly_between_particles() {
        let json = r#"{"version": 1, "dimensions": 1, "duration_s": 1.0,
            "terrain": {"plane": {"extent": [0, 20], "z0": 0.0}}, "manning": 0.0,
            "initial_water": [{"box": [0, 20], "depth": 0.8}],
            "numerics": {"particle_spacing_m": 0.1}}"#;
        let (_, pool, mut sim) = simulation_of(json, 1);
        for _ in 0..20 {
            let dt = pool.install(|| sim.stable_dt());
            pool.install(|| sim.step(dt));
        }
        let (mut worst, mut plain_low, mut plain_high) = (0.0f64, f64::INFINITY, 0.0f64);
        for k in 0..=40 {
            let x = 10.0 + 0.0025 * k as f64;
            let (depth, _, _) = interpolate(&sim, x, 0.0).unwrap();
            worst = worst.max((depth - 0.8).abs());
            let (plain, _, _) = brute_force(&sim, x, 0.0).unwrap();
            plain_low = plain_low.min(plain);
            plain_high = plain_high.max(plain);
        }
        assert!(worst < 1e-9, "gauge off by {worst:e} m");
        assert!(
            plain_high - plain_low > 1e-3,
            "the plain sums swing {:e} m",
            plain_high - plain_low
        );
    }

    #[test]
    fn scatter_equals_gather_2d_grid_with_nodata_and_dry_land() {
        // A basin with NODATA walls and an island, a dam break onto dry land: ghosts at the
        // walls, cells under partial supports, cells wetted late.
        let (ncols, nrows, cs) = (24usize, 14usize, 0.5);
        let mut z = Vec::new();
        for row in (0..nrows).rev() {
            for col in 0..ncols {
                let edge = row == 0 || row == nrows - 1 || col == 0 || col == ncols - 1;
                let island = (12..14).contains(&col) && (6..8).contains(&row);
                if edge || island {
                    z.push("null".to_string());
                } else {
                    z.push(format!("{}", 0.01 * col as f64));
                }
            }
        }
        let json = format!(
            r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
            "terrain": {{ "grid": {{ "x0": 0, "y0": 0, "cell_size": {cs}, "ncols": {ncols},
                          "nrows": {nrows}, "z": [{}] }} }},
            "manning": 0.02,
            "initial_water": [ {{ "box": [0, 0, 4, 7], "level": 0.5 }} ],
            "output": {{ "wet_depth_m": 0.05 }},
            "numerics": {{ "particle_spacing_m": 0.2 }} }}"#,
            z.join(",")
        );
        scatter_matches_gather(&json, 60);
    }

    #[test]
    fn scatter_equals_gather_on_a_finer_extent_grid_and_in_1d() {
        scatter_matches_gather(&plane_on_a_finer_grid(""), 40);
        scatter_matches_gather(&channel_1d(""), 80);
    }

    /// The grids sum the run's own kernel: with the Wendland C2 kernel they once summed the
    /// cubic spline's shape at Wendland's normalisation: uniform water read 22.5 % deep in 2D
    /// and 6.25 % shallow in 1D.
    #[test]
    fn scatter_equals_gather_with_the_wendland_kernel() {
        let wendland =
            |ratio: f64| format!(r#", "kernel": "wendland_c2", "smoothing_ratio": {ratio}"#);
        scatter_matches_gather(&plane_on_a_finer_grid(&wendland(2.4)), 30);
        scatter_matches_gather(&channel_1d(&wendland(2.0)), 60);
    }

    /// A 2D dam break on a plane, its extent grid finer than the particles; `numerics` extra
    /// fields (each after a comma).
    fn plane_on_a_finer_grid(numerics: &str) -> String {
        format!(
            r#"{{ "version": 1, "dimensions": 2, "duration_s": 1,
            "terrain": {{ "plane": {{ "extent": [0, 0, 6, 3], "z0": 0 }} }}, "manning": 0,
            "initial_water": [ {{ "box": [0, 0, 2, 3], "depth": 0.4 }} ],
            "output": {{ "extent_cell_size_m": 0.07 }},
            "numerics": {{ "particle_spacing_m": 0.15{numerics} }} }}"#
        )
    }

    /// A 1D dam break (see [`plane_on_a_finer_grid`]).
    fn channel_1d(numerics: &str) -> String {
        format!(
            r#"{{ "version": 1, "dimensions": 1, "duration_s": 1,
            "terrain": {{ "plane": {{ "extent": [0, 10], "z0": 0 }} }}, "manning": 0,
            "initial_water": [ {{ "box": [0, 4], "depth": 1 }} ],
            "numerics": {{ "particle_spacing_m": 0.05{numerics} }} }}"#
        )
    }
}
