//! Open boundaries: `inflow`, `outflow`, `level` and `free` segments of the domain's edge.
//!
//! Every open boundary books the volume it passes, so the volume balance closes to round-off:
//! - **inflow**: the volume owed to the domain, ∫Q dt, is carried in an accumulator from step to
//!   step; whenever it holds a row's worth (inflow depth x spacing x segment length) a row of
//!   particles is emitted just inside the segment, moving inward at Q / (depth x length). What is
//!   left when the hydrograph falls to zero (or the run ends) goes in as one last, thinner row,
//!   so the volume that entered is ∫Q dt whatever the hydrograph's steepness or the spacing.
//!   Without a user velocity the depth is Manning's normal depth at the local bed slope (the
//!   critical depth where the bed is flat or rises, or frictionless).
//! - **outflow**: a wall drained by a sink: ∫Q dt is owed out, and the particles nearest the
//!   segment are removed while the debt covers at least half of each.
//! - **free**: ghosts continue the flow across the segment (zero gradient); a particle that
//!   crosses leaves.
//! - **level**: as free, with the ghosts' depth set by the stage; where the stage stands above the
//!   water inside, water enters at the discharge the characteristic relation gives
//!   (u_B = u_I + 2(√(g d_B) − √(g d_I)); onto a dry bed the dam-break state at the gate,
//!   d = 4/9 d_B, u = 2/3 √(g d_B)), emitted as for an inflow.

use crate::sim::{Seed, Simulation, GRAVITY, SEARCH_MARGIN, WATER_DENSITY};
use crate::walls::{Domain, EdgeRule, OpenEdge};
use floodsph_scenario::{series_at, series_integral, Boundary, Prepared, Series, ValueOrSeries};

/// At most this many rows are emitted at one boundary in one step (the step is limited so that
/// one suffices; this only guards a hydrograph that jumps).
const MAX_ROWS_PER_STEP: usize = 8;
/// A level boundary switches between filling and draining when the stage and the depth inside
/// differ by this fraction.
const LEVEL_HYSTERESIS: f64 = 0.02;
/// Per step, the strip spacing moves this fraction of the way to the measured one.
const STRIP_RELAXATION: f64 = 0.05;

#[derive(Debug, Clone)]
enum Kind {
    Inflow {
        discharge: Series,
        velocity: Option<ValueOrSeries>,
        /// Rows are never thinner than this (a quarter of the inflow depth at peak discharge),
        /// so a rising or falling hydrograph does not emit a cloud of very light particles.
        min_row_depth: f64,
    },
    Outflow {
        discharge: Series,
    },
    Level {
        level: Series,
    },
    Free,
}

/// One open boundary and its books.
#[derive(Debug, Clone)]
pub(crate) struct OpenBoundary {
    kind: Kind,
    a: [f64; 2],
    b: [f64; 2],
    /// Unit normal into the domain.
    inward: [f64; 2],
    /// The segment's length (1D: the channel width, so that Q / length is per unit width).
    width: f64,
    /// Where the particles of an emitted row go, on the segment (those inside the domain).
    row: Vec<[f64; 2]>,
    /// Mean bed elevation under the row.
    bed_z: f64,
    /// Downhill slope of the bed into the domain.
    bed_slope: f64,
    manning: f64,
    /// Volume owed: into the domain (inflow, level) or out of it (outflow).
    pending_m3: f64,
    /// Particle spacing in the strip along the edge (see `ghost_shifts`).
    strip_spacing: f64,
    /// A level boundary whose stage stands above the water inside: water enters from a
    /// reservoir at rest. Otherwise the water inside continues across the edge (as for a free
    /// boundary, at the stage's depth) and leaves.
    filling: bool,
    pub(crate) inflow_m3: f64,
    pub(crate) outflow_m3: f64,
}

/// All open boundaries of a run, in the scenario's order.
#[derive(Debug, Clone, Default)]
pub(crate) struct OpenBoundaries {
    pub(crate) list: Vec<OpenBoundary>,
    spacing: f64,
    dim: u8,
    /// Water that left through a free or (draining) level edge, carried on beyond it.
    pub(crate) outfall: Outfall,
}

/// Particles that left through a free or draining level edge. They carry on beyond it at the
/// velocity they left with, their depth frozen, until they are a kernel's reach outside: they
/// complete the kernels of the water inside as the continuing flow would, with no seam and no
/// mirror image closing in on its source. Their volume was booked as outflow when they left.
#[derive(Debug, Clone, Default)]
pub(crate) struct Outfall {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub mass: Vec<f64>,
    pub density: Vec<f64>,
    pub smoothing_length: Vec<f64>,
    pub pressure: Vec<f64>,
    pub bed_z: Vec<f64>,
    /// The bed's slope where each left: the bed under it continues with that slope.
    pub bed_slope: Vec<[f64; 2]>,
    pub boundary: Vec<u16>,
}

