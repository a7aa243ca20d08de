//! Observers: point gauges, the maximum-depth grid, sampled from the particles by kernel sums.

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

/// One sample per gauge, in the scenario's order.
pub(crate) fn sample_gauges(sim: &Simulation, gauges: &[Gauge], t: f64) -> Vec<GaugeSample> {
    let one_d = sim.params.dim == 1;
    gauges
        .iter()
        .map(|g| {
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
