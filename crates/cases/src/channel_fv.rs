//! A reference for the flood-wave cases (CASES.md B): the 1D shallow-water equations of a wide
//! rectangular channel on a constant slope with Manning friction (the 2D SPH channel's walls are
//! frictionless, so its friction is that of a wide channel, R = d), solved by a second-order
//! finite-volume scheme fine enough to stand for the exact solution: depth and velocity
//! reconstructed with the minmod limiter, HLL fluxes, Heun's two-stage step with friction as a
//! source in both stages (the same minimum friction depth as the solver's). Explicit friction is
//! stable here (no thin water: the product of step and friction rate stays below 1e-2) and,
//! unlike an implicit factor applied after each stage, keeps uniform flow exactly uniform.
//!
//! Why a reference: the paper expects the kinematic wave to "translate almost unchanged", but
//! that is the kinematic-wave model's answer. The translation case runs at Froude numbers 1.5
//! to 1.8, where uniform flow with Manning friction is unstable (roll waves, above 3/2), and
//! the full equations grow the peak behind the steepened front. What a run of the shallow-water
//! equations must match is their own solution, computed here.
//!
//! Boundaries: upstream the hydrograph, with depth and velocity both imposed (normal depth) where
//! that inflow is supercritical, and the discharge alone (depth from the first cell) where it is
//! subcritical; downstream a transmissive (zero-gradient) edge, as the scenarios' `free` edge.

use crate::waves::Hydrograph;
use crate::{Channel, Section, GRAVITY};

/// A wide rectangular channel on a constant slope.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WaveChannel {
    pub length_m: f64,
    pub width_m: f64,
    pub slope: f64,
    pub manning: f64,
    /// Depth below which friction uses this depth (the scenarios' `min_friction_depth_m`).
    pub min_friction_depth_m: f64,
}

impl WaveChannel {
    /// Normal depth of a discharge per unit width q (m²/s), wide channel (R = d).
    pub fn normal_depth(&self, q: f64) -> f64 {
        let channel = Channel {
            slope: self.slope,
            manning: self.manning,
            q,
            section: Section::Wide,
        };
        channel
            .normal_depth()
            .expect("a wave channel slopes down and has friction")
    }
}

/// Discharge series (t, Q in m³/s) at `stations_m`, sampled every `interval_s` from 0 to
/// `duration_s`, starting from uniform flow at the hydrograph's base.
pub fn discharge_series(
    channel: &WaveChannel,
    hydrograph: &Hydrograph,
    duration_s: f64,
    cell_m: f64,
    stations_m: &[f64],
    interval_s: f64,
) -> Vec<Vec<(f64, f64)>> {
    let g = GRAVITY;
    let cells = (channel.length_m / cell_m).round() as usize;
    let dx = channel.length_m / cells as f64;
    let q_of = |t: f64| hydrograph.discharge_at(t) / channel.width_m;
    let q0 = q_of(0.0);
    let mut state = State {
        depth: vec![channel.normal_depth(q0); cells],
        discharge: vec![q0; cells],
    };
    let station_cells: Vec<usize> = stations_m
        .iter()
        .map(|&x| ((x / dx) as usize).min(cells - 1))
        .collect();
    let mut out = vec![Vec::new(); stations_m.len()];
    let record = |state: &State, t: f64, out: &mut Vec<Vec<(f64, f64)>>| {
        for (series, &c) in out.iter_mut().zip(&station_cells) {
            series.push((t, state.discharge[c] * channel.width_m));
        }
    };
    let mut scratch = Scratch::new(cells);
    // Heun's first stage, kept between steps (no allocation per step).
    let mut stage = State {
        depth: vec![0.0; cells],
        discharge: vec![0.0; cells],
    };
    let (mut t, mut next_output) = (0.0, 0.0);
    while t < duration_s {
        if t >= next_output - 1e-9 {
            record(&state, t, &mut out);
            next_output += interval_s;
        }
        let fastest = state
            .depth
            .iter()
            .zip(&state.discharge)
            .map(|(&d, &q)| (q / d).abs() + (g * d).sqrt())
            .fold(0.0, f64::max);
        let dt = (0.45 * dx / fastest)
            .min(next_output - t)
            .min(duration_s - t);
        // Heun: u1 = u + dt L(u); u = (u + u1 + dt L(u1)) / 2.
        rates(channel, &state, q_of(t), dx, &mut scratch);
        for i in 0..cells {
            stage.depth[i] = state.depth[i] + dt * scratch.d_rate[i];
            stage.discharge[i] = state.discharge[i] + dt * scratch.q_rate[i];
        }
        rates(channel, &stage, q_of(t + dt), dx, &mut scratch);
        for i in 0..cells {
            state.depth[i] = 0.5 * (state.depth[i] + stage.depth[i] + dt * scratch.d_rate[i]);
            state.discharge[i] =
                0.5 * (state.discharge[i] + stage.discharge[i] + dt * scratch.q_rate[i]);
        }
        t += dt;
    }
    if t >= next_output - 1e-9 {
        record(&state, t, &mut out);
    }
    out
}

