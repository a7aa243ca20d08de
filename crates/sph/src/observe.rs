//! Observers: point and line gauges, the maximum-depth grid, sampled from the particles by
//! kernel sums.

use crate::sim::Simulation;
use floodsph_results::{GaugeKind, GaugeSample};
use floodsph_scenario::{Bed, Gauge, Grid, Prepared};
use rayon::prelude::*;

/// Depth (kernel sum over fluid and ghost particles, each with its own h) and Shepard-normalised
/// velocity at a point. `None` where no particle's support covers the point (dry).
pub(crate) fn interpolate(sim: &Simulation, x: f64, y: f64) -> Option<(f64, f64, f64)> {
    let kernel = sim.kernel();
    let (mut depth_mass, mut shepard, mut mom_x, mut mom_y) = (0.0, 0.0, 0.0, 0.0);
    sim.cells.for_each_candidate(x, y, 0.0, |j| {
        let h = sim.smoothing_length[j];
        let r = crate::sim::norm(x - sim.x[j], y - sim.y[j]);
        if r < 2.0 * h {
            let w = kernel.w(r, h);
            let volume = sim.mass[j] / sim.density[j];
            let (vx, vy) = sim.velocity_of(j);
            depth_mass += sim.mass[j] * w;
            shepard += volume * w;
            mom_x += volume * w * vx;
            mom_y += volume * w * vy;
        }
    });
    (shepard > 0.0).then(|| {
        (
            depth_mass / sim.params.density_per_depth,
            mom_x / shepard,
            mom_y / shepard,
        )
    })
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
    let kernel = sim.kernel();
    let (mut depth_mass, mut qx, mut qy) = (0.0, 0.0, 0.0);
    sim.cells.for_each_candidate(x, y, 0.0, |j| {
        let h = sim.smoothing_length[j];
        let r = crate::sim::norm(x - sim.x[j], y - sim.y[j]);
        if r < 2.0 * h {
            let mw = sim.mass[j] * kernel.w(r, h);
            let (vx, vy) = sim.velocity_of(j);
            depth_mass += mw;
            qx += mw * vx;
            qy += mw * vy;
        }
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

/// Raise each cell's maximum depth to the depth at its centre now. Only cells within reach of
/// some particle are evaluated.
pub(crate) fn update_max_depth(sim: &Simulation, grid: &mut Grid) {
    let n = sim.particles();
    if n == 0 {
        return;
    }
    let one_d = sim.params.dim == 1;
    let reach = (0..n)
        .map(|i| 2.0 * sim.smoothing_length[i])
        .fold(0.0, f64::max);
    let (mut x0, mut y0, mut x1, mut y1) = (
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    );
    for i in 0..n {
        x0 = x0.min(sim.x[i]);
        x1 = x1.max(sim.x[i]);
        y0 = y0.min(sim.y[i]);
        y1 = y1.max(sim.y[i]);
    }
    let cs = grid.cell_size;
    let col_range = |a: f64, b: f64, n: usize| {
        let lo = (((a - reach) / cs).floor().max(0.0) as usize).min(n);
        let hi = (((b + reach) / cs).ceil().max(0.0) as usize).min(n);
        lo..hi
    };
    let cols = col_range(x0 - grid.x0, x1 - grid.x0, grid.ncols);
    let rows = if one_d {
        0..1
    } else {
        col_range(y0 - grid.y0, y1 - grid.y0, grid.nrows)
    };
    let (ncols, nrows, gx0, gy0) = (grid.ncols, grid.nrows, grid.x0, grid.y0);
    grid.values
        .par_chunks_mut(ncols)
        .enumerate()
        .for_each(|(k, line)| {
            let row = nrows - 1 - k;
            if !rows.contains(&row) {
                return;
            }
            let y = if one_d {
                0.0
            } else {
                gy0 + (row as f64 + 0.5) * cs
            };
            for col in cols.clone() {
                let cell = &mut line[col];
                if cell.is_nan() {
                    continue;
                }
                let x = gx0 + (col as f64 + 0.5) * cs;
                if let Some((depth, _, _)) = interpolate(sim, x, y) {
                    if depth > *cell {
                        *cell = depth;
                    }
                }
            }
        });
}
