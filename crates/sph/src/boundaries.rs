//! Open boundaries: `inflow`, `outflow`, `level` and `free` segments of the domain's edge.
//!
//! Every open boundary books the volume it passes, so the volume balance closes to round-off:
//! - **inflow**: the volume owed to the domain, ∫Q dt, is carried in an accumulator from step to
//!   step. Beyond the segment stands a buffer: rows at the inflow depth moving in at
//!   Q / (depth x length), on a lattice placed by the accumulator, so that its first row reaches
//!   the segment exactly when a row's worth (depth x spacing x length) is owed; that row then
//!   becomes water. The water inside sees a continuous inflow (no seam, no translated copy of
//!   itself), and the volume that entered is ∫Q dt whatever the hydrograph or the spacing: what
//!   the buffer holds (less than a row) counts as water in the domain. When the hydrograph
//!   falls to zero what is left goes in as one last, thinner row. Without a user velocity the
//!   depth is Manning's normal depth at the local bed slope (the critical depth where the bed is
//!   flat or rises, or frictionless).
//! - **outflow**: a wall drained by a sink: ∫Q dt is owed out, and the particles nearest the
//!   segment are removed while the debt covers at least half of each.
//! - **free**: the particles that left carry on beyond the segment (an outfall), completing
//!   the kernels inside as the continuing flow would; a particle that crosses leaves. The
//!   outfall moves with the water next to the edge, at least as fast outward as uniform flow on
//!   a falling bed, or as critical flow over a brink (`overfall`).
//! - **level**: the stage is imposed, the velocity continued. Per row slot along the segment,
//!   the water nearest the edge is continued beyond it by a buffer standing at the stage (its
//!   mass, its velocity, the spacing of that mass at the stage's depth). Water that crosses
//!   the segment outward leaves; where the water inside moves in by a spacing, the buffer's
//!   first point has crossed the segment and becomes water; there the buffer's mass grows
//!   toward a particle's at the stage's depth, so thin water does not enter ever lighter.
//!   Onto a dry bed the buffer is the dam-break state at a gate (d = 4/9 d_B,
//!   u = 2/3 √(g d_B)), emitted as for an inflow.

use crate::sim::{Seed, Simulation, GRAVITY, SEARCH_MARGIN, WATER_DENSITY};
use crate::walls::{Domain, EdgeRule, OpenEdge};
use floodsph_scenario::{series_at, series_integral, Boundary, Prepared, Series, ValueOrSeries};

/// At most this many rows are emitted at one boundary in one step (the step is limited so that
/// one suffices; this only guards a hydrograph that jumps).
const MAX_ROWS_PER_STEP: usize = 8;
/// How much heavier than the water nearest a level edge its buffer's next point may be where
/// the water moves in (see `level_edge_water`): small enough that the depth summed across the
/// step in mass stays close (a factor 4 read 10-15 % off, BENCHMARKS.md session 17).
const BUFFER_MASS_GROWTH: f64 = 1.25;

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
    Free {
        /// A brink: water leaves at least at the critical speed.
        overfall: bool,
    },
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
    /// The row slots' feet along the segment (fractions, as `project` gives them).
    slot_f: Vec<f64>,
    /// 2D: the walls that meet the segment at its ends (a corner), as lines through the end
    /// with their normal into the domain. What stands beyond the edge (buffer, outfall) is
    /// mirrored across them, as the water inside is: otherwise the water in the corner sees a
    /// quarter of its kernel empty, stands low and runs out.
    side_walls: Vec<([f64; 2], [f64; 2])>,
    /// Mean bed elevation under the row.
    bed_z: f64,
    /// Downhill slope of the bed into the domain.
    bed_slope: f64,
    manning: f64,
    /// Volume owed: into the domain (inflow, level) or out of it (outflow).
    pending_m3: f64,
    /// An inflow's buffer this step: depth and inward speed of the rows waiting outside the
    /// segment (speed 0: no buffer).
    buffer_depth: f64,
    buffer_speed: f64,
    /// A level edge with water next to it: per row slot, the water nearest the edge, which the
    /// buffer continues beyond it at the stage.
    edge_water: Vec<Option<EdgeWater>>,
    /// A 2D level edge with slow water next to it: its buffer is a trail (see [`TrailPoint`])
    /// instead of one column per row slot.
    trailing: bool,
    /// Whether this edge may stand a trail: 2D, and the Wendland kernel (the trail continues
    /// the water's own arrangement, which the cubic spline's pairing breaks up; with it a
    /// draining basin's trail stood the edge 0.45 m off its stage).
    trail_allowed: bool,
    /// A trail's depth over the stage's, fed back from the depth read on the segment.
    trail_offset_m: f64,
    pub(crate) inflow_m3: f64,
    pub(crate) outflow_m3: f64,
}

/// All open boundaries of a run, in the scenario's order.
#[derive(Debug, Clone, Default)]
pub(crate) struct OpenBoundaries {
    pub(crate) list: Vec<OpenBoundary>,
    spacing: f64,
    dim: u8,
    /// Σ_j W(x_ij) × spacing^D inside a regular lattice at the scene's smoothing ratio (1D:
    /// 1.0018, 2D: 0.9998 at 1.2): the SPH density of lattice water over its mass per area.
    /// A level buffer is spaced this much wider, so that the water next to it reads the stage
    /// as its SPH depth (set by the simulation; 1 until then).
    pub(crate) lattice_sum: f64,
    /// Water that left through a free or (draining) level edge, carried on beyond it.
    pub(crate) outfall: Outfall,
    /// The trails of the level edges that have one.
    pub(crate) trail: Vec<TrailPoint>,
}

/// A 2D level edge's buffer becomes a trail once the water next to it leaves at an outward
/// Froude number within this range: water at rest or coming in keeps the columns, which fill a
/// basin better (BENCHMARKS.md, session 16). It goes back to columns above [`TRAIL_OFF`] (the
/// gap, so a flow near the bound does not switch back and forth): M2's near-critical control
/// keeps them, where every Lagrangian buffer tried drew the water down.
const TRAIL_ON: (f64, f64) = (0.05, 0.5);
const TRAIL_OFF: f64 = 0.7;