struct State {
    depth: Vec<f64>,
    discharge: Vec<f64>,
}

struct Scratch {
    d_rate: Vec<f64>,
    q_rate: Vec<f64>,
    flux_d: Vec<f64>,
    flux_q: Vec<f64>,
}

impl Scratch {
    fn new(cells: usize) -> Scratch {
        Scratch {
            d_rate: vec![0.0; cells],
            q_rate: vec![0.0; cells],
            flux_d: vec![0.0; cells + 1],
            flux_q: vec![0.0; cells + 1],
        }
    }
}

fn minmod(a: f64, b: f64) -> f64 {
    if a * b <= 0.0 {
        0.0
    } else if a.abs() < b.abs() {
        a
    } else {
        b
    }
}

/// HLL flux of (d, q) between a left and a right state (d, u).
fn hll(left: (f64, f64), right: (f64, f64)) -> (f64, f64) {
    let g = GRAVITY;
    let ((dl, ul), (dr, ur)) = (left, right);
    let (cl, cr) = ((g * dl).sqrt(), (g * dr).sqrt());
    let (sl, sr) = ((ul - cl).min(ur - cr), (ul + cl).max(ur + cr));
    let f = |d: f64, u: f64| (d * u, d * u * u + 0.5 * g * d * d);
    let (fl, fr) = (f(dl, ul), f(dr, ur));
    if sl >= 0.0 {
        fl
    } else if sr <= 0.0 {
        fr
    } else {
        let w = 1.0 / (sr - sl);
        (
            (sr * fl.0 - sl * fr.0 + sl * sr * (dr - dl)) * w,
            (sr * fl.1 - sl * fr.1 + sl * sr * (dr * ur - dl * ul)) * w,
        )
    }
}

/// d(depth)/dt and d(discharge)/dt of every cell: fluxes, the bed slope's gravity and friction,
/// −g d n² u|u| / R^{4/3} with R = max(d, minimum friction depth).
fn rates(channel: &WaveChannel, s: &State, inflow_q: f64, dx: f64, out: &mut Scratch) {
    let g = GRAVITY;
    let n = s.depth.len();
    // Cells with two ghosts on each side: upstream the inflow, downstream zero gradient.
    let inflow_depth = {
        let dn = channel.normal_depth(inflow_q);
        let supercritical = inflow_q / dn > (g * dn).sqrt();
        if supercritical {
            dn
        } else {
            s.depth[0]
        }
    };
    let cell = |k: isize| -> (f64, f64) {
        if k < 0 {
            (inflow_depth, inflow_q / inflow_depth)
        } else {
            let i = (k as usize).min(n - 1);
            (s.depth[i], s.discharge[i] / s.depth[i])
        }
    };
    let slope_at = |k: isize| -> (f64, f64) {
        let (a, b, c) = (cell(k - 1), cell(k), cell(k + 1));
        (minmod(b.0 - a.0, c.0 - b.0), minmod(b.1 - a.1, c.1 - b.1))
    };
    for face in 0..=n {
        let (l, r) = (face as isize - 1, face as isize);
        let (cl, sl) = (cell(l), slope_at(l));
        let (cr, sr) = (cell(r), slope_at(r));
        let left = (cl.0 + 0.5 * sl.0, cl.1 + 0.5 * sl.1);
        let right = (cr.0 - 0.5 * sr.0, cr.1 - 0.5 * sr.1);
        let (fd, fq) = hll(left, right);
        out.flux_d[face] = fd;
        out.flux_q[face] = fq;
    }
    let n2 = channel.manning * channel.manning;
    for i in 0..n {
        let (d, q) = (s.depth[i], s.discharge[i]);
        let u = q / d;
        let r = d.max(channel.min_friction_depth_m);
        let friction = g * d * n2 * u * u.abs() / r.powf(4.0 / 3.0);
        out.d_rate[i] = -(out.flux_d[i + 1] - out.flux_d[i]) / dx;
        out.q_rate[i] =
            -(out.flux_q[i + 1] - out.flux_q[i]) / dx + g * d * channel.slope - friction;
    }
}