impl OpenBoundaries {
    /// Start every free edge's outfall as the strip of water next to it, copied outward by a
    /// whole number of spacings: otherwise the edge starts as a cliff and sends a drawdown
    /// wave upstream.
    pub(crate) fn seed_outfalls(
        &mut self,
        sim_x: &[f64],
        sim_y: &[f64],
        state: &OutfallSource<'_>,
        support_spacings: f64,
    ) {
        let reach = support_spacings.ceil() * self.spacing;
        for (k, o) in self.list.iter().enumerate() {
            if !matches!(o.kind, Kind::Free) {
                continue;
            }
            for i in 0..sim_x.len() {
                let (d, f) = o.project(sim_x[i], sim_y[i]);
                if d >= 0.0 && d < reach && OpenBoundary::alongside(f) {
                    let (x, y) = (
                        sim_x[i] - reach * o.inward[0],
                        sim_y[i] - reach * o.inward[1],
                    );
                    let slope = state.bed_slope[i];
                    self.outfall.push(OutfallPoint {
                        x,
                        y,
                        vx: state.vx[i],
                        vy: state.vy[i],
                        mass: state.mass[i],
                        density: state.density[i],
                        smoothing_length: state.smoothing_length[i],
                        pressure: state.pressure[i],
                        bed_z: state.bed_z[i]
                            + slope[0] * (x - sim_x[i])
                            + slope[1] * (y - sim_y[i]),
                        bed_slope: slope,
                        boundary: k as u16,
                    });
                }
            }
        }
    }
}

/// The particle state an outfall is seeded from.
pub(crate) struct OutfallSource<'a> {
    pub vx: &'a [f64],
    pub vy: &'a [f64],
    pub mass: &'a [f64],
    pub density: &'a [f64],
    pub smoothing_length: &'a [f64],
    pub pressure: &'a [f64],
    pub bed_z: &'a [f64],
    pub bed_slope: &'a [[f64; 2]],
}

/// One point entering an outfall.
struct OutfallPoint {
    x: f64,
    y: f64,
    vx: f64,
    vy: f64,
    mass: f64,
    density: f64,
    smoothing_length: f64,
    pressure: f64,
    bed_z: f64,
    bed_slope: [f64; 2],
    boundary: u16,
}

impl Outfall {
    fn push(&mut self, p: OutfallPoint) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.vx.push(p.vx);
        self.vy.push(p.vy);
        self.mass.push(p.mass);
        self.density.push(p.density);
        self.smoothing_length.push(p.smoothing_length);
        self.pressure.push(p.pressure);
        self.bed_z.push(p.bed_z);
        self.bed_slope.push(p.bed_slope);
        self.boundary.push(p.boundary);
    }

    fn swap_remove(&mut self, k: usize) {
        self.x.swap_remove(k);
        self.y.swap_remove(k);
        self.vx.swap_remove(k);
        self.vy.swap_remove(k);
        self.mass.swap_remove(k);
        self.density.swap_remove(k);
        self.smoothing_length.swap_remove(k);
        self.pressure.swap_remove(k);
        self.bed_z.swap_remove(k);
        self.bed_slope.swap_remove(k);
        self.boundary.swap_remove(k);
    }
}

/// A point of a level boundary's reservoir.
pub(crate) struct ReservoirPoint {
    pub x: f64,
    pub y: f64,
    pub bed_z: f64,
    pub depth: f64,
    /// Its share of the plan area (1D: of the length).
    pub area: f64,
}