/// The buffer of a 2D level edge at a low Froude number: the water that left through the edge,
/// carried on beyond it with the velocity of the water next to it, each point standing for the
/// plan area it had as water, at the stage's depth. It keeps the water's own arrangement, where
/// one column per row slot assumes the water next to the edge is in lanes (once the lanes break
/// up, as they do in long runs, the columns held M1's backwater up to 1 m over its stage). A
/// point that moves back across the edge becomes water again; where a slot's trail ends short
/// of the kernels' reach it is continued outward at the stage's spacing (its start: the
/// columns' first points).
/// (A handful of points per slot, walked serially at the boundary step: a plain list.)
#[derive(Debug, Clone, Copy)]
pub(crate) struct TrailPoint {
    x: f64,
    y: f64,
    v: [f64; 2],
    /// The plan area it stands for.
    area: f64,
    /// The level boundary it stands beyond.
    boundary: u16,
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
    pub(crate) fn seed_outfalls(&mut self, state: &OutfallSource<'_>, support_spacings: f64) {
        let (sim_x, sim_y) = (state.water.x, state.water.y);
        let reach = support_spacings.ceil() * self.spacing;
        for (k, o) in self.list.iter().enumerate() {
            if !matches!(o.kind, Kind::Free { .. }) {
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
                        state: PointState {
                            x,
                            y,
                            vx: state.water.vx[i],
                            vy: state.water.vy[i],
                            mass: state.water.mass[i],
                            density: state.water.density[i],
                            smoothing_length: state.smoothing_length[i],
                            pressure: state.pressure[i],
                            bed_z: state.bed_z[i]
                                + slope[0] * (x - sim_x[i])
                                + slope[1] * (y - sim_y[i]),
                        },
                        bed_slope: slope,
                        boundary: k as u16,
                    });
                }
            }
        }
    }
}

impl OpenBoundaries {
    /// Start every level edge's buffer from the water next to it at the stage of `t`, before
    /// anything is summed: otherwise the first sums see a cliff there, and the water next to
    /// the edge starts moving out.
    pub(crate) fn seed_level_buffers(
        &mut self,
        t: f64,
        water: WaterView<'_>,
        bed: &crate::bed::BedSurface,
        dpd: f64,
        reach: f64,
    ) {
        let (spacing, dim, lattice_sum) = (self.spacing, self.dim, self.lattice_sum);
        let keep = vec![true; water.x.len()];
        for (k, o) in self.list.iter_mut().enumerate() {
            if let Kind::Level { level } = &o.kind {
                let stage = series_at(level, t);
                let edge =
                    o.level_edge_water(stage, water, &keep, bed, dpd, spacing, dim, lattice_sum);
                o.choose_buffer(k, &edge, dim, &mut self.trail);
                if o.trailing {
                    let start = TrailStart {
                        stage,
                        bed,
                        spacing,
                        dim,
                        lattice_sum,
                        reach,
                    };
                    o.refill_trail(k, &edge, &start, &mut self.trail);
                } else {
                    o.edge_water = edge;
                }
            }
        }
    }
}

/// The particles' positions, velocities, masses and densities, as the boundaries read them.
#[derive(Clone, Copy)]
pub(crate) struct WaterView<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub vx: &'a [f64],
    pub vy: &'a [f64],
    pub mass: &'a [f64],
    pub density: &'a [f64],
}

/// The particle state an outfall is seeded from.
pub(crate) struct OutfallSource<'a> {
    pub water: WaterView<'a>,
    pub smoothing_length: &'a [f64],
    pub pressure: &'a [f64],
    pub bed_z: &'a [f64],
    pub bed_slope: &'a [[f64; 2]],
}

/// The state of a point that stands with the water without being water (an outfall point,
/// a buffer point, a wall's ghost).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PointState {
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub mass: f64,
    pub density: f64,
    pub smoothing_length: f64,
    pub pressure: f64,
    pub bed_z: f64,
}

/// One point entering an outfall.
struct OutfallPoint {
    state: PointState,
    bed_slope: [f64; 2],
    boundary: u16,
}

impl Outfall {
    fn push(&mut self, p: OutfallPoint) {
        let s = p.state;
        self.x.push(s.x);
        self.y.push(s.y);
        self.vx.push(s.vx);
        self.vy.push(s.vy);
        self.mass.push(s.mass);
        self.density.push(s.density);
        self.smoothing_length.push(s.smoothing_length);
        self.pressure.push(s.pressure);
        self.bed_z.push(s.bed_z);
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

/// The particle of a row slot nearest a level edge.
#[derive(Debug, Clone, Copy)]
struct EdgeWater {
    x: f64,
    y: f64,
    /// Its distance into the domain.
    d: f64,
    mass: f64,
    vx: f64,
    vy: f64,
    /// Its spacing across the edge: m / (ρ x spacing along the edge).
    spacing: f64,
    /// The stage's depth at its slot.
    gate_depth: f64,
    /// ρw (1D: ρw x channel width): density = this x depth.
    density_per_depth: f64,
}

/// A point of a level edge's buffer column ([`OpenBoundary::buffer_column`]).
#[derive(Debug, Clone, Copy)]
struct BufferColumnPoint {
    /// Its distance behind the water nearest the edge, outward.
    back: f64,
    x: f64,
    y: f64,
    bed_z: f64,
    depth: f64,
    /// Its spacing across the edge.
    spacing: f64,
}

/// The water nearest a free edge on one row slot.
#[derive(Debug, Clone, Copy)]
struct SlotWater {
    velocity: [f64; 2],
    density: f64,
}

/// A point of an inflow's or a level boundary's buffer.
#[derive(Debug, Clone, Copy)]
pub(crate) struct BufferPoint {
    pub x: f64,
    pub y: f64,
    pub bed_z: f64,
    pub depth: f64,
    /// Its share of the plan area (1D: of the length).
    pub area: f64,
    pub vx: f64,
    pub vy: f64,
    /// The boundary it stands beyond.
    pub boundary: u16,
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
                    Boundary::Free { overfall, .. } => Kind::Free {
                        overfall: *overfall,
                    },
                };
                let mut open = OpenBoundary {
                    kind,
                    a,
                    b,
                    inward,
                    width,
                    slot_f: Vec::new(),
                    side_walls: Vec::new(),
                    row,
                    bed_z,
                    bed_slope,
                    manning,
                    pending_m3: 0.0,
                    buffer_depth: 0.0,
                    buffer_speed: 0.0,
                    edge_water: Vec::new(),
                    trailing: false,
                    trail_allowed: dim == 2
                        && s.numerics.kernel() == floodsph_scenario::KernelShape::WendlandC2,
                    trail_offset_m: 0.0,
                    inflow_m3: 0.0,
                    outflow_m3: 0.0,
                };
                open.slot_f = open
                    .row
                    .iter()
                    .map(|p| open.project(p[0], p[1]).1)
                    .collect();
                if dim == 2 {
                    open.side_walls = side_walls(domain, a, b, inward, spacing);
                }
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
            lattice_sum: 1.0,
            outfall: Outfall::default(),
            trail: Vec::new(),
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
                    Kind::Free { .. } => EdgeRule::Transmissive,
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

    /// Volume that entered: what the rows carried in, and what an inflow's buffer holds (owed
    /// to the domain, less than a row).
    pub(crate) fn inflow_m3(&self) -> f64 {
        self.list.iter().fold(0.0, |v, o| v + o.inflow_m3) + self.held_m3()
    }

    /// Per boundary, in the scenario's order: its type, the volume that entered through it
    /// (an inflow's including what its buffer holds) and the volume that left.
    pub(crate) fn volumes(&self) -> Vec<(&'static str, f64, f64)> {
        self.list
            .iter()
            .map(|o| {
                let (kind, held) = match o.kind {
                    Kind::Inflow { .. } => ("inflow", o.pending_m3),
                    Kind::Outflow { .. } => ("outflow", 0.0),
                    Kind::Level { .. } => ("level", 0.0),
                    Kind::Free { .. } => ("free", 0.0),
                };
                (kind, o.inflow_m3 + held, o.outflow_m3)
            })
            .collect()
    }

    /// Water held in the inflows' buffers: it entered by the hydrograph and is part of the
    /// domain's volume, but is not a particle yet.
    pub(crate) fn held_m3(&self) -> f64 {
        self.list
            .iter()
            .filter(|o| matches!(o.kind, Kind::Inflow { .. }))
            .fold(0.0, |v, o| v + o.pending_m3)
    }

    /// (Folded from +0.0: an empty f64 `sum` is −0.0, which a closed domain's summary printed.)
    pub(crate) fn outflow_m3(&self) -> f64 {
        self.list.iter().fold(0.0, |v, o| v + o.outflow_m3)
    }

    /// The buffers beyond the inflow and level edges, out to `reach`. They complete the kernels
    /// of the water inside as ghosts do:
    /// - an inflow's: rows at the inflow depth moving in at the inflow speed, on a lattice whose
    ///   position is what the accumulator holds (its first row reaches the segment when a whole
    ///   row is owed, and becomes water);
    /// - a level edge's: per row slot, the water nearest the edge continued beyond it (its mass
    ///   and velocity, the spacing of that mass at the stage's depth), standing at the stage;
    ///   onto a dry bed, rows at the dam-break gate state, emitted as an inflow's.
    pub(crate) fn buffers(
        &self,
        stages: &[f64],
        reach: f64,
        bed: &crate::bed::BedSurface,
    ) -> Vec<BufferPoint> {
        let s = self.spacing;
        let mut points = Vec::new();
        for (k, o) in self.list.iter().enumerate() {
            // A level edge's buffer: the water nearest the edge continued beyond it, at the
            // stage, with its velocity and its mass (grown where the water moves in).
            for e in o.edge_water.iter().flatten() {
                if e.gate_depth <= 0.0 {
                    continue;
                }
                for c in o.buffer_column(e, stages[k], bed, s, self.dim, self.lattice_sum) {
                    if e.d - c.back <= -reach {
                        break;
                    }
                    points.push(BufferPoint {
                        x: c.x,
                        y: c.y,
                        bed_z: c.bed_z,
                        depth: c.depth,
                        area: e.mass / (e.density_per_depth * c.depth),
                        vx: e.vx,
                        vy: e.vy,
                        boundary: k as u16,
                    });
                }
            }
            match o.kind {
                Kind::Inflow { .. } if o.buffer_speed > 0.0 => {}
                Kind::Level { .. } if o.buffer_depth > 0.0 => {}
                _ => continue,
            }
            let row_volume = o.buffer_depth * s * o.width;
            let phase = (o.pending_m3 / row_volume).min(1.0);
            // The rows of an inflow, or of a level edge onto a dry bed (the gate state).
            let first_offset = (phase - 1.0) * s;
            let velocity = [o.buffer_speed * o.inward[0], o.buffer_speed * o.inward[1]];
            let along = o.slot_width(self.dim);
            let rows = (reach / s).ceil() as usize;
            for r in 0..rows {
                let offset = first_offset - r as f64 * s;
                for p in &o.row {
                    let (x, y) = (p[0] + offset * o.inward[0], p[1] + offset * o.inward[1]);
                    // The bed continues from inside the edge with its slope there.
                    let inner =
                        bed.sample(p[0] + 0.5 * s * o.inward[0], p[1] + 0.5 * s * o.inward[1]);
                    let dx = x - (p[0] + 0.5 * s * o.inward[0]);
                    let dy = y - (p[1] + 0.5 * s * o.inward[1]);
                    let bed_z = inner.z + inner.dz_dx * dx + inner.dz_dy * dy;
                    let depth = o.buffer_depth;
                    if depth <= 0.0 {
                        continue;
                    }
                    let area = if self.dim == 1 { s } else { along * s };
                    points.push(BufferPoint {
                        x,
                        y,
                        bed_z,
                        depth,
                        area,
                        vx: velocity[0],
                        vy: velocity[1],
                        boundary: k as u16,
                    });
                }
            }
        }
        // The trails, at the stage.
        for p in &self.trail {
            let k = p.boundary as usize;
            let o = &self.list[k];
            let (x, y) = (p.x, p.y);
            let bed_z = o.bed_beyond(x, y, bed, s);
            let depth = stages[k] - bed_z + o.trail_offset_m;
            if depth <= 0.0 {
                continue;
            }
            points.push(BufferPoint {
                x,
                y,
                bed_z,
                depth,
                area: p.area,
                vx: p.v[0],
                vy: p.v[1],
                boundary: k as u16,
            });
        }
        // Their images across the walls at the segments' ends.
        let own = points.len();
        for i in 0..own {
            let o = &self.list[points[i].boundary as usize];
            if o.side_walls.is_empty() {
                continue;
            }
            let p = points[i];
            for (x, y, vx, vy) in o.side_images(p.x, p.y, p.vx, p.vy, reach) {
                points.push(BufferPoint { x, y, vx, vy, ..p });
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

/// Manning's speed of uniform flow at `depth` on slope S (R as in [`normal_depth`]). None where
/// there is none (flat or adverse bed, no friction).
fn normal_speed(depth: f64, manning: f64, slope: f64, width: f64, dim: u8) -> Option<f64> {
    if manning <= 0.0 || slope <= 1e-9 || depth <= 0.0 {
        return None;
    }
    let radius = if dim == 2 {
        depth
    } else {
        width * depth / (width + 2.0 * depth)
    };
    Some(radius.powf(2.0 / 3.0) * slope.sqrt() / manning)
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

/// The walls that meet segment a–b at its ends: where the domain does not go on beyond an end
/// along the segment, a wall turns there, through the end, with its normal into the domain
/// along the segment.
fn side_walls(
    domain: &Domain,
    a: [f64; 2],
    b: [f64; 2],
    inward: [f64; 2],
    spacing: f64,
) -> Vec<([f64; 2], [f64; 2])> {
    let (tx, ty) = (b[0] - a[0], b[1] - a[1]);
    let len = (tx * tx + ty * ty).sqrt();
    if len <= 0.0 {
        return Vec::new();
    }
    let t = [tx / len, ty / len];
    let mut walls = Vec::new();
    for (end, along) in [(a, t), (b, [-t[0], -t[1]])] {
        // Just beyond the end, half a spacing inside: in the domain if the edge goes on.
        let probe = [
            end[0] - 0.5 * spacing * along[0] + 0.5 * spacing * inward[0],
            end[1] - 0.5 * spacing * along[1] + 0.5 * spacing * inward[1],
        ];
        if !domain.contains(probe[0], probe[1]) {
            walls.push((end, along));
        }
    }
    walls
}

impl Simulation {
    /// The particles as the boundaries read them. (Where `self.open` is borrowed mutably beside
    /// it, as in `from_scenario`, the view is built from the fields instead.)
    pub(crate) fn water_view(&self) -> WaterView<'_> {
        WaterView {
            x: &self.x,
            y: &self.y,
            vx: &self.vx,
            vy: &self.vy,
            mass: &self.mass,
            density: &self.density,
        }
    }

    /// The open boundaries' work between the drift and the force evaluation of a step from
    /// `t0` to `t1`: particles that left are removed and booked, outflows drain, inflows and
    /// level boundaries emit what they owe.
    pub(crate) fn apply_open_boundaries(&mut self, t0: f64, t1: f64) {
        if self.open.is_empty() {
            return;
        }
        self.truncate_ghosts();
        let n = self.n;
        let rho_w = WATER_DENSITY;
        // The outfall carries on; what is a reach beyond its edge is gone.
        let dt = t1 - t0;
        let reach_spacings = 2.0 * SEARCH_MARGIN * self.params.smoothing_ratio;
        // Per row slot of each free or trailing level edge, the water next to it: what its
        // outfall or trail moves with.
        let edge_water: Vec<Vec<Option<SlotWater>>> = self
            .open
            .list
            .iter()
            .map(|o| {
                if matches!(o.kind, Kind::Free { .. }) || o.trailing {
                    o.edge_water(
                        self.water_view(),
                        &self.exited,
                        self.open.spacing,
                        self.open.dim,
                    )
                } else {
                    Vec::new()
                }
            })
            .collect();
        {
            // Beyond a free edge the flow continues with the velocity of the water next to it
            // (zero gradient), but where the bed falls outward with friction never slower
            // outward than uniform flow at that water's depth (capped at critical): water that
            // stands or creeps at a sloping edge runs off as it would down the slope, and
            // uniform flow passes unchanged. On a flat or rising bed the edge is transmissive;
            // an overfall (a brink) lets water out at least at the critical speed.
            let dpd = self.params.density_per_depth;
            let dim = self.open.dim;
            let out = &mut self.open.outfall;
            let list = &self.open.list;
            let mut k = 0;
            while k < out.x.len() {
                let b = out.boundary[k] as usize;
                let o = &list[b];
                let slot = o.nearest_slot(o.project(out.x[k], out.y[k]).1);
                if let Some(SlotWater {
                    velocity: v,
                    density,
                }) = slot.and_then(|j| edge_water[b].get(j).copied().flatten())
                {
                    let n = o.inward;
                    let depth = density / dpd;
                    let critical = (GRAVITY * depth).sqrt();
                    // The edge's slope downhill outward is minus its slope into the domain.
                    let least = if matches!(o.kind, Kind::Free { overfall: true }) {
                        critical
                    } else {
                        normal_speed(depth, o.manning, -o.bed_slope, o.width, dim)
                            .map_or(0.0, |u| u.min(critical))
                    };
                    let inward_speed = v[0] * n[0] + v[1] * n[1];
                    // Never back into the domain: a free edge lets no water in.
                    let outward = (-inward_speed).max(least);
                    out.vx[k] = v[0] - inward_speed * n[0] - outward * n[0];
                    out.vy[k] = v[1] - inward_speed * n[1] - outward * n[1];
                }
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
        // The trails beyond level edges move with the water next to them; a point that crosses
        // back becomes water, one beyond the kernels' reach is dropped.
        let mut emissions: Vec<Seed> = Vec::new();
        // How far beyond an edge the kernels inside reach (only where an edge may trail).
        let trail_reach = if self.open.list.iter().any(|o| o.trail_allowed) {
            self.search_radius[..n]
                .iter()
                .fold(0.0, |a: f64, &b| a.max(b))
        } else {
            0.0
        };
        if !self.open.trail.is_empty() {
            let dpd = self.params.density_per_depth;
            let mut seed = Seed::default();
            let open = &mut self.open;
            let trail = &mut open.trail;
            let mut j = 0;
            while j < trail.len() {
                let p = &mut trail[j];
                let b = p.boundary as usize;
                let o = &mut open.list[b];
                let slot = o.nearest_slot(o.project(p.x, p.y).1);
                if let Some(w) = slot.and_then(|s| edge_water[b].get(s).copied().flatten()) {
                    p.v = w.velocity;
                }
                p.x += dt * p.v[0];
                p.y += dt * p.v[1];
                let (d, f) = o.project(p.x, p.y);
                if d > 0.0 {
                    let stage = match &o.kind {
                        Kind::Level { level } => series_at(level, t1),
                        _ => f64::NAN,
                    };
                    let depth = stage - self.bed.z(p.x, p.y);
                    if depth > 0.0 && self.domain.contains(p.x, p.y) {
                        let mass = dpd * depth * p.area;
                        seed.x.push(p.x);
                        seed.y.push(p.y);
                        seed.vx.push(p.v[0]);
                        seed.vy.push(p.v[1]);
                        seed.mass.push(mass);
                        seed.density.push(dpd * depth);
                        o.inflow_m3 += mass / rho_w;
                    }
                    trail.swap_remove(j);
                } else if -d > trail_reach || !OpenBoundary::alongside(f) {
                    trail.swap_remove(j);
                } else {
                    j += 1;
                }
            }
            if !seed.x.is_empty() {
                emissions.push(seed);
            }
        }
        // Particles that crossed a free or level edge: booked, and on to a free edge's outfall
        // or a level edge's trail.
        let mut keep = vec![true; n];
        let mut removed = false;
        for (i, k) in keep.iter_mut().enumerate() {
            if let Some(b) = self.exited[i] {
                *k = false;
                removed = true;
                let volume = self.mass[i] / rho_w;
                self.open.book_exit(b as usize, volume);
                if self.open.list[b as usize].trailing {
                    self.open.trail.push(TrailPoint {
                        x: self.x[i],
                        y: self.y[i],
                        v: [self.vx[i], self.vy[i]],
                        area: self.mass[i] / self.density[i],
                        boundary: b,
                    });
                    continue;
                }
                if !matches!(self.open.list[b as usize].kind, Kind::Free { .. }) {
                    // A level edge's buffer stands beyond it: the water that left is gone.
                    continue;
                }
                let below = &self.bed_under[i];
                self.open.outfall.push(OutfallPoint {
                    state: PointState {
                        x: self.x[i],
                        y: self.y[i],
                        vx: self.vx[i],
                        vy: self.vy[i],
                        mass: self.mass[i],
                        density: self.density[i],
                        smoothing_length: self.smoothing_length[i],
                        pressure: self.pressure[i],
                        bed_z: below.z,
                    },
                    bed_slope: [below.dz_dx, below.dz_dy],
                    boundary: b,
                });
            }
        }
        let spacing = self.open.spacing;
        let dim = self.open.dim;
        let dpd = self.params.density_per_depth;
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
                    velocity,
                } => {
                    let owed = series_integral(&discharge, t0, t1).max(0.0);
                    let q1 = series_at(&discharge, t1).max(0.0);
                    let (depth, _) = o.inflow_state(q1, t1, dim);
                    // Without a user velocity, an inflow into water deeper than its own depth
                    // (a subcritical inflow: its depth is the water's, not Manning's) enters at
                    // the depth of the water next to it, more slowly.
                    let depth = if velocity.is_none() {
                        depth.max(o.depth_inside(
                            &self.x,
                            &self.y,
                            &self.mass,
                            &self.density,
                            &keep,
                            dpd,
                            spacing,
                        ))
                    } else {
                        depth
                    };
                    let row_depth = depth.max(min_row_depth);
                    let speed = if row_depth > 0.0 {
                        q1 / (o.width * row_depth)
                    } else {
                        0.0
                    };
                    let gap = water_gap(o, &self.x, &self.y, &keep, spacing);
                    let o = &mut self.open.list[k];
                    o.pending_m3 += owed;
                    o.buffer_depth = row_depth;
                    o.buffer_speed = speed;
                    // When the hydrograph falls to zero, what is left goes in as one last,
                    // thinner row.
                    let e = if q1 == 0.0 {
                        o.flush(row_depth, spacing, dim, gap)
                    } else {
                        o.emit_from_buffer(row_depth, speed, spacing, dim, gap)
                    };
                    if let Some(e) = e {
                        emissions.push(e);
                    }
                }
                Kind::Level { level } => {
                    let stage = series_at(&level, t1);
                    let gate_depth = (stage - o.bed_z).max(0.0);
                    let mut edge = o.level_edge_water(
                        stage,
                        self.water_view(),
                        &keep,
                        &self.bed,
                        dpd,
                        spacing,
                        dim,
                        self.open.lattice_sum,
                    );
                    let o = &mut self.open.list[k];
                    o.choose_buffer(k, &edge, dim, &mut self.open.trail);
                    if o.trailing && edge.iter().any(Option::is_some) {
                        o.edge_water.clear();
                        o.buffer_depth = 0.0;
                        o.pending_m3 = 0.0;
                        let start = TrailStart {
                            stage,
                            bed: &self.bed,
                            spacing,
                            dim,
                            lattice_sum: self.open.lattice_sum,
                            reach: trail_reach,
                        };
                        o.refill_trail(k, &edge, &start, &mut self.open.trail);
                        continue;
                    }
                    if edge.iter().any(Option::is_some) {
                        // The buffer continues the water nearest the edge, at the stage's
                        // depth: where that water has moved a spacing in, the buffer's first
                        // point has crossed the segment and becomes water.
                        o.buffer_depth = 0.0;
                        o.pending_m3 = 0.0;
                        let mut seed = Seed::default();
                        for e in edge.iter_mut().flatten() {
                            let lattice_sum = self.open.lattice_sum;
                            let Some(c) = o
                                .buffer_column(e, stage, &self.bed, spacing, dim, lattice_sum)
                                .next()
                            else {
                                continue;
                            };
                            let first = e.d - c.back;
                            if first >= 0.0 && o.moves_in(e.vx, e.vy) {
                                seed.x.push(c.x);
                                seed.y.push(c.y);
                                seed.vx.push(e.vx);
                                seed.vy.push(e.vy);
                                seed.mass.push(e.mass);
                                seed.density.push(dpd * c.depth);
                                o.inflow_m3 += e.mass / rho_w;
                                *e = EdgeWater {
                                    x: c.x,
                                    y: c.y,
                                    d: first,
                                    spacing: c.spacing,
                                    ..*e
                                };
                            }
                        }
                        o.edge_water = edge;
                        if !seed.x.is_empty() {
                            emissions.push(seed);
                        }
                        continue;
                    }
                    o.edge_water.clear();
                    // Onto a dry bed: the dam-break state at a gate, d = 4/9 d_B at
                    // u = 2/3 √(g d_B), emitted from a buffer as for an inflow.
                    let (depth, speed) = (
                        4.0 / 9.0 * gate_depth,
                        2.0 / 3.0 * (GRAVITY * gate_depth).sqrt(),
                    );
                    o.buffer_depth = depth;
                    o.buffer_speed = speed;
                    let row_volume = depth * spacing * o.width;
                    if row_volume <= 0.0 {
                        o.pending_m3 = 0.0;
                        continue;
                    }
                    o.pending_m3 += row_volume * speed * dt / spacing;
                    let gap = water_gap(o, &self.x, &self.y, &keep, spacing);
                    let o = &mut self.open.list[k];
                    if let Some(e) = o.emit_from_buffer(depth, speed, spacing, dim, gap) {
                        emissions.push(e);
                    }
                }
                Kind::Free { .. } => {}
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

/// What a trail is continued with (see [`OpenBoundary::refill_trail`]).
struct TrailStart<'a> {
    stage: f64,
    bed: &'a crate::bed::BedSurface,
    spacing: f64,
    dim: u8,
    lattice_sum: f64,
    /// How far beyond the edge the kernels inside reach.
    reach: f64,
}

impl OpenBoundary {
    /// Trail or columns for a level edge (a trail only in 2D), from the Froude number of the
    /// water next to it across the edge (its mean outward one to start a trail, its mean
    /// absolute one to end it); the trail of one that goes back to columns is dropped.
    fn choose_buffer(
        &mut self,
        k: usize,
        edge: &[Option<EdgeWater>],
        dim: u8,
        trail: &mut Vec<TrailPoint>,
    ) {
        if dim != 2 || !self.trail_allowed {
            return;
        }
        let (mut outward, mut across, mut count) = (0.0, 0.0, 0);
        for e in edge.iter().flatten() {
            if e.gate_depth > 0.0 {
                let u = -(e.vx * self.inward[0] + e.vy * self.inward[1]);
                let c = (GRAVITY * e.gate_depth).sqrt();
                outward += u / c;
                across += u.abs() / c;
                count += 1;
            }
        }
        if count == 0 {
            return;
        }
        let (outward, across) = (outward / count as f64, across / count as f64);
        if self.trailing && across > TRAIL_OFF {
            self.trailing = false;
            trail.retain(|p| p.boundary as usize != k);
        } else if !self.trailing && (TRAIL_ON.0..=TRAIL_ON.1).contains(&outward) {
            self.trailing = true;
        }
    }

    /// Continue each row slot's trail outward to the kernels' reach at the stage: beyond its
    /// outermost point at that point's spacing, or, where the slot has none, as the columns
    /// start behind the water nearest the edge (never inside the domain).
    fn refill_trail(
        &self,
        k: usize,
        edge: &[Option<EdgeWater>],
        start: &TrailStart<'_>,
        trail: &mut Vec<TrailPoint>,
    ) {
        let along = self.slot_width(start.dim);
        // Per slot: the outermost point's distance into the domain, area and velocity.
        let mut outer: Vec<Option<(f64, f64, [f64; 2])>> = vec![None; self.row.len()];
        for p in trail.iter().filter(|p| p.boundary as usize == k) {
            let (d, f) = self.project(p.x, p.y);
            let Some(slot) = self.nearest_slot(f) else {
                continue;
            };
            if outer[slot].is_none_or(|o| d < o.0) {
                outer[slot] = Some((d, p.area, p.v));
            }
        }
        let point = |x, y, v, area| TrailPoint {
            x,
            y,
            v,
            area,
            boundary: k as u16,
        };
        for (slot, e) in edge.iter().enumerate() {
            let Some(e) = e else { continue };
            if e.gate_depth <= 0.0 {
                continue;
            }
            match outer[slot] {
                None => {
                    let column = self.buffer_column(
                        e,
                        start.stage,
                        start.bed,
                        start.spacing,
                        start.dim,
                        start.lattice_sum,
                    );
                    for c in column {
                        let d = e.d - c.back;
                        if d <= -start.reach {
                            break;
                        }
                        if d < 0.0 {
                            let area = e.mass / (e.density_per_depth * c.depth);
                            trail.push(point(c.x, c.y, [e.vx, e.vy], area));
                        }
                    }
                }
                Some((d_outer, area, velocity)) => {
                    let step = area / along;
                    let p = self.row[slot];
                    let mut d = d_outer - step;
                    while d > -start.reach {
                        let (x, y) = (p[0] + d * self.inward[0], p[1] + d * self.inward[1]);
                        trail.push(point(x, y, velocity, area));
                        d -= step;
                    }
                }
            }
        }
    }

    /// The bed beyond the edge at (x, y): continued from half a spacing inside it, on the
    /// point's line across the edge, with the slope there.
    fn bed_beyond(&self, x: f64, y: f64, bed: &crate::bed::BedSurface, spacing: f64) -> f64 {
        let (d, _) = self.project(x, y);
        let step = 0.5 * spacing - d;
        let (ix, iy) = (x + step * self.inward[0], y + step * self.inward[1]);
        let inner = bed.sample(ix, iy);
        inner.z + inner.dz_dx * (x - ix) + inner.dz_dy * (y - iy)
    }
}

impl OpenBoundary {
    /// Mean depth of the water within two spacings of the segment (volume-weighted; 0 if none).
    #[allow(clippy::too_many_arguments)]
    fn depth_inside(
        &self,
        x: &[f64],
        y: &[f64],
        mass: &[f64],
        density: &[f64],
        keep: &[bool],
        density_per_depth: f64,
        spacing: f64,
    ) -> f64 {
        let (mut volume, mut depth_sum) = (0.0, 0.0);
        for (i, &kept) in keep.iter().enumerate() {
            let (d, f) = self.project(x[i], y[i]);
            if kept && (0.0..=2.0 * spacing).contains(&d) && OpenBoundary::alongside(f) {
                let v = mass[i] / density[i];
                volume += v;
                depth_sum += v * density[i] / density_per_depth;
            }
        }
        if volume > 0.0 {
            depth_sum / volume
        } else {
            0.0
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
    /// The points of a level edge's buffer behind the water `e` nearest the edge, outward
    /// from it and without end (the caller stops at its reach): each stands at the stage with
    /// `e`'s mass, so its spacing across the edge is that mass at its own depth, times the
    /// lattice sum (a regular lattice of mass m and spacing s has the SPH density
    /// `lattice_sum` x m / s, not m / s: without the factor the water next to a 1D edge took a
    /// depth 0.18 % above the stage, and an M1 backwater stood as if the stage were held 6–12
    /// mm high: Table 5's Error d at 100 m 5.2e-3, now 2.7e-3). Beyond the edge the bed goes on with its slope inside, so on a sloping bed
    /// the points' depths, and their spacings, change outward; one spacing for all (the depth
    /// at the edge) made the buffer as shallow as the edge throughout, and the water next to
    /// it stood low (a lake against its own level on a 1 % slope drained 1.5 % of its volume).
    /// Stops where the stage is below the bed.
    fn buffer_column<'a>(
        &'a self,
        e: &'a EdgeWater,
        stage: f64,
        bed: &'a crate::bed::BedSurface,
        spacing: f64,
        dim: u8,
        lattice_sum: f64,
    ) -> impl Iterator<Item = BufferColumnPoint> + 'a {
        let along = self.slot_width(dim);
        let at = move |back: f64| {
            let (x, y) = (e.x - back * self.inward[0], e.y - back * self.inward[1]);
            // The bed continues from inside the edge with its slope there.
            let beyond = back - e.d;
            let (ix, iy) = (
                x + (beyond + 0.5 * spacing) * self.inward[0],
                y + (beyond + 0.5 * spacing) * self.inward[1],
            );
            let inner = bed.sample(ix, iy);
            let bed_z = inner.z + inner.dz_dx * (x - ix) + inner.dz_dy * (y - iy);
            (x, y, bed_z, stage - bed_z)
        };
        // The spacing across the edge of `e`'s mass standing at `depth`.
        let spacing_at =
            move |depth: f64| lattice_sum * e.mass / (e.density_per_depth * depth * along);
        // The far side of the previous point (first: of `e` itself).
        let mut side = 0.5 * e.spacing;
        std::iter::from_fn(move || {
            // Centre and depth found together (two passes: the bed is linear there).
            // First guess: the spacing at the stage's depth at the slot.
            let mut point_spacing = spacing_at(e.gate_depth);
            let mut point = at(side + 0.5 * point_spacing);
            for _ in 0..2 {
                if point.3 <= 0.0 {
                    return None;
                }
                point_spacing = spacing_at(point.3);
                point = at(side + 0.5 * point_spacing);
            }
            if point.3 <= 0.0 {
                return None;
            }
            let back = side + 0.5 * point_spacing;
            side = back + 0.5 * point_spacing;
            let (x, y, bed_z, depth) = point;
            Some(BufferColumnPoint {
                back,
                x,
                y,
                bed_z,
                depth,
                spacing: point_spacing,
            })
        })
    }

    /// A level edge's slots: per row slot, the water nearest the edge (`nearest_per_slot`)
    /// (None where there is none, or where the stage is below the bed), with what its buffer
    /// needs to continue it at the stage.
    #[allow(clippy::too_many_arguments)]
    fn level_edge_water(
        &self,
        stage: f64,
        water: WaterView<'_>,
        keep: &[bool],
        bed: &crate::bed::BedSurface,
        dpd: f64,
        spacing: f64,
        dim: u8,
        lattice_sum: f64,
    ) -> Vec<Option<EdgeWater>> {
        let along = self.slot_width(dim);
        let nearest = self.nearest_per_slot(water, f64::NEG_INFINITY, spacing, dim, |i| keep[i]);
        let mut edge: Vec<Option<EdgeWater>> = vec![None; self.row.len()];
        for (slot, near) in nearest.into_iter().enumerate() {
            let Some((i, d)) = near else { continue };
            let p = self.row[slot];
            let inner = [
                p[0] + 0.5 * spacing * self.inward[0],
                p[1] + 0.5 * spacing * self.inward[1],
            ];
            let gate_depth = (stage - bed.z(inner[0], inner[1])).max(0.0);
            if gate_depth <= 0.0 {
                continue;
            }
            let (m, rho) = (water.mass[i], water.density[i]);
            let (vx, vy) = (water.vx[i], water.vy[i]);
            // Where the water moves in, the buffer's points become water: their mass grows
            // toward that of a particle at the stage's depth and the nominal spacing (the mass
            // `buffer_column` spaces at exactly the nominal spacing at the slot), by at
            // most `BUFFER_MASS_GROWTH` a point, so water that starts thin (a shoreline at the
            // edge) does not enter as ever more, ever lighter particles. Where it leaves, the
            // buffer only continues it, with its own mass.
            let buffer_mass = if self.moves_in(vx, vy) {
                let nominal = dpd * gate_depth * along * spacing / lattice_sum;
                m.max(nominal.min(BUFFER_MASS_GROWTH * m))
            } else {
                m
            };
            // On the slot's line across the edge: the buffer's points keep the slots' spacing
            // along it whichever particle is nearest.
            edge[slot] = Some(EdgeWater {
                x: p[0] + d * self.inward[0],
                y: p[1] + d * self.inward[1],
                d,
                mass: buffer_mass,
                vx,
                vy,
                spacing: m / (rho * along),
                gate_depth,
                density_per_depth: dpd,
            });
        }
        edge
    }

    /// The mirror images across the walls at the segment's ends of a point beyond the edge
    /// within `reach` of them: (x, y, vx, vy) each.
    pub(crate) fn side_images(
        &self,
        x: f64,
        y: f64,
        vx: f64,
        vy: f64,
        reach: f64,
    ) -> impl Iterator<Item = (f64, f64, f64, f64)> + '_ {
        self.side_walls.iter().filter_map(move |&(p, n)| {
            let d = (x - p[0]) * n[0] + (y - p[1]) * n[1];
            let vn = vx * n[0] + vy * n[1];
            (d >= 0.0 && d < reach).then(|| {
                (
                    x - 2.0 * d * n[0],
                    y - 2.0 * d * n[1],
                    vx - 2.0 * vn * n[0],
                    vy - 2.0 * vn * n[1],
                )
            })
        })
    }

    /// The width of the segment each row slot stands for (1D: 1, the width is in the density).
    fn slot_width(&self, dim: u8) -> f64 {
        if dim == 1 {
            1.0
        } else {
            self.width / self.row.len().max(1) as f64
        }
    }

    /// Whether a velocity points into the domain across the segment: where the water next to a
    /// level edge does, its buffer's points become water (and their mass grows toward the
    /// stage's, `level_edge_water`).
    fn moves_in(&self, vx: f64, vy: f64) -> bool {
        vx * self.inward[0] + vy * self.inward[1] > 0.0
    }

    /// The row slot nearest a foot `f` along the segment (a fraction from `project`).
    fn nearest_slot(&self, f: f64) -> Option<usize> {
        (0..self.slot_f.len()).min_by(|&a, &b| {
            (self.slot_f[a] - f)
                .abs()
                .total_cmp(&(self.slot_f[b] - f).abs())
        })
    }

    /// Per row slot, the velocity and density of the particle nearest the segment
    /// (`nearest_per_slot`; None where there is none), among those that did not leave this step.
    fn edge_water(
        &self,
        water: WaterView<'_>,
        exited: &[Option<u16>],
        spacing: f64,
        dim: u8,
    ) -> Vec<Option<SlotWater>> {
        self.nearest_per_slot(water, 0.0, spacing, dim, |i| exited[i].is_none())
            .into_iter()
            .map(|n| {
                n.map(|(i, _)| SlotWater {
                    velocity: [water.vx[i], water.vy[i]],
                    density: water.density[i],
                })
            })
            .collect()
    }

    /// Per row slot, the particle nearest the segment (its index and distance d into the
    /// domain) among those `include`d with `closest <= d`, on the segment, and within two of
    /// its own spacings across the edge (mass over density and slot width), at least two
    /// nominal ones. (Water that speeds up towards an edge spreads out: M2's stood 2.8 nominal
    /// spacings apart at its control, and a window of two nominal spacings found none there
    /// half the time, so the level edge stood a dry bed's buffer, the gate at 4/9 of the
    /// stage.)
    fn nearest_per_slot(
        &self,
        water: WaterView<'_>,
        closest: f64,
        spacing: f64,
        dim: u8,
        include: impl Fn(usize) -> bool,
    ) -> Vec<Option<(usize, f64)>> {
        let along = self.slot_width(dim);
        let mut nearest: Vec<Option<(usize, f64)>> = vec![None; self.slot_f.len()];
        for i in 0..water.x.len() {
            if !include(i) {
                continue;
            }
            let (d, f) = self.project(water.x[i], water.y[i]);
            let own_spacing = || water.mass[i] / (water.density[i] * along);
            if !(closest <= d && d <= 2.0 * spacing.max(own_spacing()) && Self::alongside(f)) {
                continue;
            }
            let Some(slot) = self.nearest_slot(f) else {
                continue;
            };
            if nearest[slot].is_none_or(|(_, dn)| d < dn) {
                nearest[slot] = Some((i, d));
            }
        }
        nearest
    }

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

    /// The buffer's rows that have reached the segment: whole rows owed, on the buffer's
    /// lattice (the newest what is left of a row past the segment, as a fraction of a spacing),
    /// as long as the oldest stays half a spacing short of the water inside.
    fn emit_from_buffer(
        &mut self,
        row_depth: f64,
        speed: f64,
        spacing: f64,
        dim: u8,
        gap: f64,
    ) -> Option<Seed> {
        let row_volume = row_depth * spacing * self.width;
        if self.row.is_empty() || row_volume <= 0.0 || self.pending_m3 < row_volume {
            return None;
        }
        let phase = self.pending_m3 / row_volume;
        let whole = (phase.floor() as usize).min(MAX_ROWS_PER_STEP);
        let newest = (phase - whole as f64).min(1.0) * spacing;
        let room = if gap.is_finite() {
            let free = gap - 0.5 * spacing - newest;
            if free < 0.0 {
                return None;
            }
            (free / spacing).floor() as usize + 1
        } else {
            whole
        };
        let rows = whole.min(room);
        self.pending_m3 -= rows as f64 * row_volume;
        Some(self.rows_seed(&vec![row_volume; rows], newest, speed, spacing, dim))
    }

    /// What is owed, less than a row, as one thinner row at rest half a spacing in (or halfway
    /// to the water inside where that is nearer, but not nearer the edge than a fifth of a
    /// spacing).
    fn flush(&mut self, row_depth: f64, spacing: f64, dim: u8, gap: f64) -> Option<Seed> {
        let whole = self.emit_from_buffer(row_depth, 0.0, spacing, dim, gap);
        if whole.is_some() || self.row.is_empty() || self.pending_m3 <= 0.0 {
            return whole;
        }
        let newest = (0.5 * spacing).min(0.5 * gap);
        if newest < 0.2 * spacing {
            return None;
        }
        let volume = std::mem::take(&mut self.pending_m3);
        Some(self.rows_seed(&[volume], newest, 0.0, spacing, dim))
    }

    /// Rows of the given volumes, the newest `newest` inside the segment, older ones a spacing
    /// further in each, moving inward at `speed`; booked as inflow.
    fn rows_seed(
        &mut self,
        volumes: &[f64],
        newest: f64,
        speed: f64,
        spacing: f64,
        dim: u8,
    ) -> Seed {
        let k = self.row.len();
        let along = self.slot_width(dim);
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
        e
    }
}

impl Simulation {
    /// Feed each trail's depth back from the depth read on its segment: the trail stands at
    /// the stage plus an offset that the reading's departure from the stage integrates over a
    /// few wave crossings of a kernel (the water next to the edge, not in lanes, reads a trail
    /// at the stage a little off it).
    pub(crate) fn read_trailing_edges(&mut self, dt: f64) {
        if self.open.trail.is_empty() {
            return;
        }
        for k in 0..self.open.list.len() {
            let o = &self.open.list[k];
            if !o.trailing {
                continue;
            }
            let stage = self.stage[k];
            let (mut read, mut want, mut count) = (0.0, 0.0, 0);
            for p in &o.row {
                let gate = stage - self.bed.z(p[0], p[1]);
                if gate <= 0.0 {
                    continue;
                }
                if let Some((depth, _, _)) = crate::observe::interpolate(self, p[0], p[1]) {
                    read += depth;
                    want += gate;
                    count += 1;
                }
            }
            if count == 0 {
                continue;
            }
            let (read, want) = (read / count as f64, want / count as f64);
            let h = self.params.smoothing_ratio * self.open.spacing;
            let tau = TRAIL_FEEDBACK_CROSSINGS * 2.0 * h / (GRAVITY * want).sqrt();
            let o = &mut self.open.list[k];
            o.trail_offset_m = (o.trail_offset_m + dt / tau * (want - read))
                .clamp(-TRAIL_OFFSET_LIMIT * want, TRAIL_OFFSET_LIMIT * want);
        }
    }
}

/// The trail's feedback integrates over this many wave crossings of a kernel's support.
const TRAIL_FEEDBACK_CROSSINGS: f64 = 10.0;
/// The trail's offset stays within this fraction of the stage's depth.
const TRAIL_OFFSET_LIMIT: f64 = 0.2;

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
            kind: Kind::Free { overfall: false },
            a: [0.0, 0.0],
            b: [0.0, 10.0],
            inward: [1.0, 0.0],
            width: 10.0,
            row: (0..5).map(|j| [0.0, 1.0 + 2.0 * j as f64]).collect(),
            slot_f: Vec::new(),
            side_walls: Vec::new(),
            bed_z: 0.0,
            bed_slope: 0.0,
            manning: 0.0,
            pending_m3: 7.3,
            buffer_depth: 0.0,
            buffer_speed: 0.0,
            edge_water: Vec::new(),
            trailing: false,
            trail_allowed: false,
            trail_offset_m: 0.0,
            inflow_m3: 0.0,
            outflow_m3: 0.0,
        };
        // Rows of 0.1 m x 2 m x 10 m = 2 m³: three rows have crossed the segment, on the
        // buffer's lattice: the newest 0.65 of a spacing in (1.3 m), the others 2 m further each;
        // 1.3 m³ stays owed.
        let e = o.emit_from_buffer(0.1, 1.0, 2.0, 2, f64::INFINITY).unwrap();
        assert_eq!(e.x.len(), 15);
        let mut xs: Vec<f64> = e.x.clone();
        xs.sort_by(f64::total_cmp);
        xs.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        assert_eq!(xs.len(), 3);
        for (x, expected) in xs.iter().zip([1.3, 3.3, 5.3]) {
            assert!((x - expected).abs() < 1e-9, "{x}");
        }
        assert!((o.pending_m3 - 1.3).abs() < 1e-12);
        // Water close to the segment: only the rows that keep half a spacing from it.
        o.pending_m3 = 7.3;
        let e = o.emit_from_buffer(0.1, 1.0, 2.0, 2, 4.0).unwrap();
        assert_eq!(e.x.len(), 5);
        o.pending_m3 = 1.3;
        // The hydrograph has ended: what is left goes in as one thinner row.
        let e = o.flush(0.1, 2.0, 2, f64::INFINITY).unwrap();
        assert_eq!(e.x.len(), 5);
        assert_eq!(o.pending_m3, 0.0);
        // Density of a full row: ρw d.
        let e = {
            o.pending_m3 = 2.0;
            o.emit_from_buffer(0.1, 1.0, 2.0, 2, f64::INFINITY).unwrap()
        };
        assert!((e.density[0] - 100.0).abs() < 1e-9);
    }
}