impl OpenBoundaries {
    pub(crate) fn of(prepared: &Prepared, domain: &Domain, spacing: f64) -> OpenBoundaries {
        let s = &prepared.scenario;
        let dim = s.dimensions;
        let bed = crate::bed::BedSurface::new(&prepared.bed);
        let list = s
            .boundaries
            .iter()
            .map(|boundary| {
                let (a, b, inward, width, row) = if dim == 1 {
                    let x = boundary.x().unwrap_or(0.0);
                    let [xmin, _, xmax, _] = domain.bounds();
                    let inward = if (x - xmin).abs() <= (x - xmax).abs() {
                        [1.0, 0.0]
                    } else {
                        [-1.0, 0.0]
                    };
                    let end = if inward[0] > 0.0 { xmin } else { xmax };
                    (
                        [end, 0.0],
                        [end, 0.0],
                        inward,
                        prepared.channel_width_m,
                        vec![[end, 0.0]],
                    )
                } else {
                    let [a, b] = boundary.segment().copied().unwrap_or([[0.0; 2]; 2]);
                    let inward = inward_normal(domain, a, b, spacing);
                    let length = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
                    let k = ((length / spacing).round() as usize).max(1);
                    let row: Vec<[f64; 2]> = (0..k)
                        .map(|j| {
                            let f = (j as f64 + 0.5) / k as f64;
                            [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
                        })
                        .filter(|p| {
                            domain.contains(
                                p[0] + 0.5 * spacing * inward[0],
                                p[1] + 0.5 * spacing * inward[1],
                            )
                        })
                        .collect();
                    (a, b, inward, length, row)
                };
                let inside = |p: &[f64; 2], d: f64| [p[0] + d * inward[0], p[1] + d * inward[1]];
                let mean = |d: f64| {
                    row.iter()
                        .map(|p| {
                            let q = inside(p, d);
                            bed.z(q[0], q[1])
                        })
                        .sum::<f64>()
                        / row.len().max(1) as f64
                };
                let bed_z = mean(0.5 * spacing);
                let bed_slope = (mean(0.5 * spacing) - mean(2.5 * spacing)) / (2.0 * spacing);
                let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
                let manning = prepared.manning.at(
                    mid[0] + 0.5 * spacing * inward[0],
                    mid[1] + 0.5 * spacing * inward[1],
                );
                let kind = match boundary {
                    Boundary::Inflow {
                        discharge,
                        velocity_m_s,
                        ..
                    } => Kind::Inflow {
                        discharge: discharge.clone(),
                        velocity: velocity_m_s.clone(),
                        min_row_depth: 0.0,
                    },
                    Boundary::Outflow { discharge, .. } => Kind::Outflow {
                        discharge: discharge.clone(),
                    },
                    Boundary::Level { level, .. } => Kind::Level {
                        level: level.clone(),
                    },
                    Boundary::Free { .. } => Kind::Free,
                };
                let mut open = OpenBoundary {
                    kind,
                    a,
                    b,
                    inward,
                    width,
                    row,
                    bed_z,
                    bed_slope,
                    manning,
                    pending_m3: 0.0,
                    strip_spacing: 0.0,
                    filling: true,
                    inflow_m3: 0.0,
                    outflow_m3: 0.0,
                };
                if let Kind::Inflow { discharge, .. } = &open.kind {
                    let peak = discharge.iter().map(|p| p[1]).fold(0.0, f64::max);
                    let peak_time = discharge
                        .iter()
                        .find(|p| p[1] == peak)
                        .map_or(0.0, |p| p[0]);
                    let depth = open.inflow_state(peak, peak_time, dim).0;
                    if let Kind::Inflow { min_row_depth, .. } = &mut open.kind {
                        *min_row_depth = 0.25 * depth;
                    }
                }
                open
            })
            .collect();
        OpenBoundaries {
            list,
            spacing,
            dim,
            outfall: Outfall::default(),
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// The edges the walls must treat as open.
    pub(crate) fn edges(&self) -> Vec<OpenEdge> {
        self.list
            .iter()
            .enumerate()
            .map(|(k, o)| OpenEdge {
                a: o.a,
                b: o.b,
                boundary: k as u16,
                rule: match o.kind {
                    Kind::Inflow { .. } => EdgeRule::Inflow,
                    Kind::Outflow { .. } => EdgeRule::Wall,
                    Kind::Level { .. } => EdgeRule::Level,
                    Kind::Free => EdgeRule::Transmissive,
                },
            })
            .collect()
    }

    /// The stage of every level boundary at `t` (NaN for the others).
    pub(crate) fn stages(&self, t: f64) -> Vec<f64> {
        self.list
            .iter()
            .map(|o| match &o.kind {
                Kind::Level { level } => series_at(level, t),
                _ => f64::NAN,
            })
            .collect()
    }

    /// The largest step the boundaries allow at `t`: an emitted row must not travel more than
    /// a fraction of a spacing per step, and with no particles yet the step is what the inflow
    /// state allows.
    pub(crate) fn max_dt(&self, t: f64, cfl: f64, smoothing_length: f64) -> f64 {
        let mut dt = f64::INFINITY;
        for o in &self.list {
            let (depth, speed) = match &o.kind {
                Kind::Inflow { discharge, .. } => {
                    let q = series_at(discharge, t);
                    // Dry now but rising later: size the step for the first discharge ahead.
                    // Otherwise, with no water yet, nothing limits the step and the whole rise
                    // is stepped over (emitted at once at the step's end, at absurd speeds).
                    let q = if q > 0.0 {
                        q
                    } else {
                        discharge
                            .iter()
                            .filter(|p| p[0] > t)
                            .map(|p| p[1])
                            .find(|&q| q > 0.0)
                            .unwrap_or(0.0)
                    };
                    if q <= 0.0 {
                        continue;
                    }
                    o.inflow_state(q, t, self.dim)
                }
                Kind::Level { level } => {
                    let d = (series_at(level, t) - o.bed_z).max(0.0);
                    (d, (GRAVITY * d).sqrt())
                }
                _ => continue,
            };
            let signal = (GRAVITY * depth).sqrt() + speed;
            if signal > 0.0 {
                dt = dt.min(cfl * smoothing_length / signal);
            }
        }
        dt
    }

    pub(crate) fn inflow_m3(&self) -> f64 {
        self.list.iter().map(|o| o.inflow_m3).sum()
    }

    pub(crate) fn outflow_m3(&self) -> f64 {
        self.list.iter().map(|o| o.outflow_m3).sum()
    }

    /// How far each open boundary's strip of water is copied outward as ghosts: the smallest
    /// whole number of the strip's particle spacings that covers the search reach of a particle
    /// at that spacing (`support_spacings` x spacing), so the copy continues the water across
    /// the edge without a seam. The spacing is the strip's, (m/ρ)^(1/D) averaged over it with weights that vanish at its ends,
    /// relaxed over about 20 steps: taken raw each step it made the copy jitter, and the
    /// jitter fed back into the spacing. (Tied to the largest search radius anywhere, the copy
    /// jumped whenever a thin particle far away grew its h, and each jump was a shock.)
    pub(crate) fn ghost_shifts(
        &mut self,
        x: &[f64],
        y: &[f64],
        mass: &[f64],
        density: &[f64],
        support_spacings: f64,
    ) -> Vec<f64> {
        use rayon::prelude::*;
        let dim = self.dim;
        let nominal = self.spacing;
        self.list
            .iter_mut()
            .map(|o| {
                if !matches!(o.kind, Kind::Inflow { .. }) {
                    // An outflow is a wall, mirrored as one; a free or draining level edge
                    // has its outfall, a filling level edge its reservoir.
                    return 0.0;
                }
                // Weighted by sin²(π d / reach), zero at both ends of the strip, so particles
                // entering or leaving it do not make the estimate jump.
                let reach = support_spacings * nominal;
                let near: Vec<(f64, f64)> = (0..mass.len())
                    .into_par_iter()
                    .filter_map(|i| {
                        let (d, f) = o.project(x[i], y[i]);
                        (d >= 0.0 && d < reach && OpenBoundary::alongside(f)).then(|| {
                            let area = mass[i] / density[i];
                            let spacing = if dim == 1 { area } else { area.sqrt() };
                            let w = (std::f64::consts::PI * d / reach).sin().powi(2);
                            (w, spacing)
                        })
                    })
                    .collect();
                if o.strip_spacing <= 0.0 {
                    o.strip_spacing = nominal;
                }
                let weight: f64 = near.iter().map(|p| p.0).sum();
                if weight > 0.0 {
                    let measured = near.iter().map(|p| p.0 * p.1).sum::<f64>() / weight;
                    o.strip_spacing += STRIP_RELAXATION * (measured - o.strip_spacing);
                }
                o.strip_spacing * support_spacings.ceil()
            })
            .collect()
    }

    /// The reservoir outside every level boundary: rows of points at rest on the lattice of
    /// the emission slots, a spacing apart, out to `reach`, standing at the stage. They complete
    /// the kernels of the water inside as ghosts do; water that crosses into them leaves.
    pub(crate) fn reservoir(
        &self,
        stages: &[f64],
        reach: f64,
        bed: &crate::bed::BedSurface,
    ) -> Vec<ReservoirPoint> {
        let s = self.spacing;
        let mut points = Vec::new();
        for (k, o) in self.list.iter().enumerate() {
            if !matches!(o.kind, Kind::Level { .. }) || !o.filling {
                continue;
            }
            let along = if self.dim == 1 {
                1.0
            } else {
                o.width / o.row.len().max(1) as f64
            };
            let rows = (reach / s).ceil() as usize;
            for r in 0..rows {
                let offset = -(r as f64 + 0.5) * s;
                for p in &o.row {
                    let (x, y) = (p[0] + offset * o.inward[0], p[1] + offset * o.inward[1]);
                    // The bed continues from inside the edge with its slope there.
                    let inner =
                        bed.sample(p[0] + 0.5 * s * o.inward[0], p[1] + 0.5 * s * o.inward[1]);
                    let dx = x - (p[0] + 0.5 * s * o.inward[0]);
                    let dy = y - (p[1] + 0.5 * s * o.inward[1]);
                    let bed_z = inner.z + inner.dz_dx * dx + inner.dz_dy * dy;
                    let depth = stages[k] - bed_z;
                    if depth <= 0.0 {
                        continue;
                    }
                    let area = if self.dim == 1 { s } else { along * s };
                    points.push(ReservoirPoint {
                        x,
                        y,
                        bed_z,
                        depth,
                        area,
                    });
                }
            }
        }
        points
    }

    /// Book the volume of a particle that left through boundary `k`.
    pub(crate) fn book_exit(&mut self, k: usize, volume_m3: f64) {
        self.list[k].outflow_m3 += volume_m3;
    }
}

impl OpenBoundary {
    /// Depth and inward speed of the inflow for discharge `q` (m³/s) at `t`.
    fn inflow_state(&self, discharge: f64, t: f64, dim: u8) -> (f64, f64) {
        let q = discharge / self.width;
        if q <= 0.0 {
            return (0.0, 0.0);
        }
        if let Kind::Inflow {
            velocity: Some(v), ..
        } = &self.kind
        {
            let u = v.at(t);
            if u > 0.0 {
                return (q / u, u);
            }
        }
        let depth = normal_depth(q, self.manning, self.bed_slope, self.width, dim)
            .unwrap_or_else(|| critical_depth(q));
        (depth, q / depth)
    }
}

/// Manning's normal depth for a discharge q per unit width on slope S (2D: R = d; 1D: R = A/P of
/// a rectangular channel of width `width`). None where there is none (flat or adverse bed, no
/// friction).
pub(crate) fn normal_depth(q: f64, manning: f64, slope: f64, width: f64, dim: u8) -> Option<f64> {
    if manning <= 0.0 || slope <= 1e-9 {
        return None;
    }
    let wide = (manning * q / slope.sqrt()).powf(0.6);
    if dim == 2 {
        return Some(wide);
    }
    // q = (1/n) d R^{2/3} √S with R = w d / (w + 2 d): increasing in d, bracketed by the
    // wide-channel depth below.
    let flux =
        |d: f64| d * (width * d / (width + 2.0 * d)).powf(2.0 / 3.0) * slope.sqrt() / manning;
    let (mut lo, mut hi) = (wide, wide);
    while flux(hi) < q {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if flux(mid) < q {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-14 * hi {
            break;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Critical depth for a discharge q per unit width.
pub(crate) fn critical_depth(q: f64) -> f64 {
    (q * q / GRAVITY).cbrt()
}

/// The unit normal of segment a–b pointing into the domain.
fn inward_normal(domain: &Domain, a: [f64; 2], b: [f64; 2], spacing: f64) -> [f64; 2] {
    let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
    let len = (tx * tx + ty * ty).sqrt().max(1e-300);
    let left = [-ty / len, tx / len];
    let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
    let score = |n: [f64; 2]| {
        (1..=8)
            .filter(|&k| {
                let d = k as f64 * 0.25 * spacing;
                domain.contains(mid[0] + d * n[0], mid[1] + d * n[1])
            })
            .count()
    };
    if score(left) >= score([-left[0], -left[1]]) {
        left
    } else {
        [-left[0], -left[1]]
    }
}

impl Simulation {
    /// The open boundaries' work between the drift and the force evaluation of a step from
    /// `t0` to `t1`: particles that left are removed and booked, outflows drain, inflows and
    /// level boundaries emit what they owe. `last` marks the run's final step: inflow still
    /// owed is emitted then.
    pub(crate) fn apply_open_boundaries(&mut self, t0: f64, t1: f64, last: bool) {
        if self.open.is_empty() {
            return;
        }
        self.truncate_ghosts();
        let n = self.n;
        let rho_w = WATER_DENSITY;
        // The outfall carries on; what is a reach beyond its edge is gone.
        let dt = t1 - t0;
        let reach_spacings = 2.0 * SEARCH_MARGIN * self.params.smoothing_ratio;
        {
            let out = &mut self.open.outfall;
            let list = &self.open.list;
            let mut k = 0;
            while k < out.x.len() {
                out.x[k] += dt * out.vx[k];
                out.y[k] += dt * out.vy[k];
                out.bed_z[k] +=
                    dt * (out.bed_slope[k][0] * out.vx[k] + out.bed_slope[k][1] * out.vy[k]);
                let o = &list[out.boundary[k] as usize];
                let (d, _) = o.project(out.x[k], out.y[k]);
                let reach =
                    reach_spacings.max(1.0) * out.smoothing_length[k] / self.params.smoothing_ratio;
                if -d > reach {
                    out.swap_remove(k);
                } else {
                    k += 1;
                }
            }
        }
        // Particles that crossed a free or level edge: booked, and on to the outfall.
        let mut keep = vec![true; n];
        let mut removed = false;
        for (i, k) in keep.iter_mut().enumerate() {
            if let Some(b) = self.exited[i] {
                *k = false;
                removed = true;
                let volume = self.mass[i] / rho_w;
                self.open.book_exit(b as usize, volume);
                let below = &self.bed_under[i];
                self.open.outfall.push(OutfallPoint {
                    x: self.x[i],
                    y: self.y[i],
                    vx: self.vx[i],
                    vy: self.vy[i],
                    mass: self.mass[i],
                    density: self.density[i],
                    smoothing_length: self.smoothing_length[i],
                    pressure: self.pressure[i],
                    bed_z: below.z,
                    bed_slope: [below.dz_dx, below.dz_dy],
                    boundary: b,
                });
            }
        }
        let spacing = self.open.spacing;
        let dim = self.open.dim;
        let dpd = self.params.density_per_depth;
        let mut emissions: Vec<Seed> = Vec::new();
        for k in 0..self.open.list.len() {
            let o = &self.open.list[k];
            match o.kind.clone() {
                Kind::Outflow { discharge } => {
                    let owed = series_integral(&discharge, t0, t1).max(0.0);
                    // The particles next to the segment, nearest first (by id on ties, so the
                    // choice does not depend on the particles' order).
                    let mut near: Vec<(f64, u32, usize)> = (0..n)
                        .filter(|&i| keep[i])
                        .filter_map(|i| {
                            let (d, f) = o.project(self.x[i], self.y[i]);
                            (d <= 1.5 * spacing && OpenBoundary::alongside(f))
                                .then_some((d, self.id[i], i))
                        })
                        .collect();
                    near.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)));
                    let o = &mut self.open.list[k];
                    o.pending_m3 += owed;
                    let mut last_volume = 0.0;
                    let mut exhausted = true;
                    for &(_, _, i) in &near {
                        let volume = self.mass[i] / rho_w;
                        last_volume = volume;
                        if o.pending_m3 < 0.5 * volume {
                            exhausted = false;
                            break;
                        }
                        o.pending_m3 -= volume;
                        o.outflow_m3 += volume;
                        keep[i] = false;
                        removed = true;
                    }
                    if exhausted {
                        // No water left to take: the debt does not pile up.
                        let cap = (last_volume * o.row.len() as f64).max(0.0);
                        o.pending_m3 = o.pending_m3.min(cap);
                    }
                }
                Kind::Inflow {
                    discharge,
                    min_row_depth,
                    ..
                } => {
                    let owed = series_integral(&discharge, t0, t1).max(0.0);
                    let q1 = series_at(&discharge, t1).max(0.0);
                    let (depth, _) = o.inflow_state(q1, t1, dim);
                    let row_depth = depth.max(min_row_depth);
                    let speed = if row_depth > 0.0 {
                        q1 / (o.width * row_depth)
                    } else {
                        0.0
                    };
                    let gap = water_gap(o, &self.x, &self.y, &keep, spacing);
                    let o = &mut self.open.list[k];
                    o.pending_m3 += owed;
                    let flush = last || q1 == 0.0;
                    if let Some(e) = o.emit(row_depth, speed, spacing, dim, flush, gap, last) {
                        emissions.push(e);
                    }
                }
                Kind::Level { level } => {
                    let stage = series_at(&level, t1);
                    let gate_depth = (stage - o.bed_z).max(0.0);
                    // The water just inside: mean depth and inward velocity.
                    let (mut volume, mut depth_sum, mut un_sum) = (0.0, 0.0, 0.0);
                    for (i, &kept) in keep.iter().enumerate() {
                        let (d, f) = o.project(self.x[i], self.y[i]);
                        if kept && d <= 2.0 * spacing && OpenBoundary::alongside(f) {
                            let v = self.mass[i] / self.density[i];
                            volume += v;
                            depth_sum += v * self.density[i] / dpd;
                            un_sum += v * (self.vx[i] * o.inward[0] + self.vy[i] * o.inward[1]);
                        }
                    }
                    let c_gate = (GRAVITY * gate_depth).sqrt();
                    let inner_depth = if volume > 0.0 {
                        depth_sum / volume
                    } else {
                        0.0
                    };
                    // With some hysteresis: each switch between the reservoir and the ghosts
                    // jolts the water next to the edge.
                    let o = &mut self.open.list[k];
                    if o.filling && gate_depth < (1.0 - LEVEL_HYSTERESIS) * inner_depth {
                        o.filling = false;
                    } else if !o.filling && gate_depth > (1.0 + LEVEL_HYSTERESIS) * inner_depth {
                        o.filling = true;
                    }
                    if !o.filling || gate_depth <= inner_depth {
                        continue;
                    }
                    let (row_depth, speed) = if inner_depth < 1e-3 * gate_depth {
                        (4.0 / 9.0 * gate_depth, 2.0 / 3.0 * c_gate)
                    } else {
                        let inner_speed = un_sum / volume;
                        let u = inner_speed + 2.0 * (c_gate - (GRAVITY * inner_depth).sqrt());
                        (gate_depth, u.min(c_gate))
                    };
                    if speed <= 0.0 {
                        continue;
                    }
                    let gap = water_gap(o, &self.x, &self.y, &keep, spacing);
                    let o = &mut self.open.list[k];
                    o.pending_m3 += row_depth * speed * o.width * (t1 - t0);
                    if let Some(e) = o.emit(row_depth, speed, spacing, dim, last, gap, last) {
                        emissions.push(e);
                    }
                }
                Kind::Free => {}
            }
        }
        if removed {
            self.retain_particles(&keep);
        }
        for e in emissions {
            self.append_particles(e);
        }
    }
}

/// How far the nearest water inside is from an open boundary's segment (infinite if none is
/// within the rows' reach).
fn water_gap(o: &OpenBoundary, x: &[f64], y: &[f64], keep: &[bool], spacing: f64) -> f64 {
    let reach = (MAX_ROWS_PER_STEP as f64 + 1.0) * spacing;
    let mut gap = f64::INFINITY;
    for (i, &kept) in keep.iter().enumerate() {
        if kept {
            let (d, f) = o.project(x[i], y[i]);
            if d < reach && (-0.05..=1.05).contains(&f) {
                gap = gap.min(d.max(0.0));
            }
        }
    }
    gap
}

impl OpenBoundary {
    /// Whether a point's foot along the segment (a fraction from `project`) lies on it, with a
    /// little slack at its ends.
    #[inline]
    fn alongside(f: f64) -> bool {
        (-0.01..=1.01).contains(&f)
    }

    /// Signed distance of a point into the domain from the segment's line, and the position of
    /// its foot along the segment (as a fraction; 1D: 0.5).
    fn project(&self, x: f64, y: f64) -> (f64, f64) {
        let d = (x - self.a[0]) * self.inward[0] + (y - self.a[1]) * self.inward[1];
        let (tx, ty) = (self.b[0] - self.a[0], self.b[1] - self.a[1]);
        let len2 = tx * tx + ty * ty;
        let f = if len2 > 0.0 {
            ((x - self.a[0]) * tx + (y - self.a[1]) * ty) / len2
        } else {
            0.5
        };
        (d, f)
    }

    /// The rows that what is owed pays for: each of depth `row_depth`, moving inward at
    /// `speed`. With `flush`, what is left after whole rows goes in as one thinner row.
    ///
    /// `gap` is how far from the segment the nearest water inside is: rows go only where they
    /// keep half a spacing from it (the oldest furthest in), so a row is never dropped onto
    /// water that has not moved away yet; what cannot go in now stays owed. On the run's last
    /// step (`gap` ignored, `last`) what is still owed goes in regardless: nothing moves after it.
    #[allow(clippy::too_many_arguments)]
    fn emit(
        &mut self,
        row_depth: f64,
        speed: f64,
        spacing: f64,
        dim: u8,
        flush: bool,
        gap: f64,
        last: bool,
    ) -> Option<Seed> {
        if self.row.is_empty() || self.pending_m3 <= 0.0 {
            return None;
        }
        let gap = if last { f64::INFINITY } else { gap };
        // The newest row half a spacing in, or halfway to the water where that is nearer (but
        // not nearer the edge than a fifth of a spacing); older rows of this step a spacing
        // further in each, as long as they stay half a spacing short of the water.
        let newest = (0.5 * spacing).min(0.5 * gap);
        if newest < 0.2 * spacing {
            return None;
        }
        let room = if gap.is_finite() {
            let more = ((gap - 0.5 * spacing - newest) / spacing).floor().max(0.0) as usize;
            (1 + more).min(MAX_ROWS_PER_STEP)
        } else {
            MAX_ROWS_PER_STEP
        };
        let row_volume = row_depth * spacing * self.width;
        let mut volumes = Vec::new();
        while row_volume > 0.0 && self.pending_m3 >= row_volume && volumes.len() < room {
            volumes.push(row_volume);
            self.pending_m3 -= row_volume;
        }
        if flush && self.pending_m3 > 0.0 && (volumes.len() < room || last) {
            volumes.push(self.pending_m3);
            self.pending_m3 = 0.0;
        }
        if volumes.is_empty() {
            return None;
        }
        let k = self.row.len();
        let along = if dim == 1 { 1.0 } else { self.width / k as f64 };
        let rows = volumes.len();
        let mut e = Seed {
            x: Vec::with_capacity(rows * k),
            y: Vec::with_capacity(rows * k),
            vx: Vec::with_capacity(rows * k),
            vy: Vec::with_capacity(rows * k),
            mass: Vec::with_capacity(rows * k),
            density: Vec::with_capacity(rows * k),
        };
        for (r, volume) in volumes.iter().enumerate() {
            self.inflow_m3 += volume;
            // The oldest row of this step furthest in.
            let offset = newest + (rows - 1 - r) as f64 * spacing;
            let mass = WATER_DENSITY * volume / k as f64;
            // 2D: ρw d = m / (along x spacing); 1D: ρw w d = m / spacing.
            let density = if dim == 1 {
                mass / spacing
            } else {
                mass / (along * spacing)
            };
            for p in &self.row {
                e.x.push(p[0] + offset * self.inward[0]);
                e.y.push(p[1] + offset * self.inward[1]);
                e.vx.push(speed * self.inward[0]);
                e.vy.push(speed * self.inward[1]);
                e.mass.push(mass);
                e.density.push(density);
            }
        }
        Some(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_depths_of_the_paper_channels() {
        // CASES.md A, 1D: q = 2.0 on S = 0.001, n = 0.01 in a 1 m channel: 1.26 m; q = 2.5,
        // n = 0.02: 2.80 m. 2D (R = d): q = 4.99, n = 0.02: 2.00 m.
        let m1 = normal_depth(2.0, 0.01, 0.001, 1.0, 1).unwrap();
        let m2 = normal_depth(2.5, 0.02, 0.001, 1.0, 1).unwrap();
        let wide = normal_depth(4.99, 0.02, 0.001, 400.0, 2).unwrap();
        assert!((m1 - 1.26).abs() < 0.01, "{m1}");
        assert!((m2 - 2.80).abs() < 0.01, "{m2}");
        assert!((wide - 2.00).abs() < 0.01, "{wide}");
        assert!((critical_depth(4.99) - 1.36).abs() < 0.01);
        assert!(normal_depth(1.0, 0.03, 0.0, 1.0, 2).is_none());
    }

    #[test]
    fn what_is_owed_goes_in_whole() {
        let mut o = OpenBoundary {
            kind: Kind::Free,
            a: [0.0, 0.0],
            b: [0.0, 10.0],
            inward: [1.0, 0.0],
            width: 10.0,
            row: (0..5).map(|j| [0.0, 1.0 + 2.0 * j as f64]).collect(),
            bed_z: 0.0,
            bed_slope: 0.0,
            manning: 0.0,
            pending_m3: 7.3,
            strip_spacing: 0.0,
            filling: true,
            inflow_m3: 0.0,
            outflow_m3: 0.0,
        };
        // Rows of 0.1 m x 2 m x 10 m = 2 m³: three rows now, 1.3 m³ owed.
        let e = o
            .emit(0.1, 1.0, 2.0, 2, false, f64::INFINITY, false)
            .unwrap();
        assert_eq!(e.x.len(), 15);
        assert!((o.pending_m3 - 1.3).abs() < 1e-12);
        let e = o
            .emit(0.1, 1.0, 2.0, 2, true, f64::INFINITY, false)
            .unwrap();
        assert_eq!(e.x.len(), 5);
        assert_eq!(o.pending_m3, 0.0);
        assert!((o.inflow_m3 - 7.3).abs() < 1e-12);
        // Density of a full row: ρw d.
        let e = {
            o.pending_m3 = 2.0;
            o.emit(0.1, 1.0, 2.0, 2, false, f64::INFINITY, false)
                .unwrap()
        };
        assert!((e.density[0] - 100.0).abs() < 1e-9);
    }
}
