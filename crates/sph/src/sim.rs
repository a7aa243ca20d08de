//! The particle state and one time step of SPH-SWE.
//!
//! State is a struct of arrays. Indices `0..n` are the fluid particles; after them, for the
//! duration of a step, come the ghost particles mirrored across walls. Every parallel loop is a
//! per-particle gather over its neighbour list: no locks, no atomics.
//!
//! Time stepping is kick–drift–kick (velocity Verlet): one force evaluation per step, second
//! order, variable step. Friction is applied point-implicitly inside each half kick, so it can
//! slow a particle to rest but never reverse it.

use crate::bed::{BedSample, BedSurface};
use crate::boundaries::{OpenBoundaries, PointState};
use crate::kernel::{
    gradient_factor_lanes, unit_w_of, Kernel, Shape, CUBIC_SPLINE, WENDLAND_1D, WENDLAND_2D,
};
use crate::lanes::{self, LANES};
use crate::neighbours::{CellGrid, NeighbourLists, PointIndex, SupportCover, CHUNK};
use crate::walls::{Domain, Mirror, Walls, MAX_GHOSTS_PER_PARTICLE};
use floodsph_results::PassWall;
use floodsph_scenario::{KernelShape, ManningField, Prepared, Stabilization};
use rayon::prelude::*;
use std::time::Instant;
use wide::f64x4;

pub const GRAVITY: f64 = 9.81;
pub const WATER_DENSITY: f64 = 1000.0;

/// Smoothing lengths may grow to this multiple of their initial value (thin water at fronts).
pub(crate) const MAX_SMOOTHING_GROWTH: f64 = 25.0;
/// The cell grids, the ghosts and the wide neighbour lists cover this multiple of the
/// predicted smoothing length (the narrow lists: [`NARROW_SEARCH_MARGIN`]).
pub(crate) const SEARCH_MARGIN: f64 = 1.2;
/// The lists are first built for this multiple, which nearly every particle's smoothing
/// length stays within (it departs from the continuity prediction by a second-order amount);
/// a step in which one does not is redone at [`SEARCH_MARGIN`] (see `evaluate`). The cell
/// grids are built for the wide margin either way, so the narrow lists are the wide ones less
/// pairs beyond every support, in the same order: the results are the same bits.
const NARROW_SEARCH_MARGIN: f64 = 1.05;
/// After a redone step, the lists stay wide for this many steps (a scene whose fronts keep
/// outgrowing the narrow margin would otherwise redo most steps).
const WIDE_SEARCH_STEPS: u32 = 20;
/// Newton–Raphson tolerance on |R| / ρ for the density, and its iteration cap. The density is
/// always the exact sum at the h it ends at; the tolerance bounds how far h is from
/// (constant / ρ̃)^(1/D): 1e-6 / D relatively, orders below the scheme's own errors. At 1e-8
/// the continuity prediction's residual (1e-7 to 1e-6) cost most particles a second sum over
/// their pairs (BENCHMARKS.md, session 24).
const DENSITY_TOLERANCE: f64 = 1e-6;
const DENSITY_MAX_ITERATIONS: usize = 30;
/// The grad-h factor Ω̃ (Ω where the masses are equal) is kept in this range: near-isolated
/// particles have no meaningful one.
const OMEGA_RANGE: (f64, f64) = (0.5, 2.0);
/// Artificial-viscosity coefficient α_v.
const ARTIFICIAL_VISCOSITY: f64 = 2.0;
/// The rate, in units of c / h (c the signal speed), at which a still edge particle's
/// velocity relaxes towards its neighbours' kernel mean (see `ForceInputs::edge_relaxation`).
/// Below 2 a lake at rest on a 5 % bank was still unstable (at 1, 2e-2 m/s within 300 s);
/// at 2, 3 and 4 Thacker's 2D centre velocity error was 5.19, 4.57 and 4.05 % (bound 5).
const EDGE_RELAXATION: f64 = 4.0;
/// The edge relaxation is left out where the bed is steeper than this (|∇b|² above it).
const EDGE_RELAXATION_MAX_SLOPE2: f64 = 1.0;
/// A particle's smoothing length may not fall below this fraction of the smallest h among the
/// much heavier neighbours whose support covers it (see `update_smoothing_floor`).
const SMOOTHING_FLOOR_FRACTION: f64 = 0.5;
/// "Much heavier": more than this multiple of the particle's mass. A film particle swept into
/// a bore (a 1e-6 m sheet meeting 1 m of water) takes the bore's density, and its h =
/// (h^D ρ)/ρ, tied to its own mass, would shrink with the mass ratio (1D: h ∝ m/ρ), and the
/// time step with it. Below this ratio the particles' own h is left alone: among particles
/// of comparable mass (the lattice of any one water region, or regions within a factor 200
/// of each other: a Stoker bore onto a tenth of the depth) the floor never applies, and
/// they keep the variable-h formulation exactly.
const HEAVY_NEIGHBOUR_MASS_RATIO: f64 = 200.0;

/// Physical and numerical constants of a run.
#[derive(Debug, Clone)]
pub struct Params {
    pub dim: u8,
    /// Mass per unit "density": ρw in 2D (density = ρw d), ρw · width in 1D (density = ρw A).
    pub density_per_depth: f64,
    pub channel_width_m: f64,
    pub cfl: f64,
    pub smoothing_ratio: f64,
    pub min_friction_depth_m: f64,
    pub stabilization: Stabilization,
    pub kernel: KernelShape,
    pub spacing_m: f64,
    pub max_smoothing_length: f64,
    /// The lattice-shear correction's coefficient c (0: off; see `Simulation::compute_shear`).
    pub shear_correction: f64,
    /// The lattice-shear stiffness's coefficient c (0: off; see
    /// `Simulation::compute_shear_stiffness`).
    pub shear_stiffness: f64,
}

/// The particles and everything one step needs.
pub struct Simulation {
    pub(crate) params: Params,
    kernel: Kernel,
    /// The pressure term g / (2 ρw Ω) of water on a regular lattice at the initial smoothing
    /// ratio: the buffers beyond inflow and level edges stand on such lattices, and must push
    /// as the water they continue does (Ω is 1.02 in 1D and 0.99 in 2D at h = 1.2 spacings;
    /// taken as 1, a level edge held the water inside about 1 % deep in 1D).
    buffer_pressure: f64,
    pub(crate) bed: BedSurface,
    manning: ManningField,
    pub(crate) domain: Domain,
    pub(crate) walls: Walls,
    /// The open boundaries and their volume books.
    pub(crate) open: OpenBoundaries,
    /// Stage of each level boundary at the time the forces are evaluated (NaN for others).
    pub(crate) stage: Vec<f64>,
    /// The open boundary each fluid particle left through in this step's drift.
    pub(crate) exited: Vec<Option<u16>>,
    /// Identity of the next particle created.
    next_id: u32,
    /// Number of fluid particles (the rest, up to `x.len()`, are ghosts).
    pub(crate) n: usize,
    // Every point, fluid then ghosts.
    pub(crate) x: Vec<f64>,
    pub(crate) y: Vec<f64>,
    /// Velocity the forces are evaluated with (the predicted end-of-step velocity).
    ux: Vec<f64>,
    uy: Vec<f64>,
    pub(crate) mass: Vec<f64>,
    pub(crate) density: Vec<f64>,
    pub(crate) smoothing_length: Vec<f64>,
    /// h^D ρ̃ of each fluid particle, constant in time: h = (constant / ρ̃)^(1/D), so h follows
    /// the smoothing density ρ̃_i = Σ_j min(m_i, m_j) W_ij from its initial value h0 =
    /// smoothing_ratio x spacing. ρ̃ is the density where no neighbour is heavier, and m_i times
    /// the number density among heavier ones: a light particle among heavy ones keeps the
    /// spacing's h (from its own mass density its h shrank until it lost touch and the light
    /// particles paired up), and a heavy one among light ones keeps its own mass's.
    smoothing_constant: Vec<f64>,
    /// Lower bound on each fluid particle's h for the next density pass, set by its much
    /// heavier neighbours at the end of the last step (0: none; see `update_smoothing_floor`).
    smoothing_floor: Vec<f64>,
    /// The pressure weight P = g / (2 ρ* Ω̃) of each point on its own kernel's gradient; the
    /// grad-h term g ψ̃ / 2ρ* = g / 2ρ* − P (ψ̃ = 1 − 1/Ω̃) is what the weight takes back where a
    /// neighbour is heavier: see `ForceInputs::at_with`. Ω̃ = α̃ / (α̃ − α + D ρ) with
    /// α = −Σ m r ∂W/∂r and α̃ the same with the masses min(m_i, m_j): the Ω = α / (D ρ) of the
    /// mass density where no neighbour is heavier.
    pub(crate) pressure: Vec<f64>,
    /// What the gradient and force passes read of each point (fluid and ghost), packed, after
    /// the density (see [`PairPoint`]).
    pair_points: Vec<PairPoint>,
    /// Velocity gradients, row-major [∂u/∂x, ∂u/∂y, ∂v/∂x, ∂v/∂y].
    velocity_gradient: Vec<[f64; 4]>,
    /// The lattice-shear correction, per point (all three empty when it is off; rebuilt every
    /// step, see `compute_shear`): D and its sums,
    shear: Vec<ShearPoint>,
    /// H = (σ/h²) 2 m ρ f′(|D̄|²) D̄ / T, the adjoint's input,
    shear_h: Vec<[f64; 2]>,
    /// and what the force pass reads.
    shear_terms: Vec<ShearTerms>,
    /// The lattice-shear stiffness, per point (all three empty when it is off; rebuilt every
    /// step, see `compute_shear_stiffness`): the kernel's first moment M, curl M (then the
    /// weight 2 c (g / 2ρ*) m ρ curl M), and Q = ∂E/∂M, what the force pass reads;
    stiffness_moment: Vec<[f64; 2]>,
    stiffness_curl: Vec<f64>,
    stiffness_q: Vec<[f64; 2]>,
    /// and its energy at the last evaluation (J).
    stiffness_energy_j: f64,
    /// R^{4/3} of each fluid particle for the friction (R the hydraulic radius), and whether
    /// it still matches the densities and the particles (see `update_friction_radius`).
    friction_radius_power: Vec<f64>,
    friction_radius_valid: bool,
    /// Search radius 2 H of each point for this step, at the wide margin: the cell grids and
    /// the ghosts are built for it.
    pub(crate) search_radius: Vec<f64>,
    /// The radius the lists and the density's limit on h use: the narrow margin's, or
    /// `search_radius` while the lists are wide (see [`NARROW_SEARCH_MARGIN`]).
    list_radius: Vec<f64>,
    /// Steps left with wide lists.
    pub(crate) wide_search_steps: u32,
    /// Wall time of each pass so far (the extent grids' and outputs' are the caller's).
    pub(crate) pass_wall: PassWall,
    /// The continuity prediction of the fluid particles' density (the density pass's warm
    /// start), kept for a redone density pass.
    warm_density: Vec<f64>,
    /// Steps whose density pass was redone with wide lists.
    pub(crate) widened_steps: u64,
    /// Whether the lists hold only the force pairs, as the gradient pass leaves them (MUSCL);
    /// the force pass then tests no pair.
    lists_pruned: bool,
    /// Bed elevation under each point (a ghost carries its source's, so the mirrored surface is
    /// level with the real one).
    pub(crate) bed_z: Vec<f64>,
    /// The bed under each fluid particle (elevation, slope, curvature), sampled once per step.
    pub(crate) bed_under: Vec<BedSample>,
    /// The bed the force pass balances the depth against (every point): b_i plus the kernel
    /// average of the bed's departure from what its slopes predict (see `complete_force_bed`).
    force_bed: Vec<f64>,
    /// Bed slope of every fluid particle and ghost, for the departures (`complete_force_bed`).
    bed_slope: Vec<[f64; 2]>,
    // Fluid particles only.
    pub(crate) vx: Vec<f64>,
    pub(crate) vy: Vec<f64>,
    pub(crate) ax: Vec<f64>,
    ay: Vec<f64>,
    /// dρ̃/dt from the last force pass, with h following ρ̃: the next step's warm start for
    /// the density's Newton–Raphson (see `compute_density`).
    smoothing_rate: Vec<f64>,
    /// Dρ̃ / α̃ of each fluid particle from this step's density pass, which turns the rate of
    /// Σ min(m_i, m_j) W at fixed h into dρ̃/dt (1 where h is pinned at a limit).
    smoothing_rate_factor: Vec<f64>,
    /// ρ̃ = constant / h^D a step before the current one (0: none yet), and that step's Δt.
    previous_smoothing: Vec<f64>,
    previous_dt: f64,
    /// Stable particle identity (its index at creation), carried through reordering.
    pub(crate) id: Vec<u32>,
    // Ghosts: source particle and mirror.
    pub(crate) ghost_source: Vec<u32>,
    ghost_mirror: Vec<Mirror>,
    /// Sorting grid of the fluid particles.
    sort_grid: CellGrid,
    /// Index of every point (fluid and ghost) for the neighbour lists and the observers.
    pub(crate) cells: PointIndex,
    lists: NeighbourLists,
    /// Reused buffers (reordering, the typical radius): no allocation per step once grown.
    scratch_f64: Vec<f64>,
    scratch_u32: Vec<u32>,
    /// Ghosts found per block of particles (reused).
    ghost_blocks: Vec<Vec<(u32, Mirror)>>,
    /// Where the supports reach beyond the walls, for the ghosts to keep (see `add_ghosts`).
    support_cover: SupportCover,
    pub(crate) t: f64,
    pub(crate) steps: u64,
    /// Steps reflected at a wall (the particle would otherwise have crossed it).
    pub wall_reflections: u64,
}

/// New particles (the initial lattice, or a row an inflow emits): positions, velocities, masses
/// and first guesses of their densities.
#[derive(Default)]
pub(crate) struct Seed {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    pub mass: Vec<f64>,
    pub density: Vec<f64>,
}

/// A particle inside a regular lattice of unit spacing and unit mass with h = `ratio`
/// (scale-free: any spacing gives the same): its SPH density Σ_j W (the lattice sum, 1 for an
/// exact quadrature) and its grad-h factor Ω = α / (D ρ).
fn lattice_sums(kernel: &Kernel, dim: u8, ratio: f64) -> (f64, f64) {
    let reach = (2.0 * ratio).ceil() as i32;
    let (mut sum, mut alpha) = (0.0, 0.0);
    let cross = if dim == 1 { 0..=0 } else { -reach..=reach };
    for i in -reach..=reach {
        for j in cross.clone() {
            let r = norm(i as f64, j as f64);
            let (w, dw) = kernel.at(ratio).w_and_dw(r);
            sum += w;
            alpha -= r * dw;
        }
    }
    let omega = (alpha / (dim as f64 * sum)).clamp(OMEGA_RANGE.0, OMEGA_RANGE.1);
    (sum, omega)
}

impl Simulation {
    pub(crate) fn new(prepared: &Prepared, params: Params, seed: Seed) -> Simulation {
        let dim = params.dim;
        let domain = Domain::of(&prepared.bed, dim);
        let h0 = params.smoothing_ratio * params.spacing_m;
        let mut open = OpenBoundaries::of(prepared, &domain, params.spacing_m);
        let walls = Walls::of(&domain, 2.0 * h0 * SEARCH_MARGIN, &open.edges());
        let n = seed.x.len();
        let kernel = Kernel::new(dim, params.kernel);
        let (lattice_sum, lattice_omega) = lattice_sums(&kernel, dim, params.smoothing_ratio);
        open.lattice_sum = lattice_sum;
        let buffer_pressure = GRAVITY / (2.0 * params.density_per_depth * lattice_omega);
        let mut sim = Simulation {
            kernel,
            buffer_pressure,
            bed: BedSurface::new(&prepared.bed),
            manning: prepared.manning.clone(),
            domain,
            walls,
            stage: open.stages(0.0),
            open,
            exited: vec![None; n],
            next_id: n as u32,
            n,
            ux: seed.vx.clone(),
            uy: seed.vy.clone(),
            x: seed.x,
            y: seed.y,
            smoothing_length: vec![h0; n],
            smoothing_constant: seed
                .density
                .iter()
                .map(|rho| h0.powi(dim as i32) * rho)
                .collect(),
            smoothing_floor: vec![0.0; n],
            mass: seed.mass,
            density: seed.density.clone(),
            pressure: vec![0.0; n],
            pair_points: Vec::new(),
            velocity_gradient: vec![[0.0; 4]; n],
            shear: Vec::new(),
            shear_h: Vec::new(),
            shear_terms: Vec::new(),
            stiffness_moment: Vec::new(),
            stiffness_curl: Vec::new(),
            stiffness_q: Vec::new(),
            stiffness_energy_j: 0.0,
            friction_radius_power: Vec::new(),
            friction_radius_valid: false,
            search_radius: vec![0.0; n],
            list_radius: vec![0.0; n],
            wide_search_steps: 0,
            pass_wall: PassWall::default(),
            warm_density: Vec::new(),
            widened_steps: 0,
            lists_pruned: false,
            bed_z: vec![0.0; n],
            bed_under: vec![BedSample::default(); n],
            force_bed: Vec::new(),
            bed_slope: Vec::new(),
            vx: seed.vx,
            vy: seed.vy,
            ax: vec![0.0; n],
            ay: vec![0.0; n],
            smoothing_rate: vec![0.0; n],
            smoothing_rate_factor: vec![1.0; n],
            previous_smoothing: vec![0.0; n],
            previous_dt: 0.0,
            id: (0..n as u32).collect(),
            ghost_source: Vec::new(),
            ghost_mirror: Vec::new(),
            sort_grid: CellGrid::default(),
            cells: PointIndex::default(),
            lists: NeighbourLists::default(),
            scratch_f64: Vec::new(),
            scratch_u32: Vec::new(),
            ghost_blocks: Vec::new(),
            support_cover: SupportCover::default(),
            t: 0.0,
            steps: 0,
            wall_reflections: 0,
            params,
        };
        if !sim.open.is_empty() {
            // Free edges start with the water continuing beyond them, before anything is
            // summed: otherwise the first sums see a cliff there.
            let samples: Vec<BedSample> =
                (0..n).map(|i| sim.bed.sample(sim.x[i], sim.y[i])).collect();
            let slopes: Vec<[f64; 2]> = samples.iter().map(|b| [b.dz_dx, b.dz_dy]).collect();
            let bed_z: Vec<f64> = samples.iter().map(|b| b.z).collect();
            let pressure = vec![sim.buffer_pressure; n];
            let water = crate::boundaries::WaterView {
                x: &sim.x,
                y: &sim.y,
                vx: &sim.vx,
                vy: &sim.vy,
                mass: &sim.mass,
                density: &sim.density,
            };
            let source = crate::boundaries::OutfallSource {
                water,
                smoothing_length: &sim.smoothing_length,
                pressure: &pressure,
                bed_z: &bed_z,
                bed_slope: &slopes,
            };
            sim.open
                .seed_outfalls(&source, 2.0 * SEARCH_MARGIN * sim.params.smoothing_ratio);
            let reach =
                2.0 * SEARCH_MARGIN * sim.smoothing_length.iter().fold(0.0, |a: f64, &b| a.max(b));
            sim.open
                .seed_level_buffers(0.0, water, &sim.bed, sim.params.density_per_depth, reach);
        }
        // ρ0 and ρ̃0 are the kernel sums at h0 on the initial lattice.
        sim.prepare_neighbours(0.0);
        let sums: Vec<(f64, f64)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mi = sim.mass[i];
                sim.lists
                    .of(i)
                    .iter()
                    .fold((0.0, 0.0), |(rho, smoothing), &j| {
                        let j = j as usize;
                        let w = sim
                            .kernel
                            .w(norm(sim.x[i] - sim.x[j], sim.y[i] - sim.y[j]), h0);
                        (rho + sim.mass[j] * w, smoothing + sim.mass[j].min(mi) * w)
                    })
            })
            .collect();
        for (i, (rho, smoothing)) in sums.into_iter().enumerate() {
            sim.smoothing_constant[i] = h0.powi(dim as i32) * smoothing;
            sim.density[i] = rho;
        }
        sim.evaluate(0.0);
        sim
    }

    pub fn particles(&self) -> usize {
        self.n
    }

    /// Depth of fluid particle i.
    #[inline]
    pub fn depth(&self, i: usize) -> f64 {
        self.density[i] / self.params.density_per_depth
    }

    /// Total water volume (m³): the particles' (exact, since masses are fixed) and what the
    /// inflows' buffers hold (less than a row each).
    pub fn volume_m3(&self) -> f64 {
        self.mass[..self.n].iter().sum::<f64>() / WATER_DENSITY + self.open.held_m3()
    }

    /// The largest stable step: CFL · min h / (c + |v|), and with the artificial viscosity
    /// CFL · min h / (c + |v| + 0.6 α c) (Monaghan's bound). The viscosity relaxes the relative
    /// velocity of near neighbours at a rate of about 3.75 α c / h (it weighs a pair by h / r,
    /// which the Lax–Friedrichs term does not), so at α = 2 an explicit step must stay below
    /// about 0.27 h / c: at CFL 0.4 without the viscous term the particle at the head of a wet
    /// dam break's bore ran away within 0.15 s and the step collapsed.
    pub fn stable_dt(&self) -> f64 {
        let g = GRAVITY;
        let dpd = self.params.density_per_depth;
        let viscous = match self.params.stabilization {
            Stabilization::ArtificialViscosity => 0.6 * ARTIFICIAL_VISCOSITY,
            Stabilization::LaxFriedrichsMuscl => 0.0,
        };
        let min = (0..self.n)
            .into_par_iter()
            .map(|i| {
                let c = (g * self.density[i] / dpd).sqrt();
                let speed = norm(self.vx[i], self.vy[i]);
                self.smoothing_length[i] / (c * (1.0 + viscous) + speed)
            })
            .reduce(|| f64::INFINITY, f64::min);
        self.params.cfl * min
    }

    /// Advance by `dt`.
    pub fn step(&mut self, dt: f64) {
        let half = 0.5 * dt;
        let started = Instant::now();
        self.kick(half);
        self.drift(dt);
        let drifted = Instant::now();
        let (t0, t1) = (self.t, self.t + dt);
        self.apply_open_boundaries(t0, t1);
        if !self.open.is_empty() {
            // Whatever the open boundaries did to the particles, the friction's R^{4/3} is
            // taken afresh.
            self.friction_radius_valid = false;
        }
        self.stage = self.open.stages(t1);
        let opened = Instant::now();
        // Forces at the end of the step use the velocity predicted with the old acceleration.
        self.predict_velocity(half);
        let predicted = Instant::now();
        self.evaluate(dt);
        let evaluated = Instant::now();
        self.kick(half);
        let wall = &mut self.pass_wall;
        wall.kick_drift_s += (drifted - started + (predicted - opened)).as_secs_f64()
            + evaluated.elapsed().as_secs_f64();
        wall.open_boundaries_s += (opened - drifted).as_secs_f64();
        self.t += dt;
        self.steps += 1;
    }

    /// Wall time of each pass of the steps taken so far.
    pub fn pass_wall(&self) -> PassWall {
        self.pass_wall
    }

    /// v ← factor v for every fluid particle (the initial settling's damping).
    pub(crate) fn scale_velocities(&mut self, factor: f64) {
        let n = self.n;
        for v in self.vx[..n].iter_mut().chain(self.vy[..n].iter_mut()) {
            *v *= factor;
        }
    }

    /// v ← s (v + a Δt), s the friction factor (friction implicit in |v|).
    #[inline(never)]
    fn kick(&mut self, dt: f64) {
        self.update_friction_radius();
        let (ax, ay) = (&self.ax, &self.ay);
        let (x, y, radius_power) = (&self.x, &self.y, &self.friction_radius_power);
        let friction = FrictionModel::new(&self.params, &self.manning);
        (&mut self.vx[..], &mut self.vy[..])
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (vx, vy))| {
                let (ux, uy) = (*vx + dt * ax[i], *vy + dt * ay[i]);
                let s = friction.factor(x[i], y[i], radius_power[i], ux, uy, dt);
                *vx = ux * s;
                *vy = uy * s;
            });
    }

    #[inline(never)]
    fn predict_velocity(&mut self, dt: f64) {
        self.update_friction_radius();
        let n = self.n;
        self.ux.truncate(n);
        self.uy.truncate(n);
        let friction = FrictionModel::new(&self.params, &self.manning);
        let (vx, vy, ax, ay) = (&self.vx, &self.vy, &self.ax, &self.ay);
        let (x, y, radius_power) = (&self.x, &self.y, &self.friction_radius_power);
        (&mut self.ux[..], &mut self.uy[..])
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (ux, uy))| {
                let (px, py) = (vx[i] + dt * ax[i], vy[i] + dt * ay[i]);
                let s = friction.factor(x[i], y[i], radius_power[i], px, py, dt);
                *ux = px * s;
                *uy = py * s;
            });
    }

    /// R^{4/3} of every fluid particle, unless still valid: it depends on the density alone,
    /// which changes only in `evaluate` (and the particle set only at the open boundaries), so
    /// a step computes it once after the density instead of once per kick.
    fn update_friction_radius(&mut self) {
        if self.friction_radius_valid {
            return;
        }
        self.friction_radius_power.clear();
        if matches!(self.manning, ManningField::Uniform(n) if n == 0.0) {
            // Frictionless: the factor is 1 without reading R^{4/3} (a `powf` per particle).
            self.friction_radius_power.resize(self.n, 1.0);
        } else {
            let friction = FrictionModel::new(&self.params, &self.manning);
            let density = &self.density[..self.n];
            self.friction_radius_power
                .par_extend(density.par_iter().map(|&rho| friction.radius_power(rho)));
        }
        self.friction_radius_valid = true;
    }

    /// x ← x + v Δt, reflected at walls.
    #[inline(never)]
    fn drift(&mut self, dt: f64) {
        let n = self.n;
        self.x.truncate(n);
        self.y.truncate(n);
        let walls = &self.walls;
        let domain = &self.domain;
        self.exited.clear();
        self.exited.resize(n, None);
        let reflected: u64 = (
            &mut self.x[..],
            &mut self.y[..],
            &mut self.vx[..],
            &mut self.vy[..],
            &mut self.exited[..],
        )
            .into_par_iter()
            .map(|(x, y, vx, vy, exited)| {
                let (x1, y1) = (*x + dt * *vx, *y + dt * *vy);
                let moved = walls.constrain(*x, *y, x1, y1, *vx, *vy);
                let (x2, y2) = (moved.x, moved.y);
                let mut hit = (x2, y2) != (x1, y1);
                if moved.exit.is_some() {
                    // Left through an open boundary: removed and booked before the forces.
                    (*x, *y) = (x2, y2);
                    *exited = moved.exit;
                    hit = false;
                } else if domain.contains(x2, y2) {
                    (*x, *y, *vx, *vy) = (x2, y2, moved.vx, moved.vy);
                } else {
                    // Numerically on the wrong side of a wall: stay, and stop.
                    (*vx, *vy) = (0.0, 0.0);
                    hit = true;
                }
                hit as u64
            })
            .sum();
        self.wall_reflections += reflected;
    }

    /// Reorder, make ghosts and neighbour lists, then density, velocity gradients and forces.
    fn evaluate(&mut self, dt: f64) {
        self.friction_radius_valid = false;
        let started = Instant::now();
        self.prepare_neighbours(dt);
        let listed = Instant::now();
        self.compute_density_widening();
        self.complete_force_bed();
        self.read_trailing_edges(dt);
        let densities = Instant::now();
        self.compute_velocity_gradients();
        if self.params.shear_correction != 0.0 {
            self.compute_shear();
        }
        if self.params.shear_stiffness != 0.0 {
            self.compute_shear_stiffness();
        }
        let gradients = Instant::now();
        self.compute_forces(dt);
        self.update_smoothing_floor();
        let wall = &mut self.pass_wall;
        wall.neighbours_s += (listed - started).as_secs_f64();
        wall.density_s += (densities - listed).as_secs_f64();
        wall.velocity_gradients_s += (gradients - densities).as_secs_f64();
        wall.forces_s += gradients.elapsed().as_secs_f64();
    }

    /// The bed the forces balance the depth against, b̃_i = b_i + Σ_j m_j δ_ij W_ij / Σ_j m_j W_ij
    /// with δ_ij = b_j − b_i − (∇b_i + ∇b_j)/2 · x_ji, the bed's departure from what its slopes
    /// predict (zero for any quadratic bed, to rounding): the fluid particles' is summed in the
    /// density pass, at its final h; here the ghosts' (their source's shift on their own bed)
    /// and the buffers' (their own bed). The SPH depth is smooth at the kernel's scale, so a
    /// lake can only be level against a bed that is too: next to a step, against b itself, the
    /// particles beside it had d + b off by a tenth of the step, and the lake's energy grew
    /// (max |v| 0.89 m/s in 10 s at 5 mm). Where the bed is smooth, b̃ = b to O(h³ b‴); the
    /// departure is taken from the slopes, not from the Hessian, since the bicubic's Hessian
    /// jumps at cell edges (the slopes are continuous).
    fn complete_force_bed(&mut self) {
        let n = self.n;
        let total = self.x.len();
        // (On a plane the density pass wrote b̃ = b, so the ghosts' shift is exactly zero too.)
        let bed_z = &self.bed_z[..total];
        let ghosts = self.ghost_source.len();
        let (fluid, rest) = self.force_bed[..total].split_at_mut(n);
        let (ghost_part, buffer_part) = rest.split_at_mut(ghosts);
        ghost_part
            .par_iter_mut()
            .with_min_len(1024)
            .enumerate()
            .for_each(|(k, out)| {
                let s = self.ghost_source[k] as usize;
                *out = bed_z[n + k] + (fluid[s] - bed_z[s]);
            });
        buffer_part.copy_from_slice(&bed_z[n + ghosts..total]);
    }

    /// The density pass, redone on wide lists if a particle outgrew the narrow ones.
    fn compute_density_widening(&mut self) {
        if self.compute_density() {
            self.widen_lists();
            self.compute_density();
        }
    }

    /// Rebuild the lists at the wide margin and restore the density's warm start, after a
    /// particle's smoothing length reached the narrow margin's limit.
    #[inline(never)]
    fn widen_lists(&mut self) {
        let n = self.n;
        self.density[..n].copy_from_slice(&self.warm_density[..n]);
        self.list_radius.clear();
        self.list_radius.extend_from_slice(&self.search_radius);
        self.cells.set_query_radius(&self.list_radius);
        self.lists
            .build(&self.cells, &self.x, &self.y, &self.list_radius, n);
        self.hide_pairs_behind_walls();
        self.lists_pruned = false;
        self.wide_search_steps = WIDE_SEARCH_STEPS;
        self.widened_steps += 1;
    }

    /// The floor of each fluid particle's h for the next step: [`SMOOTHING_FLOOR_FRACTION`] of
    /// the smallest h_j among the neighbours j whose support covers it (r_ij < 2 h_j) and
    /// whose mass exceeds [`HEAVY_NEIGHBOUR_MASS_RATIO`] times its own; 0 (no floor) without
    /// such a neighbour. Only strictly heavier particles set a floor, so floors cannot feed
    /// back on each other (no ratchet between light particles). Computed after the forces,
    /// while the lists, the masses and the smoothing lengths of this step agree (the open
    /// boundaries may add or remove particles before the next one). A gather over each
    /// particle's list, skipped when no two points' masses are that far apart.
    #[inline(never)]
    fn update_smoothing_floor(&mut self) {
        let n = self.n;
        let total = self.x.len();
        self.smoothing_floor.resize(n, 0.0);
        let (lightest, heaviest) = self.mass[..total]
            .par_iter()
            .map(|&m| (m, m))
            .reduce(|| (f64::INFINITY, 0.0), |a, b| (a.0.min(b.0), a.1.max(b.1)));
        if heaviest <= HEAVY_NEIGHBOUR_MASS_RATIO * lightest {
            self.smoothing_floor[..n].fill(0.0);
            return;
        }
        let (x, y, mass, h, lists) = (
            &self.x[..total],
            &self.y[..total],
            &self.mass[..total],
            &self.smoothing_length[..total],
            &self.lists,
        );
        let h_max = self.params.max_smoothing_length;
        self.smoothing_floor[..n]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, floor)| {
                let (xi, yi) = (x[i], y[i]);
                let heavy = HEAVY_NEIGHBOUR_MASS_RATIO * mass[i];
                let mut h_min = f64::INFINITY;
                for &j in lists.of(i) {
                    let j = j as usize;
                    if mass[j] > heavy && h[j] < h_min && norm(xi - x[j], yi - y[j]) < 2.0 * h[j] {
                        h_min = h[j];
                    }
                }
                *floor = if h_min.is_finite() {
                    (SMOOTHING_FLOOR_FRACTION * h_min).min(h_max)
                } else {
                    0.0
                };
            });
    }

    /// Predict smoothing lengths from continuity, sort the particles along the cells, add the
    /// ghosts and build the neighbour lists.
    #[inline(never)]
    fn prepare_neighbours(&mut self, dt: f64) {
        let n = self.n;
        let p = &self.params;
        let h_max = p.max_smoothing_length;
        let narrow = self.wide_search_steps == 0;
        self.wide_search_steps = self.wide_search_steps.saturating_sub(1);
        self.search_radius.truncate(n);
        self.search_radius.resize(n, 0.0);
        let previous_dt = std::mem::replace(&mut self.previous_dt, dt);
        // (The curvature is not taken across a step four times the last: its rounding, divided
        // by the last step squared, would then grow with the ratio squared.)
        let comparable_steps = previous_dt > 0.0 && previous_dt >= 0.25 * dt;
        let (smoothing_rate, constant, current_h, floor) = (
            &self.smoothing_rate,
            &self.smoothing_constant,
            &self.smoothing_length,
            &self.smoothing_floor,
        );
        (
            &mut self.density[..n],
            &mut self.search_radius[..n],
            &mut self.previous_smoothing[..n],
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (rho, radius, previous))| {
                let current = constant[i] / current_h[i].powi(p.dim as i32);
                let rate = smoothing_rate[i];
                // The parabola through ρ̃'s last two values with the rate's slope at the
                // current one: on real terrain the line alone left most particles' residual
                // at 1e-6 to 1e-4, above the tolerance, and a second sum to pay (EA test 3
                // case 1: 1.98 sums a particle, 1.61 with the parabola and the exact rate).
                let curvature = if *previous > 0.0 && comparable_steps {
                    (*previous - current + rate * previous_dt) / (previous_dt * previous_dt)
                } else {
                    0.0
                };
                *previous = current;
                let smoothing =
                    (current + dt * rate + curvature * dt * dt).clamp(0.5 * current, 2.0 * current);
                let h = smoothing_length_of(p, constant[i], smoothing)
                    .max(current_h[i])
                    .max(floor[i]);
                *radius = 2.0 * (SEARCH_MARGIN * h).min(h_max);
                // Warm start for Newton–Raphson, which solves for ρ̃ (the density pass then
                // writes ρ over it).
                *rho = smoothing;
            });
        self.truncate_ghosts();
        let cell_size = typical(&self.search_radius[..n], &mut self.scratch_f64);
        // Sort the fluid particles along the cells so neighbours are close in memory.
        self.sort_grid
            .build(&self.x[..n], &self.y[..n], None, cell_size);
        let order = std::mem::take(&mut self.sort_grid.points);
        self.permute(&order);
        self.sort_grid.points = order;
        // The list radius of each (now sorted) particle: narrowed where the wide one is not
        // capped at h_max (a capped one does not tell h).
        let shrink = if narrow {
            NARROW_SEARCH_MARGIN / SEARCH_MARGIN
        } else {
            1.0
        };
        let wide_cap = 2.0 * h_max;
        if narrow {
            self.warm_density.clear();
            self.warm_density.extend_from_slice(&self.density[..n]);
        }
        self.list_radius.clear();
        self.list_radius
            .par_extend(self.search_radius[..n].par_iter().map(|&r| {
                if r < wide_cap {
                    shrink * r
                } else {
                    r
                }
            }));
        self.add_ghosts(cell_size);
        self.cells
            .build(&self.x, &self.y, &self.search_radius, cell_size);
        // A ghost lists at its source's radius; the other points (buffers, outfalls) at their
        // own.
        let ghosts = self.ghost_source.len();
        for k in 0..ghosts {
            let source = self.ghost_source[k] as usize;
            self.list_radius.push(self.list_radius[source]);
        }
        self.list_radius
            .extend_from_slice(&self.search_radius[n + ghosts..]);
        if narrow {
            self.cells.set_query_radius(&self.list_radius);
        }
        self.lists
            .build(&self.cells, &self.x, &self.y, &self.list_radius, n);
        self.hide_pairs_behind_walls();
        self.lists_pruned = false;
    }

    /// Every per-point array that holds ghosts after the fluid particles during a step.
    #[inline(never)]
    pub(crate) fn truncate_ghosts(&mut self) {
        let n = self.n;
        for v in [
            &mut self.x,
            &mut self.y,
            &mut self.ux,
            &mut self.uy,
            &mut self.mass,
            &mut self.density,
            &mut self.smoothing_length,
            &mut self.pressure,
            &mut self.search_radius,
            &mut self.bed_z,
        ] {
            v.truncate(n);
        }
        self.velocity_gradient.truncate(n);
        self.ghost_source.clear();
        self.ghost_mirror.clear();
    }

    /// Every per-particle array that carries state from one step to the next (fluid particles
    /// only, ghosts truncated), as f64 arrays, plus the particle ids. Code that reorders,
    /// appends or removes particles goes through this list; the other per-particle arrays
    /// (pressure, velocity gradients, bed samples, signal speeds) are recomputed every step and
    /// resized to `n` by `permute`.
    pub(crate) fn carried_arrays(&mut self) -> ([&mut Vec<f64>; 16], &mut Vec<u32>) {
        (
            [
                &mut self.x,
                &mut self.y,
                &mut self.ux,
                &mut self.uy,
                &mut self.vx,
                &mut self.vy,
                &mut self.mass,
                &mut self.density,
                &mut self.smoothing_length,
                &mut self.smoothing_constant,
                &mut self.smoothing_floor,
                &mut self.search_radius,
                &mut self.ax,
                &mut self.ay,
                &mut self.smoothing_rate,
                &mut self.previous_smoothing,
            ],
            &mut self.id,
        )
    }

    /// Reorder the fluid particles: particle k becomes old particle `order[k]`. Gathers into
    /// reused scratch buffers (swapped in), so no allocation once they have grown.
    #[inline(never)]
    fn permute(&mut self, order: &[u32]) {
        let n = self.n;
        // The gathers leave n of each array; so does this where they are skipped.
        let (arrays, id) = self.carried_arrays();
        for v in arrays {
            v.truncate(n);
        }
        id.truncate(n);
        // Where no particle changed places (in 1D, nearly every step) the gathers would copy
        // every array onto itself.
        let unchanged = order
            .par_iter()
            .with_min_len(4096)
            .enumerate()
            .all(|(k, &o)| o as usize == k);
        if !unchanged {
            let mut scratch = std::mem::take(&mut self.scratch_f64);
            let mut scratch_id = std::mem::take(&mut self.scratch_u32);
            let (arrays, id) = self.carried_arrays();
            for v in arrays {
                scratch.clear();
                scratch.par_extend(order.par_iter().map(|&k| v[k as usize]));
                std::mem::swap(v, &mut scratch);
            }
            scratch_id.clear();
            scratch_id.par_extend(order.par_iter().map(|&k| id[k as usize]));
            std::mem::swap(id, &mut scratch_id);
            self.scratch_f64 = scratch;
            self.scratch_u32 = scratch_id;
        }
        self.pressure.resize(n, 0.0);
        self.velocity_gradient.resize(n, [0.0; 4]);
        let bed = &self.bed;
        let (x, y) = (&self.x, &self.y);
        self.bed_under.resize(n, BedSample::default());
        self.bed_z.resize(n, 0.0);
        (&mut self.bed_under[..], &mut self.bed_z[..])
            .into_par_iter()
            .enumerate()
            .for_each(|(i, (b, z))| {
                *b = bed.sample(x[i], y[i]);
                *z = b.z;
            });
    }

    /// Keep the fluid particles with `keep[i]` (ghosts must have been truncated).
    pub(crate) fn retain_particles(&mut self, keep: &[bool]) {
        self.friction_radius_valid = false;
        fn retain<T: Copy>(v: &mut Vec<T>, keep: &[bool]) {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                keep[k - 1]
            });
        }
        debug_assert_eq!(self.x.len(), self.n);
        retain(&mut self.x, keep);
        retain(&mut self.y, keep);
        retain(&mut self.ux, keep);
        retain(&mut self.uy, keep);
        retain(&mut self.vx, keep);
        retain(&mut self.vy, keep);
        retain(&mut self.mass, keep);
        retain(&mut self.density, keep);
        retain(&mut self.smoothing_length, keep);
        retain(&mut self.smoothing_constant, keep);
        retain(&mut self.smoothing_floor, keep);
        retain(&mut self.pressure, keep);
        retain(&mut self.velocity_gradient, keep);
        retain(&mut self.search_radius, keep);
        retain(&mut self.bed_z, keep);
        retain(&mut self.bed_under, keep);
        retain(&mut self.ax, keep);
        retain(&mut self.ay, keep);
        retain(&mut self.smoothing_rate, keep);
        retain(&mut self.previous_smoothing, keep);
        retain(&mut self.id, keep);
        retain(&mut self.exited, keep);
        self.n = self.x.len();
    }

    /// Append new fluid particles (ghosts must have been truncated). Their smoothing length
    /// follows h = smoothing_ratio (m / ρ)^(1/D), as the initial lattice's does.
    pub(crate) fn append_particles(&mut self, e: Seed) {
        self.friction_radius_valid = false;
        let dim = self.params.dim as i32;
        let ratio = self.params.smoothing_ratio;
        for k in 0..e.x.len() {
            let (m, rho) = (e.mass[k], e.density[k]);
            let constant = ratio.powi(dim) * m;
            self.x.push(e.x[k]);
            self.y.push(e.y[k]);
            self.ux.push(e.vx[k]);
            self.uy.push(e.vy[k]);
            self.vx.push(e.vx[k]);
            self.vy.push(e.vy[k]);
            self.mass.push(m);
            self.density.push(rho);
            self.smoothing_length
                .push(smoothing_length_of(&self.params, constant, rho));
            self.smoothing_constant.push(constant);
            self.smoothing_floor.push(0.0);
            self.pressure.push(0.0);
            self.velocity_gradient.push([0.0; 4]);
            self.search_radius.push(0.0);
            let b = self.bed.sample(e.x[k], e.y[k]);
            self.bed_z.push(b.z);
            self.bed_under.push(b);
            self.ax.push(0.0);
            self.ay.push(0.0);
            self.smoothing_rate.push(0.0);
            self.previous_smoothing.push(0.0);
            self.id.push(self.next_id);
            self.next_id += 1;
            self.exited.push(None);
        }
        self.n = self.x.len();
    }

    /// Mirror every particle near a wall. A ghost of j is needed by a particle i within
    /// 2 max(H_i, H_j) of it, and i is at least as far from the ghost as j is from the wall.
    /// The walls are looked up in parallel, block by block into reused buffers; the ghosts are
    /// then appended in particle order.
    ///
    /// The walls are searched at the step's largest radius, and a ghost is kept if it lies
    /// within its source's own search radius of the domain (closer than 2 r_s to its source:
    /// the domain's nearest point is halfway, for a mirror across one wall or, in a right
    /// corner, across two) or in a bin of the cover of the supports that leave the domain
    /// (bins of `bin` m). The others are in no list and in no reading's kernel: dropping them
    /// leaves every list's entries and their order as they were.
    #[inline(never)]
    fn add_ghosts(&mut self, bin: f64) {
        let n = self.n;
        let reach = self.search_radius[..n]
            .par_iter()
            .cloned()
            .reduce(|| 0.0, f64::max);
        let walls = &self.walls;
        let (x, y) = (&self.x, &self.y);
        self.ghost_blocks.resize_with(n.div_ceil(CHUNK), Vec::new);
        self.ghost_blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, found)| {
                found.clear();
                let mut mirrors = [Mirror::across([1.0, 0.0], [0.0, 0.0]); MAX_GHOSTS_PER_PARTICLE];
                for s in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let k = walls.ghosts(x[s], y[s], reach, &mut mirrors);
                    found.extend(mirrors[..k].iter().map(|m| (s as u32, *m)));
                }
            });
        let dpd = self.params.density_per_depth;
        let blocks = std::mem::take(&mut self.ghost_blocks);
        // Within the source's own reach of the domain.
        let own =
            |(sx, sy, r): (f64, f64, f64), (gx, gy): (f64, f64)| norm(gx - sx, gy - sy) < 2.0 * r;
        // The box of the ghosts their sources' own radius does not keep.
        let inf = f64::INFINITY;
        let (mut doubtful, mut bounds) = (0usize, [inf, inf, -inf, -inf]);
        let radius = &self.search_radius;
        for &(src, mirror) in blocks.iter().flatten() {
            let s = src as usize;
            let (gx, gy) = mirror.point(x[s], y[s]);
            if !own((x[s], y[s], radius[s]), (gx, gy)) {
                doubtful += 1;
                bounds = [
                    bounds[0].min(gx),
                    bounds[1].min(gy),
                    bounds[2].max(gx),
                    bounds[3].max(gy),
                ];
            }
        }
        let mut cover = std::mem::take(&mut self.support_cover);
        if doubtful > 0 {
            cover.reset(bounds, bin, 4 * doubtful + 1024);
            // Only a support that some edge cuts can reach beyond a wall.
            let near = &mut self.scratch_u32;
            near.clear();
            near.par_extend((0..n as u32).into_par_iter().filter(|&i| {
                let i = i as usize;
                !walls.far_from_walls(x[i], y[i], radius[i])
            }));
            for &i in near.iter() {
                let i = i as usize;
                cover.cover_disc(x[i], y[i], radius[i]);
            }
        }
        for block in &blocks {
            for &(src, mirror) in block {
                let s = src as usize;
                let (gx, gy) = mirror.point(self.x[s], self.y[s]);
                let source = (self.x[s], self.y[s], self.search_radius[s]);
                if doubtful > 0 && !own(source, (gx, gy)) && !cover.covers(gx, gy) {
                    continue;
                }
                // A wall's ghost stands on its source's bed, so the mirrored surface is level
                // with the real one (the water beyond an open edge is its buffer or outfall,
                // not a ghost).
                let bed_z = self.bed_z[s];
                let (gu, gv) = mirror.vector(self.ux[s], self.uy[s]);
                self.push_extra(
                    PointState {
                        x: gx,
                        y: gy,
                        vx: gu,
                        vy: gv,
                        mass: self.mass[s],
                        density: self.density[s],
                        smoothing_length: self.smoothing_length[s],
                        pressure: 0.0,
                        bed_z,
                    },
                    self.search_radius[s],
                );
                self.ghost_source.push(src);
                self.ghost_mirror.push(mirror);
            }
        }
        // The blocks and the cover keep their buffers for the next step.
        self.ghost_blocks = blocks;
        self.support_cover = cover;
        // The buffers of inflow and level boundaries, after the ghosts.
        let buffers = self.open.buffers(&self.stage, reach, &self.bed);
        for p in buffers {
            let density = dpd * p.depth;
            // h = η (m / ρ)^(1/D), as for water at this depth.
            let h = self.params.smoothing_ratio
                * if self.params.dim == 1 {
                    p.area
                } else {
                    p.area.sqrt()
                };
            self.push_extra(
                PointState {
                    x: p.x,
                    y: p.y,
                    vx: p.vx,
                    vy: p.vy,
                    mass: density * p.area,
                    density,
                    smoothing_length: h,
                    pressure: self.buffer_pressure,
                    bed_z: p.bed_z,
                },
                2.0 * h,
            );
        }
        // And the outfalls of free edges, with their images across the walls at the edges'
        // ends.
        let out = std::mem::take(&mut self.open.outfall);
        for k in 0..out.x.len() {
            let edge = &self.open.list[out.boundary[k] as usize];
            let here = (out.x[k], out.y[k], out.vx[k], out.vy[k]);
            // The point and at most two images (one wall at each end), without allocating.
            let mut points = [here; 3];
            let mut count = 1;
            for image in edge.side_images(here.0, here.1, here.2, here.3, reach) {
                points[count] = image;
                count += 1;
            }
            for &(x, y, vx, vy) in &points[..count] {
                self.push_extra(
                    PointState {
                        x,
                        y,
                        vx,
                        vy,
                        mass: out.mass[k],
                        density: out.density[k],
                        smoothing_length: out.smoothing_length[k],
                        pressure: out.pressure[k],
                        bed_z: out.bed_z[k],
                    },
                    2.0 * SEARCH_MARGIN * out.smoothing_length[k],
                );
            }
        }
        self.open.outfall = out;
    }

    /// Whether point j's kernel reaches (x, y) unobstructed: no edge of the domain between
    /// them, and for a wall's ghost, (x, y) on the fluid side of the walls it mirrors and in
    /// sight of its source. Always so in a convex domain; in a DEM with NODATA cells a wall
    /// thinner than a support would otherwise let the water on its two sides push on each
    /// other, and a ghost read as water behind it. Buffers and outfalls lie beyond their own
    /// open edges and are always seen. `walls_near`: whether an edge may lie within
    /// |x - x_j| of (x, y) (if not, nothing stands between it and a particle).
    #[inline]
    pub(crate) fn reaches(&self, j: usize, x: f64, y: f64, walls_near: bool) -> bool {
        self.seen(j, x, y, walls_near, false) > 0.0
    }

    /// The share of point j's kernel a reading at (x, y) takes (gauges and result grids): as
    /// [`Self::reaches`], but on a reflex corner's bisector the tying walls' images share the
    /// corner equally ([`Walls::image_share`]) instead of the first wall's taking it whole.
    #[inline]
    pub(crate) fn reading_share(&self, j: usize, x: f64, y: f64, walls_near: bool) -> f64 {
        self.seen(j, x, y, walls_near, true)
    }

    #[inline]
    fn seen(&self, j: usize, x: f64, y: f64, walls_near: bool, shared: bool) -> f64 {
        let (n, ghosts) = (self.n, self.ghost_source.len());
        let whole = |seen: bool| if seen { 1.0 } else { 0.0 };
        if j < n {
            whole(!(walls_near && self.walls.blocks(x, y, self.x[j], self.y[j])))
        } else if j < n + ghosts {
            // An image's wall need not be near (x, y) for (x, y) to be behind its line.
            let s = self.ghost_source[j - n] as usize;
            let mirror = &self.ghost_mirror[j - n];
            if !mirror.seen_from(x, y) || self.walls.blocks(x, y, self.x[s], self.y[s]) {
                0.0
            } else if shared {
                self.walls.image_share(mirror, x, y, self.x[j], self.y[j])
            } else {
                whole(!self.walls.also_imaged(mirror, x, y, self.x[j], self.y[j]))
            }
        } else {
            1.0
        }
    }

    /// Drop from the lists the pairs that a wall stands between (see [`Self::reaches`]), in a
    /// domain that can hide. A pair of particles is tested alike from either end, so its two
    /// entries go together and the forces stay opposite.
    #[inline(never)]
    fn hide_pairs_behind_walls(&mut self) {
        if !self.walls.can_hide() {
            return;
        }
        let n = self.n;
        let thinnest = self.walls.thinnest_m();
        let ghosts = n..n + self.ghost_source.len();
        let mut lists = std::mem::take(&mut self.lists);
        let sim = &*self;
        lists
            .blocks
            .par_iter_mut()
            .enumerate()
            .for_each(|(c, block)| {
                for k in 0..CHUNK.min(n - c * CHUNK) {
                    let i = c * CHUNK + k;
                    let (xi, yi) = (sim.x[i], sim.y[i]);
                    // The farthest entry, and whether any is a ghost, in one pass.
                    let (farthest2, any_ghost) =
                        block
                            .of(k)
                            .iter()
                            .fold((0.0f64, false), |(far, ghost), &j| {
                                let j = j as usize;
                                let (dx, dy) = (sim.x[j] - xi, sim.y[j] - yi);
                                (far.max(dx * dx + dy * dy), ghost || ghosts.contains(&j))
                            });
                    let farthest = farthest2.sqrt();
                    let near = farthest > thinnest && !sim.walls.far_from_walls(xi, yi, farthest);
                    if near || any_ghost {
                        block.retain(k, |j| sim.reaches(j as usize, xi, yi, near));
                    }
                }
            });
        self.lists = lists;
    }

    /// Append a point that is not water (a ghost, a buffer or an outfall point) after the
    /// particles: its velocity gradient is zero unless a mirror sets it.
    fn push_extra(&mut self, p: PointState, search_radius: f64) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.ux.push(p.vx);
        self.uy.push(p.vy);
        self.mass.push(p.mass);
        self.density.push(p.density);
        self.smoothing_length.push(p.smoothing_length);
        self.pressure.push(p.pressure);
        self.velocity_gradient.push([0.0; 4]);
        self.search_radius.push(search_radius);
        self.bed_z.push(p.bed_z);
    }

    /// Density and smoothing length by Newton–Raphson, each particle with its own h (gather),
    /// warm-started from the continuity prediction (`prepare_neighbours`: the parabola through
    /// ρ̃'s last two values with the rate the force pass left). Then the pressure term, and the
    /// ghosts' copies.
    ///
    /// The distances to the neighbours that the largest admissible support can reach are found
    /// once and kept in a per-thread buffer; the iterations then sum over it (same pairs, same
    /// order as over the list, so the result does not depend on the buffer).
    #[inline(never)]
    fn compute_density(&mut self) -> bool {
        let n = self.n;
        let total = self.x.len();
        let smooth_bed = !self.bed.is_plane();
        if smooth_bed {
            // Every point's bed slope, for the departures, at most `SLOPE_CAP`: a ghost's is
            // its source's, mirrored; a buffer's, none stored, is taken as the particle's own
            // (the buffers continue the bed's plane).
            let ghosts = self.ghost_source.len();
            let under = &self.bed_under[..n];
            self.bed_slope.clear();
            let cap = |v: f64| v.clamp(-SLOPE_CAP, SLOPE_CAP);
            self.bed_slope
                .extend(under.iter().map(|b| [cap(b.dz_dx), cap(b.dz_dy)]));
            self.bed_slope.extend((0..ghosts).map(|k| {
                let b = &under[self.ghost_source[k] as usize];
                let (sx, sy) = self.ghost_mirror[k].vector(cap(b.dz_dx), cap(b.dz_dy));
                [sx, sy]
            }));
        }
        self.force_bed.resize(total, 0.0);
        self.smoothing_rate_factor.resize(n, 1.0);
        let inputs = DensityInputs {
            params: &self.params,
            kernel: self.kernel,
            x: &self.x[..total],
            y: &self.y[..total],
            mass: &self.mass[..total],
            lists: &self.lists,
            radius: &self.list_radius,
            wide_radius: &self.search_radius,
            constant: &self.smoothing_constant,
            floor: &self.smoothing_floor,
            bed_z: &self.bed_z[..total],
            slope: if smooth_bed { &self.bed_slope[..] } else { &[] },
        };
        let narrow_limit_reached = (
            &mut self.density[..n],
            &mut self.smoothing_length[..n],
            &mut self.pressure[..n],
            &mut self.force_bed[..n],
            &mut self.smoothing_rate_factor[..n],
        )
            .into_par_iter()
            .enumerate()
            .map(|(i, (rho, h, pressure, force_bed, rate_factor))| {
                let out = PAIRS.with_borrow_mut(|pairs| inputs.at(i, *rho, pairs));
                (*rho, *h, *pressure, *force_bed, *rate_factor) = (
                    out.density,
                    out.smoothing_length,
                    out.pressure,
                    out.force_bed,
                    out.rate_factor,
                );
                out.narrow_limit_reached
            })
            .reduce(|| false, |a, b| a || b);
        let (fluid, ghosts) = self.density.split_at_mut(n);
        copy_to_ghosts(fluid, ghosts, &self.ghost_source);
        let (fluid, ghosts) = self.smoothing_length.split_at_mut(n);
        copy_to_ghosts(fluid, ghosts, &self.ghost_source);
        let (fluid, ghosts) = self.pressure.split_at_mut(n);
        copy_to_ghosts(fluid, ghosts, &self.ghost_source);
        let (fluid, ghosts) = self.mass.split_at_mut(n);
        copy_to_ghosts(fluid, ghosts, &self.ghost_source);
        narrow_limit_reached
    }

    /// The packed record of every point (ghosts included: a mirror keeps |u|) for the gradient
    /// and force passes: positions, velocities, smoothing length and kernel factors, signal
    /// speed c + |u|, density, mass, pressure term, volume m / ρ and bed elevation.
    #[inline(never)]
    fn compute_pair_points(&mut self) {
        let g = GRAVITY;
        let dpd = self.params.density_per_depth;
        let kernel = self.kernel;
        let total = self.x.len();
        let (x, y, ux, uy, density, mass, h, pressure, bed_z) = (
            &self.x[..total],
            &self.y[..total],
            &self.ux[..total],
            &self.uy[..total],
            &self.density[..total],
            &self.mass[..total],
            &self.smoothing_length[..total],
            &self.pressure[..total],
            &self.force_bed[..total],
        );
        self.pair_points.clear();
        self.pair_points
            .par_extend((0..total).into_par_iter().map(|j| {
                let at = kernel.at(h[j]);
                PairPoint {
                    x: x[j],
                    y: y[j],
                    ux: ux[j],
                    uy: uy[j],
                    h: h[j],
                    inv_h: at.inv_h(),
                    dw_norm: at.dw_norm(),
                    signal_speed: (g * density[j] / dpd).sqrt() + norm(ux[j], uy[j]),
                    density: density[j],
                    mass: mass[j],
                    pressure: pressure[j],
                    inv_mass: 1.0 / mass[j],
                    volume: mass[j] / density[j],
                    bed_z: bed_z[j],
                }
            }));
    }

    /// Corrected SPH velocity gradients for the MUSCL limiter: ∇u_i = B_i⁻¹ Σ V_j (u_j − u_i) ∇W,
    /// B_i = −Σ V_j ∇W ⊗ x_ij (identity where singular).
    ///
    /// The same sweep prunes each list to the pairs the force pass uses (0 < r < 2 max(h_i, h_j)),
    /// dropping the search margin: each particle edits only its own list.
    #[inline(never)]
    fn compute_velocity_gradients(&mut self) {
        self.compute_pair_points();
        if self.params.stabilization != Stabilization::LaxFriedrichsMuscl {
            return;
        }
        let n = self.n;
        let kernel = self.kernel;
        let one_d = self.params.dim == 1;
        let points = &self.pair_points[..];
        let gradients = &mut self.velocity_gradient[..n];
        match kernel.shape() {
            Shape::CubicSpline => velocity_gradients::<CUBIC_SPLINE>(
                points,
                kernel,
                one_d,
                gradients,
                &mut self.lists,
            ),
            Shape::Wendland1d => {
                velocity_gradients::<WENDLAND_1D>(points, kernel, one_d, gradients, &mut self.lists)
            }
            Shape::Wendland2d => {
                velocity_gradients::<WENDLAND_2D>(points, kernel, one_d, gradients, &mut self.lists)
            }
        }
        self.lists_pruned = true;
        // Only the mirrored ghosts: reservoir and outfall points after them keep a zero gradient.
        let mirrors = &self.ghost_mirror;
        mirror_to_ghosts(
            &mut self.velocity_gradient,
            n,
            &self.ghost_source,
            |k, g| mirrors[k].gradient(*g),
        );
    }

    /// The lattice-shear correction: the energy −c (g / 2ρ*) Σ_i m_i ρ_i f(|D̄_i|²) added to
    /// the pressure's (g / 2ρ*) Σ_i m_i ρ_i, whose gradient the force pass adds.
    ///
    /// Why: the square lattice 2D water is seeded on resists a shear, which water does not,
    /// and that stiffens a compression wave along its rows by 3.6 % in ω² (1.8 % in speed; a
    /// Stoker dam break's fan runs ahead, `kernel::tests::seed_lattice`). D_i = Σ_j W_ij
    /// e^{2iθ_ij} / Σ_j W_ij (j ≠ i, W at h_i, θ_ij the direction of x_i − x_j) reads a
    /// lattice's strain through the same aliasing: in the continuum it is zero whatever the
    /// strain. D̄_i = Σ_j W_ij D_j / Σ_j W_ij (j = i included) is its kernel average; −c |D̄|²
    /// takes the rigidity back at long waves and, smoothed twice over, leaves the short waves'
    /// rigidity, which holds the lattice together, as it is. f(x) = x / (1 + x / x0) follows
    /// the lattice's own excess, which stops growing beyond strains of about 10 % (a Stoker
    /// plateau's lattice is stretched by 35 %) and keeps a cut kernel's large D at a shoreline
    /// from pushing.
    ///
    /// Three gathers: D (ghosts mirrored, buffers zero), then G = 2 m ρ f′ D̄ / T, then the
    /// adjoint smoothing Λ_i = Σ_j W(r_ij, h_j) G_j (j = i included), the force's weights.
    /// The force is the gradient at fixed h and with m ρ f′ taken as constant: what is left
    /// is of second order in D.
    #[inline(never)]
    fn compute_shear(&mut self) {
        let n = self.n;
        let total = self.x.len();
        let points = &self.pair_points[..total];
        let lists = &self.lists;
        let (sources, mirrors) = (&self.ghost_source[..], &self.ghost_mirror[..]);
        // W = σ/h² w(q): the sums take w(q) (the cubic spline's, the only kernel fitted), and
        // σ/h² where a sum is not a ratio.
        let unit = |r: f64, inv_h: f64| unit_w_of::<CUBIC_SPLINE>(r * inv_h);
        // The points after the mirrored ghosts (buffers, reservoirs, outfalls) take no part:
        // their entries stay zero.
        self.shear_h.clear();
        self.shear_h.resize(total, [0.0; 2]);
        self.shear.clear();
        self.shear.resize(total, ShearPoint::default());
        self.shear_terms.clear();
        self.shear_terms.resize(total, ShearTerms::default());
        // D, 1 / t and 1 / Σ w.
        self.shear[..n]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, out)| {
                let pi = &points[i];
                let (mut wa, mut wb, mut wt) = (0.0, 0.0, 0.0);
                for &j in lists.of(i) {
                    let pj = &points[j as usize];
                    let (dx, dy) = (pi.x - pj.x, pi.y - pj.y);
                    let r2 = dx * dx + dy * dy;
                    if r2 == 0.0 {
                        continue;
                    }
                    let w = unit(r2.sqrt(), pi.inv_h);
                    let w_r2 = w / r2;
                    wa += w_r2 * (dx * dx - dy * dy);
                    wb += w_r2 * 2.0 * dx * dy;
                    wt += w;
                }
                if wt > 0.0 {
                    *out = ShearPoint {
                        d: [wa / wt, wb / wt],
                        inv_t: pi.inv_h / (pi.dw_norm * wt),
                        inv_w: 1.0 / wt,
                    };
                }
            });
        mirror_to_ghosts(&mut self.shear, n, sources, |k, p| ShearPoint {
            d: mirrors[k].spin2(p.d),
            ..*p
        });
        // H = (σ/h²) G, G = 2 m ρ f′(|D̄|²) D̄ / T: the adjoint's weight W(r, h_j) G_j is then
        // w(q_j) H_j.
        let shear = &self.shear[..];
        self.shear_h[..n]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, out)| {
                let pi = &points[i];
                let ([sa, sb], st) = kernel_sum(points, lists, i, WeightAt::Own, |j| shear[j].d);
                let (da, db) = (sa / st, sb / st);
                let x = da * da + db * db;
                let slope = 1.0 / (1.0 + x / SHEAR_SATURATION);
                // T = (σ/h²) st, so H = 2 m ρ f′ D̄ / st.
                let f = 2.0 * pi.mass * pi.density * slope * slope / st;
                *out = [f * da, f * db];
            });
        mirror_to_ghosts(&mut self.shear_h, n, sources, |k, h| mirrors[k].spin2(*h));
        // Λ, straight into the force pass's terms.
        let h_all = &self.shear_h[..];
        self.shear_terms[..n]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, out)| {
                let ([la, lb], _) = kernel_sum(points, lists, i, WeightAt::Neighbour, |j| h_all[j]);
                let ShearPoint { d, inv_t, inv_w } = shear[i];
                *out = ShearTerms {
                    lambda_t: [la * inv_t, lb * inv_t],
                    lambda_d_t: (la * d[0] + lb * d[1]) * inv_t,
                    lambda_w: [la * inv_w, lb * inv_w],
                };
            });
        // Λ and D are mirrored alike, so Λ · D is the source's.
        mirror_to_ghosts(&mut self.shear_terms, n, sources, |k, t| ShearTerms {
            lambda_t: mirrors[k].spin2(t.lambda_t),
            lambda_d_t: t.lambda_d_t,
            lambda_w: mirrors[k].spin2(t.lambda_w),
        });
    }

    /// The lattice-shear stiffness: the energy E = c Σ_i (g / 2ρ*) m_i ρ_i (curl M)_i², whose
    /// gradient the force pass adds (2D, `numerics.lattice_shear_stiffness`).
    ///
    /// Why: M_i = Σ_j V_j W(r_ij, h_i) (x_j − x_i) / h_i, the first moment of a particle's
    /// kernel over its neighbours' volumes, is zero on any uniformly strained lattice and as
    /// small as the quadrature's error in a smooth flow. A shear wave of the lattice at its
    /// shortest wavelength makes it first order, and water does not resist a shear: the
    /// square lattice holds such a wave only by its small shear rigidity. Over a ridge whose
    /// bed bends down steeply for the depth, a column sliding off the crest gains more than
    /// that rigidity gives, and a lake at rest over LeVeque's steep bump grew from round-off
    /// (BENCHMARKS.md, session 36). Such a wave makes M a field that turns (its curl is large),
    /// a compression wave one that does not, so an energy of the curl stiffens the shear
    /// wave and leaves compression waves as they are (Stoker 2D in a channel keeps its
    /// figures). It vanishes in the continuum, as M does.
    ///
    /// Three gathers: M (ghosts mirrored), curl M (ghosts: the source's times the mirror's
    /// determinant, a reflection turns it), then Q = ∂E/∂M (ghosts mirrored), which the force
    /// pass turns into −∂E/∂x through ∂M/∂x. V and h are held fixed in the gradient. The
    /// points after the ghosts (buffers, reservoirs, outfalls) take no part.
    #[inline(never)]
    fn compute_shear_stiffness(&mut self) {
        let n = self.n;
        let total = self.x.len();
        let points = &self.pair_points[..total];
        let lists = &self.lists;
        let kernel = self.kernel;
        let (sources, mirrors) = (&self.ghost_source[..], &self.ghost_mirror[..]);
        for v in [&mut self.stiffness_moment, &mut self.stiffness_q] {
            v.clear();
            v.resize(total, [0.0; 2]);
        }
        self.stiffness_curl.clear();
        self.stiffness_curl.resize(total, 0.0);
        // M.
        self.stiffness_moment[..n]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, out)| {
                let at = kernel.at(points[i].h);
                let (mut mx, mut my) = (0.0, 0.0);
                // x_j − x_i = −(dx, dy).
                for_each_pair(points, lists, i, |_, pj, dx, dy, r| {
                    let (w, _) = at.w_and_dw(r);
                    mx -= pj.volume * w * dx;
                    my -= pj.volume * w * dy;
                });
                *out = [mx * at.inv_h(), my * at.inv_h()];
            });
        mirror_to_ghosts(&mut self.stiffness_moment, n, sources, |k, m| {
            mirrors[k].turn(*m)
        });
        // curl M_i = Σ_j V_j (M_j − M_i) × ∇W_ij(h_i), then the weight 2 c (g / 2ρ*) m ρ curl.
        let moment = &self.stiffness_moment[..];
        self.stiffness_curl[..n]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, out)| {
                let at = kernel.at(points[i].h);
                let mut curl = 0.0;
                for_each_pair(points, lists, i, |j, pj, dx, dy, r| {
                    let f = at.dw_dr_over_r(r, 1.0 / r);
                    let (ax, ay) = (moment[j][0] - moment[i][0], moment[j][1] - moment[i][1]);
                    curl += pj.volume * f * (ax * dy - ay * dx);
                });
                *out = curl;
            });
        mirror_to_ghosts(&mut self.stiffness_curl, n, sources, |k, c| {
            mirrors[k].orientation() * c
        });
        let coefficient =
            self.params.shear_stiffness * GRAVITY / (2.0 * self.params.density_per_depth);
        self.stiffness_energy_j = (0..n)
            .map(|i| {
                let c = self.stiffness_curl[i];
                coefficient * points[i].mass * points[i].density * c * c
            })
            .sum();
        let ghosts_end = n + sources.len();
        self.stiffness_curl[..ghosts_end]
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, c)| *c *= 2.0 * coefficient * points[i].mass * points[i].density);
        // Q_k = −w_k Σ_j V_j R(∇W_kj(h_k)) + Σ_j w_j V_k R(∇W_jk(h_j)), R(a) = (a_y, −a_x).
        let weight = &self.stiffness_curl[..];
        self.stiffness_q[..n]
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, out)| {
                let pk = &points[k];
                let at = kernel.at(pk.h);
                let (mut qx, mut qy) = (0.0, 0.0);
                for_each_pair(points, lists, k, |j, pj, dx, dy, r| {
                    let inv_r = 1.0 / r;
                    // ∇W_kj(h_k) = f_k (dx, dy); ∇W_jk(h_j) = −f_j (dx, dy).
                    let own = weight[k] * pj.volume * at.dw_dr_over_r(r, inv_r);
                    let theirs = weight[j]
                        * pk.volume
                        * crate::kernel::gradient_factor(
                            kernel.shape(),
                            pj.inv_h,
                            pj.dw_norm,
                            r,
                            inv_r,
                        );
                    qx -= (own + theirs) * dy;
                    qy += (own + theirs) * dx;
                });
                *out = [qx, qy];
            });
        mirror_to_ghosts(&mut self.stiffness_q, n, sources, |k, q| {
            mirrors[k].turn(*q)
        });
    }

    /// Accelerations: the symmetric internal force t with stabilisation, and the bed.
    ///
    /// The bed-following form is dv/dt = −t − [(g + v·K·v − t·∇b) / (1 + |∇b|²)] ∇b
    ///   = −t − g∇b − [(v·K·v − (t + g∇b)·∇b) / (1 + |∇b|²)] ∇b.
    /// The leading g∇b is taken as the same pair sum as t, applied to the bed:
    /// G_i = ρ* Σ_j V_j (b̃_j − b̃_i) (P_ij ∇W(h_i) + P_ji ∇W(h_j)) (ρ* = density per unit depth,
    /// b̃ the bed smoothed at the kernel's scale, `complete_force_bed`; P_ij the pair's pressure
    /// weights, P_i = g / (2 ρ* Ω_i) where the masses are equal, see `ForceInputs::at_with`). Then
    /// t + G = ρ* Σ_j V_j (d_j + b̃_j − b̃_i)(…) vanishes for a surface d + b̃ level up to the
    /// particles' zeroth-moment error, whatever the bed's shape: a lake at rest stays at rest.
    /// A pointwise ∇b would leave the O(h²) smoothing error of t unbalanced.
    /// At a wet/dry edge that error is the kernel's missing part, and G is completed there with
    /// the dry ground's elevation (see `ForceInputs::at_with`): the shoreline of a lake at rest
    /// is no longer pushed up its bank.
    /// ∇b in the bracket is G/g for the same reason; K is the bed interpolant's Hessian.
    #[inline(never)]
    fn compute_forces(&mut self, dt: f64) {
        let total = self.x.len();
        // Every point array cut to one length: one bounds check per neighbour serves them all.
        let inputs = ForceInputs {
            kernel: self.kernel,
            dpd: self.params.density_per_depth,
            points: &self.pair_points[..total],
            grad: &self.velocity_gradient[..total],
            lists: &self.lists,
            bed: &self.bed_under,
            surface: &self.bed,
            shear: if self.params.shear_correction != 0.0 {
                &self.shear_terms[..total]
            } else {
                &[]
            },
            shear_c: self.params.shear_correction * GRAVITY / (2.0 * self.params.density_per_depth),
            stiffness: if self.params.shear_stiffness != 0.0 {
                &self.stiffness_q[..total]
            } else {
                &[]
            },
            smoothing_rate_factor: &self.smoothing_rate_factor,
            dt,
        };
        let out = (
            &mut self.ax[..],
            &mut self.ay[..],
            &mut self.smoothing_rate[..],
        );
        // One pair loop per stabilisation and kernel, so neither is re-read for every pair.
        let muscl = match self.params.stabilization {
            Stabilization::LaxFriedrichsMuscl => {
                assert!(self.lists_pruned, "the force pass reads the pruned lists");
                true
            }
            Stabilization::ArtificialViscosity => false,
        };
        match (muscl, self.kernel.shape()) {
            (true, Shape::CubicSpline) => inputs.run::<true, CUBIC_SPLINE>(out),
            (true, Shape::Wendland1d) => inputs.run::<true, WENDLAND_1D>(out),
            (true, Shape::Wendland2d) => inputs.run::<true, WENDLAND_2D>(out),
            (false, Shape::CubicSpline) => inputs.run::<false, CUBIC_SPLINE>(out),
            (false, Shape::Wendland1d) => inputs.run::<false, WENDLAND_1D>(out),
            (false, Shape::Wendland2d) => inputs.run::<false, WENDLAND_2D>(out),
        }
    }

    /// Velocity of point j (fluid or ghost) at the end of a step.
    #[inline]
    pub(crate) fn velocity_of(&self, j: usize) -> (f64, f64) {
        if j < self.n {
            (self.vx[j], self.vy[j])
        } else if j - self.n >= self.ghost_source.len() {
            // A reservoir point (at rest) or an outfall point: as set for this step.
            (self.ux[j], self.uy[j])
        } else {
            let k = j - self.n;
            let s = self.ghost_source[k] as usize;
            self.ghost_mirror[k].vector(self.vx[s], self.vy[s])
        }
    }

    #[inline]
    pub(crate) fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Kinetic energy (J): Σ m |v|² / 2.
    pub fn kinetic_energy_j(&self) -> f64 {
        (0..self.n)
            .map(|i| 0.5 * self.mass[i] * (self.vx[i].powi(2) + self.vy[i].powi(2)))
            .sum()
    }

    /// Kinetic plus potential energy (J): Σ m (|v|²/2 + g b + g d / 2), and the lattice-shear
    /// stiffness's energy where it is on.
    pub fn energy_j(&self) -> f64 {
        let water: f64 = (0..self.n)
            .map(|i| {
                let b = self.bed.z(self.x[i], self.y[i]);
                let d = self.depth(i);
                self.mass[i]
                    * (0.5 * (self.vx[i].powi(2) + self.vy[i].powi(2)) + GRAVITY * (b + 0.5 * d))
            })
            .sum();
        water + self.stiffness_energy_j
    }

    pub fn has_invalid_state(&self) -> bool {
        (0..self.n).any(|i| {
            [
                self.x[i],
                self.y[i],
                self.vx[i],
                self.vy[i],
                self.density[i],
            ]
            .iter()
            .any(|v| !v.is_finite())
        })
    }
}

/// One pass of a step, run alone by [`Simulation::bench_pass`].
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pass {
    /// Reorder, ghosts, point index and neighbour lists (at zero time step).
    Neighbours,
    Density,
    VelocityGradients,
    Forces,
}

impl Simulation {
    /// Run one pass of a step on the current state: for the benchmarks (crates/sph/benches),
    /// not part of the solver's interface. The passes leave a consistent state behind.
    #[doc(hidden)]
    pub fn bench_pass(&mut self, pass: Pass) {
        self.friction_radius_valid = false;
        match pass {
            Pass::Neighbours => self.prepare_neighbours(0.0),
            Pass::Density => self.compute_density_widening(),
            Pass::VelocityGradients => self.compute_velocity_gradients(),
            Pass::Forces => self.compute_forces(self.previous_dt),
        }
    }
}

/// The lattice-shear correction's coefficient (`numerics.lattice_shear_correction`): fitted on
/// `kernel::tests::seed_lattice`'s model with this energy added (a scratch copy, BENCHMARKS.md
/// session 28) so that long waves along the rows of the cubic spline's square lattice at 1.2
/// spacings run true (1.0356 → 1.0000 in ω²; the diagonals 1.0183 → 1.0158), every wave of the
/// lattice staying stable (least ω² +4.5e-4, as without).
pub(crate) const SHEAR_CORRECTION: f64 = 0.096;
/// x0 of the correction's f(x) = x / (1 + x / x0), x = |D̄|²: the lattice's own excess stops
/// growing as x (about 0.09 x up to x = 0.004, 0.03 x at 0.08); on Stoker 2D at 0.1 m x0 =
/// 0.045 gave L1/h_l 2.5e-3 and 0.02 1.8e-3 (BENCHMARKS.md, session 28).
pub(crate) const SHEAR_SATURATION: f64 = 0.02;

/// The sweep of [`Simulation::compute_velocity_gradients`] for a kernel shape fixed at compile
/// time, four pairs at a time: each lane the scalar pair's operations in the same order, and
/// the sums over the lanes in list order (a pair outside h_i's support adds +0, which leaves
/// a sum that started at +0 as it is), so the bits are those of one pair at a time.
fn velocity_gradients<const SHAPE: u8>(
    points: &[PairPoint],
    kernel: Kernel,
    one_d: bool,
    gradients: &mut [[f64; 4]],
    lists: &mut NeighbourLists,
) {
    gradients
        .par_chunks_mut(CHUNK)
        .zip(lists.blocks.par_iter_mut())
        .enumerate()
        .for_each(|(c, (grads, block))| {
            for (k, grad) in grads.iter_mut().enumerate() {
                let i = c * CHUNK + k;
                let pi = &points[i];
                let at = kernel.at(pi.h);
                let splat = f64x4::splat;
                let (zero, two) = (f64x4::ZERO, splat(2.0));
                let (xi, yi, ui, vi) = (splat(pi.x), splat(pi.y), splat(pi.ux), splat(pi.uy));
                let (two_hi, inv_hi, dw_norm_i) =
                    (splat(2.0 * pi.h), splat(at.inv_h()), splat(at.dw_norm()));
                let mut b = [0.0; 4];
                let (mut gu, mut gv) = ([0.0; 2], [0.0; 2]);
                let list = block.entries_mut(k);
                let count = list.len();
                let mut kept = 0;
                for base in (0..count).step_by(LANES) {
                    let (js, filled) = lanes::group(list, base);
                    let nb = js.map(|j| &points[j as usize]);
                    let gather = |field: fn(&PairPoint) -> f64| lanes::gather(nb, field);
                    let (dx, dy) = (xi - gather(|p| p.x), yi - gather(|p| p.y));
                    let r = (dx * dx + dy * dy).sqrt();
                    let inv_r = f64x4::ONE / r;
                    let apart = r.simd_ne(zero);
                    let inside = apart & r.simd_lt(two_hi);
                    // The pairs the force pass uses: 0 < r < 2 max(h_i, h_j).
                    let keep = (inside | (apart & r.simd_lt(two * gather(|p| p.h)))).to_bitmask();
                    let f = gradient_factor_lanes::<SHAPE>(inv_hi, dw_norm_i, r, inv_r);
                    let (wx, wy) = (f * dx, f * dy);
                    let v = gather(|p| p.volume);
                    let (du, dv) = (gather(|p| p.ux) - ui, gather(|p| p.uy) - vi);
                    let terms = [
                        v * wx * dx,
                        v * wx * dy,
                        v * wy * dx,
                        v * wy * dy,
                        v * du * wx,
                        v * du * wy,
                        v * dv * wx,
                        v * dv * wy,
                    ]
                    .map(|t| inside.select(t, zero).to_array());
                    for (l, &j) in js[..filled].iter().enumerate() {
                        b[0] -= terms[0][l];
                        b[1] -= terms[1][l];
                        b[2] -= terms[2][l];
                        b[3] -= terms[3][l];
                        gu[0] += terms[4][l];
                        gu[1] += terms[5][l];
                        gv[0] += terms[6][l];
                        gv[1] += terms[7][l];
                        // In place, order kept: an entry is written at or before its own slot.
                        list[kept] = j;
                        kept += (keep >> l) as usize & 1;
                    }
                }
                block.set_len(k, kept);
                *grad = if one_d {
                    if b[0].abs() > 1e-12 {
                        [gu[0] / b[0], 0.0, 0.0, 0.0]
                    } else {
                        [gu[0], 0.0, 0.0, 0.0]
                    }
                } else {
                    let det = b[0] * b[3] - b[1] * b[2];
                    if det.abs() > 1e-6 * (b[0] * b[0] + b[3] * b[3]).max(1e-300) {
                        // g_raw = B ∇u  =>  ∇u = B⁻¹ g_raw.
                        let inv = [b[3] / det, -b[1] / det, -b[2] / det, b[0] / det];
                        let solve = |g: [f64; 2]| {
                            [inv[0] * g[0] + inv[1] * g[1], inv[2] * g[0] + inv[3] * g[1]]
                        };
                        let (su, sv) = (solve(gu), solve(gv));
                        [su[0], su[1], sv[0], sv[1]]
                    } else {
                        [gu[0], gu[1], gv[0], gv[1]]
                    }
                };
            }
        });
}

/// What the density pass reads (see [`Simulation::compute_density`]); `slope` is empty on a
/// plane, where the bed's departures are not summed.
struct DensityInputs<'a> {
    params: &'a Params,
    kernel: Kernel,
    x: &'a [f64],
    y: &'a [f64],
    mass: &'a [f64],
    lists: &'a NeighbourLists,
    /// The list radius and the wide search radius of each fluid particle.
    radius: &'a [f64],
    wide_radius: &'a [f64],
    /// See `Simulation::smoothing_constant` and `Simulation::smoothing_floor`.
    constant: &'a [f64],
    floor: &'a [f64],
    bed_z: &'a [f64],
    slope: &'a [[f64; 2]],
}

/// One fluid particle's results of the density pass.
struct DensityOut {
    density: f64,
    smoothing_length: f64,
    pressure: f64,
    force_bed: f64,
    rate_factor: f64,
    /// Stopped at a narrow list's limit that the wide lists would have let it pass: the step
    /// must be redone with those.
    narrow_limit_reached: bool,
}

impl DensityInputs<'_> {
    /// Particle i's density, smoothing length, pressure term, force bed and rate factor, from
    /// the warm start `warm` of ρ̃, with a per-thread buffer of its pairs.
    #[inline(always)]
    fn at(&self, i: usize, warm: f64, buffer: &mut DensityPairs) -> DensityOut {
        let p = self.params;
        let dim = p.dim as f64;
        let (x, y, mass, bed_z, slope) = (self.x, self.y, self.mass, self.bed_z, self.slope);
        let smooth_bed = !slope.is_empty();
        let h_limit = (0.5 * self.radius[i]).min(p.max_smoothing_length);
        let wide_limit = (0.5 * self.wide_radius[i]).min(p.max_smoothing_length);
        // The search radius covers the floor (`prepare_neighbours`).
        let h_floor = self.floor[i].min(h_limit);
        let reach = 2.0 * h_limit;
        let (xi, yi, bi, mi) = (x[i], y[i], bed_z[i], mass[i]);
        let [sx, sy] = if smooth_bed { slope[i] } else { [0.0; 2] };
        let list = self.lists.of(i);
        let count = list.len();
        buffer.resize(count.next_multiple_of(LANES));
        let DensityPairs {
            distance,
            mass: pair_mass,
            mass_min,
            departure: pair_departure,
        } = buffer;
        let splat = f64x4::splat;
        let (zero, xi4, yi4, mi4, reach4) =
            (f64x4::ZERO, splat(xi), splat(yi), splat(mi), splat(reach));
        // Four pairs at a time, into columns. A pair beyond reach (and a spare lane of the
        // last group) is given zero mass: its terms are then ±0, which leave the sums as they
        // are, so the bits are those of leaving it out. (Leaving it out compacted the columns
        // at a position that waited on each pair's square root.)
        for base in (0..count).step_by(LANES) {
            let (js, filled) = lanes::group(list, base);
            let js = js.map(|j| j as usize);
            let (rx, ry) = (
                lanes::gather_column(x, js) - xi4,
                lanes::gather_column(y, js) - yi4,
            );
            let r = (rx * rx + ry * ry).sqrt();
            let mj = lanes::gather_column(mass, js);
            let counted = r.simd_lt(reach4) & lanes::real(filled);
            // The bed's departure from what the two slopes predict (zero for any quadratic
            // bed; see `complete_force_bed`).
            let departure = if smooth_bed {
                let [tx, ty] = [0, 1].map(|c| {
                    f64x4::from_array(js.map(|j| slope.get(j).map_or([sx, sy][c], |s| s[c])))
                });
                let (sx4, sy4) = (splat(sx), splat(sy));
                lanes::gather_column(bed_z, js)
                    - splat(bi)
                    - f64x4::HALF * ((sx4 + tx) * rx + (sy4 + ty) * ry)
            } else {
                zero
            };
            let m_min = mj.simd_lt(mi4).select(mj, mi4);
            lanes::store(distance, base, r);
            lanes::store(pair_mass, base, counted.select(mj, zero));
            lanes::store(mass_min, base, counted.select(m_min, zero));
            lanes::store(pair_departure, base, departure);
        }
        let groups = count.next_multiple_of(LANES);
        // Newton–Raphson on the smoothing density ρ̃ = Σ min(m_i, m_j) W(h), h =
        // (constant / ρ̃)^(1/D); the density ρ = Σ m_j W(h) at the same h.
        let mut smoothing = warm;
        let mut h;
        let (mut smoothing_sum, mut smoothing_alpha);
        let (mut sum, mut alpha, mut departure);
        let mut iterations = 0;
        loop {
            h = smoothing_length_of(p, self.constant[i], smoothing)
                .min(h_limit)
                .max(h_floor);
            let at = self.kernel.at(h);
            (smoothing_sum, smoothing_alpha) = (0.0, 0.0);
            (sum, alpha, departure) = (0.0, 0.0, 0.0);
            // Beyond the support W and ∂W/∂r are zero: no test per pair. Four pairs at a
            // time, summed in list order: the bits of one pair at a time.
            for base in (0..groups).step_by(LANES) {
                let r = lanes::load(distance, base);
                let (m, m_min) = (lanes::load(pair_mass, base), lanes::load(mass_min, base));
                let (w, dw) = at.w_and_dw_lanes(r);
                let terms = [
                    m_min * w,
                    m_min * r * dw,
                    m * w,
                    m * r * dw,
                    m * w * lanes::load(pair_departure, base),
                ]
                .map(f64x4::to_array);
                #[allow(clippy::needless_range_loop)]
                for l in 0..LANES {
                    smoothing_sum += terms[0][l];
                    smoothing_alpha -= terms[1][l];
                    sum += terms[2][l];
                    alpha -= terms[3][l];
                    departure += terms[4][l];
                }
            }
            iterations += 1;
            let residual = smoothing - smoothing_sum;
            if residual.abs() <= DENSITY_TOLERANCE * smoothing
                || h >= h_limit
                || h <= h_floor
                || iterations == DENSITY_MAX_ITERATIONS
            {
                break;
            }
            let denominator = dim * residual + smoothing_alpha;
            let next = if denominator > 0.0 {
                smoothing * (1.0 - dim * residual / denominator)
            } else {
                smoothing_sum
            };
            smoothing = next.clamp(0.5 * smoothing, 2.0 * smoothing);
        }
        // 1 / Ω̃ = 1 − ψ̃, ψ̃ = (∂ρ/∂h) / (∂ρ̃/∂h + D ρ̃ / h) = (α − D ρ) / α̃ (the grad-h term
        // of ρ with h set by ρ̃), clamped as Ω is; 1 where h is pinned at a limit (it then does
        // not follow the particle's neighbours).
        let pinned = h >= h_limit || h <= h_floor || smoothing_alpha <= 0.0;
        let inv_omega = if pinned {
            1.0
        } else {
            ((smoothing_alpha - alpha + dim * sum) / smoothing_alpha)
                .clamp(1.0 / OMEGA_RANGE.1, 1.0 / OMEGA_RANGE.0)
        };
        // With h = (constant / ρ̃)^(1/D) following ρ̃, dρ̃/dt (1 − (Dρ̃ − α̃) / Dρ̃) is the rate
        // at fixed h: dρ̃/dt = (Dρ̃ / α̃) Σ min(m_i, m_j) u_ij · ∇W(h_i). Without this factor,
        // and with ρ's rate for ρ̃'s, the warm start missed the tolerance wherever Ω̃ or the
        // masses depart from a lattice's (thin films, inflows): two sums a particle instead
        // of one.
        let rate_factor = if pinned {
            1.0
        } else {
            (dim * smoothing_sum / smoothing_alpha).clamp(1.0 / OMEGA_RANGE.1, 1.0 / OMEGA_RANGE.0)
        };
        let shift = departure / sum;
        DensityOut {
            density: sum,
            smoothing_length: h,
            pressure: GRAVITY / (2.0 * p.density_per_depth) * inv_omega,
            // A plane's departures are rounding: keep its bed exactly, so that a planar bed's
            // run does not depend on the order of this sum.
            force_bed: if shift.abs() > PLANE_ROUNDING_M {
                bi + shift
            } else {
                bi
            },
            rate_factor,
            narrow_limit_reached: h >= h_limit && h_limit < wide_limit,
        }
    }
}

/// What the force pass reads (see [`Simulation::compute_forces`]).
struct ForceInputs<'a> {
    kernel: Kernel,
    dpd: f64,
    points: &'a [PairPoint],
    grad: &'a [[f64; 4]],
    lists: &'a NeighbourLists,
    bed: &'a [BedSample],
    surface: &'a crate::bed::BedSurface,
    /// See `Simulation::compute_shear`; empty when the correction is off.
    shear: &'a [ShearTerms],
    /// c g / 2ρ*.
    shear_c: f64,
    /// Q of `Simulation::compute_shear_stiffness` per point; empty when the stiffness is off.
    stiffness: &'a [[f64; 2]],
    /// See `Simulation::smoothing_rate_factor`.
    smoothing_rate_factor: &'a [f64],
    /// The step the accelerations are for (the edge relaxation is taken over it).
    dt: f64,
}

impl ForceInputs<'_> {
    /// a_x, a_y and dρ̃/dt of every fluid particle, with the MUSCL limiter or the artificial
    /// viscosity.
    fn run<const MUSCL: bool, const SHAPE: u8>(&self, out: (&mut [f64], &mut [f64], &mut [f64])) {
        out.into_par_iter()
            .enumerate()
            .for_each(|(i, (ax, ay, rate))| {
                let fixed_h_rate;
                (*ax, *ay, fixed_h_rate) = self.at::<MUSCL, SHAPE>(i);
                *rate = fixed_h_rate * self.smoothing_rate_factor[i];
            });
    }

    /// The pair loop, four pairs at a time in vector lanes (one pair at a time left the loop
    /// waiting on each pair's chain of square roots and divisions), over a per-thread scratch
    /// of the columns that the edge tests and the optional terms read again.
    #[inline(always)]
    fn at<const MUSCL: bool, const SHAPE: u8>(&self, i: usize) -> (f64, f64, f64) {
        FORCE_PAIRS.with_borrow_mut(|scratch| self.at_with::<MUSCL, SHAPE>(i, scratch))
    }

    #[inline(always)]
    fn at_with<const MUSCL: bool, const SHAPE: u8>(
        &self,
        i: usize,
        scratch: &mut ForcePairs,
    ) -> (f64, f64, f64) {
        let (kernel, dpd, g) = (self.kernel, self.dpd, GRAVITY);
        // As the density pass writes P = g / (2 ρ*) where h is pinned: the difference is then 0.
        let half_g = g / (2.0 * dpd);
        let (points, grad, lists, bed) = (self.points, self.grad, self.lists, self.bed);
        let me = &points[i];
        let (hi, p_own, mi, inv_mi) = (me.h, me.pressure, me.mass, me.inv_mass);
        let at_i = kernel.at(hi);
        let (xi, yi, ui, vi) = (me.x, me.y, me.ux, me.uy);
        let (ci, rho_i, bi) = (me.signal_speed, me.density, me.bed_z);
        let gi = grad[i];
        let list = lists.of(i);
        let count = list.len();
        scratch.resize(count.next_multiple_of(LANES));
        let ForcePairs {
            dx: pair_dx,
            dy: pair_dy,
            distance,
            inv_distance,
            factor_i,
            factor_j,
        } = scratch;
        let (mut tx, mut ty, mut dr) = (0.0, 0.0, 0.0);
        let (mut bx, mut by) = (0.0, 0.0);
        let (mut mx, mut my) = (0.0, 0.0);
        let splat = f64x4::splat;
        let (zero, half) = (f64x4::ZERO, f64x4::HALF);
        let (xi4, yi4, ui4, vi4) = (splat(xi), splat(yi), splat(ui), splat(vi));
        let (hi4, ci4, rho_i4, bi4) = (splat(hi), splat(ci), splat(rho_i), splat(bi));
        let (mi4, inv_mi4, p_own4, half_g4) =
            (splat(mi), splat(inv_mi), splat(p_own), splat(half_g));
        let (inv_hi4, dw_norm_i4) = (splat(at_i.inv_h()), splat(at_i.dw_norm()));
        // Four pairs at a time, each lane the scalar pair's operations in the same order; the
        // sums then take the lanes in list order, so the bits are those of one pair at a time.
        // The last group repeats the last neighbour in its spare lanes, which are not summed.
        for base in (0..count).step_by(LANES) {
            let (js, filled) = lanes::group(list, base);
            let js = js.map(|j| j as usize);
            let nb = js.map(|j| &points[j]);
            let gather = |field: fn(&PairPoint) -> f64| lanes::gather(nb, field);
            let (dx, dy) = (xi4 - gather(|p| p.x), yi4 - gather(|p| p.y));
            let r2 = dx * dx + dy * dy;
            let hj = gather(|p| p.h);
            let (du, dv) = (ui4 - gather(|p| p.ux), vi4 - gather(|p| p.uy));
            let sj = gather(|p| p.signal_speed);
            let signal = ci4.simd_gt(sj).select(ci4, sj);
            let mean_density = half * (rho_i4 + gather(|p| p.density));
            let eta = splat(0.1 * 0.5) * (hi4 + hj);
            let r = r2.sqrt();
            let inv_r = f64x4::ONE / r;
            let pi_ij = if MUSCL {
                // δ (1 − φ), φ = (clamp(r_i, 0, 1) + clamp(r_j, 0, 1)) / 2 with
                // r = (∇u · x_ij) / δ. δ clamp(a / δ, 0, 1) is a clamped between
                // 0 and δ: the same limiter without a division.
                let gj: [f64x4; 4] =
                    std::array::from_fn(|c| f64x4::from_array(js.map(|j| grad[j][c])));
                let limit = |di: [f64; 2], dj: [f64x4; 2], delta: f64x4| -> f64x4 {
                    let positive = delta.simd_gt(zero);
                    let (lo, hi) = (positive.select(zero, delta), positive.select(delta, zero));
                    let ai = splat(di[0]) * dx + splat(di[1]) * dy;
                    let aj = dj[0] * dx + dj[1] * dy;
                    let between = |a: f64x4| {
                        let a = a.simd_lt(lo).select(lo, a);
                        a.simd_gt(hi).select(hi, a)
                    };
                    let limited = delta - half * (between(ai) + between(aj));
                    delta.abs().simd_lt(splat(1e-12)).select(zero, limited)
                };
                let su = limit([gi[0], gi[1]], [gj[0], gj[1]], du);
                let sv = limit([gi[2], gi[3]], [gj[2], gj[3]], dv);
                let numerator = -signal * (su * dx + sv * dy);
                numerator / (mean_density * (r2 + eta * eta).sqrt())
            } else {
                let approach = du * dx + dv * dy;
                let mu = half * (hi4 + hj) * approach / (r2 + eta * eta);
                let viscous = splat(-ARTIFICIAL_VISCOSITY) * signal * mu / mean_density;
                approach.simd_lt(zero).select(viscous, zero)
            };
            let fi = gradient_factor_lanes::<SHAPE>(inv_hi4, dw_norm_i4, r, inv_r);
            let fj = gradient_factor_lanes::<SHAPE>(
                gather(|p| p.inv_h),
                gather(|p| p.dw_norm),
                r,
                inv_r,
            );
            let (mj, inv_mj, pressure_j) = (
                gather(|p| p.mass),
                gather(|p| p.inv_mass),
                gather(|p| p.pressure),
            );
            let positive = lanes::positive;
            // From the Lagrangian with h set by ρ̃: a_i = −(g / 2ρ*) Σ_j m_j
            // [(1 − ψ̃_i min(m_i / m_j, 1)) ∇W(h_i) + (1 − ψ̃_j min(m_j / m_i, 1)) ∇W(h_j)],
            // Σ m_j (∇W(h_i) / Ω_i + ∇W(h_j) / Ω_j) where the masses are equal. Both weights
            // are the pair's, so the pair's forces stay opposite. g ψ̃ / 2ρ* = g / 2ρ* − P.
            let pi = p_own4 + (half_g4 - p_own4) * positive(f64x4::ONE - mi4 * inv_mj);
            let pj = pressure_j + (half_g4 - pressure_j) * positive(f64x4::ONE - mj * inv_mi4);
            let coef = mj * ((pi + half * pi_ij) * fi + (pj + half * pi_ij) * fj);
            let volume_j = gather(|p| p.volume);
            let bed_coef =
                splat(dpd) * volume_j * (gather(|p| p.bed_z) - bi4) * (pi * fi + pj * fj);
            // M = Σ V_j (P_i ∇W(h_i) + P_j ∇W(h_j)): zero for a full kernel, pointing inward
            // where it is cut off.
            let moment = volume_j * (pi * fi + pj * fj);
            let m_min = mj.simd_lt(mi4).select(mj, mi4);
            let terms = [
                coef * dx,
                coef * dy,
                bed_coef * dx,
                bed_coef * dy,
                moment * dx,
                moment * dy,
                m_min * (du * dx + dv * dy) * fi,
            ]
            .map(f64x4::to_array);
            // The gradient pass pruned the MUSCL lists to these pairs already.
            let interacts = if MUSCL {
                u32::MAX
            } else {
                let two = splat(2.0);
                let outside = r.simd_ge(two * hi4) & r.simd_ge(two * hj);
                !(r.simd_eq(zero) | outside).to_bitmask()
            };
            #[allow(clippy::needless_range_loop)]
            for l in 0..filled {
                if interacts & (1 << l) == 0 {
                    continue;
                }
                tx += terms[0][l];
                ty += terms[1][l];
                bx += terms[2][l];
                by += terms[3][l];
                mx += terms[4][l];
                my += terms[5][l];
                dr += terms[6][l];
            }
            for (column, v) in [
                (&mut *pair_dx, dx),
                (&mut *pair_dy, dy),
                (&mut *distance, r),
                (&mut *inv_distance, inv_r),
                (&mut *factor_i, fi),
                (&mut *factor_j, fj),
            ] {
                lanes::store(column, base, v);
            }
        }
        let (distance, pair_dx, pair_dy) =
            (&distance[..count], &pair_dx[..count], &pair_dy[..count]);
        if !self.shear.is_empty() || !self.stiffness.is_empty() {
            let (stiffness, shear) = self.optional_pair_terms::<MUSCL, SHAPE>(
                i,
                list,
                (pair_dx, pair_dy),
                (distance, &inv_distance[..count]),
                (&factor_i[..count], &factor_j[..count]),
            );
            if !self.stiffness.is_empty() {
                // a = F / m, and the pass returns −t.
                tx -= stiffness[0] * inv_mi;
                ty -= stiffness[1] * inv_mi;
            }
            if !self.shear.is_empty() {
                // F = −∂V/∂x = c (g / 2ρ*) Σ Λ · ∂D/∂x; t = −F / m.
                tx -= self.shear_c * shear[0] * inv_mi;
                ty -= self.shear_c * shear[1] * inv_mi;
            }
        }

        let b = &bed[i];
        // Where dry ground cuts the kernel off, G counts the missing part as level with b_i,
        // and t + G keeps ρ* d_i M: the water at a shoreline is pushed up its bank. At an
        // edge particle (no interacting neighbour more than h beyond along −M; a full kernel
        // has them out to 2h on every side, ghosts and buffers included) the missing part is
        // completed with the ground it stands for, −ρ* (b_m − b_i) M: b_m the bed at the
        // missing part's centroid (3/4 h outward along −M, from a half-plane cut of the cubic
        // spline: 0.75 h in 1D, 0.73 h in 2D), no higher than the water's surface. On level
        // ground the rise is zero and the pairs need not be looked at again; inside the water
        // M is the lattice's small error, not a missing part, and nothing is added.
        let m_norm = (mx * mx + my * my).sqrt();
        let rise = || {
            let c = self.kernel.half_cut_centroid() * hi / m_norm;
            // Both elevations pointwise: the smoothed bed's shift is the same for the two.
            (self.surface.z(xi - c * mx, yi - c * my) - b.z).min(rho_i / dpd)
        };
        let edge_particle = || {
            let (ox, oy) = (-mx / m_norm, -my / m_norm);
            // Over the pairs that interact (the lists hold a margin more, wider or narrower);
            // x_j − x_i = −(dx, dy).
            let farthest = list
                .iter()
                .enumerate()
                .filter(|&(k, &j)| distance[k] < 2.0 * hi.max(points[j as usize].h))
                .map(|(k, _)| -(pair_dx[k] * ox + pair_dy[k] * oy))
                .fold(f64::NEG_INFINITY, f64::max);
            farthest < hi
        };
        // The same rise and test in the order that costs less: a plane's elevation is a
        // product, and on a level plane the rise is zero (the pairs need not be looked at
        // again); a grid's is a bicubic that only edge particles need (on EA test 2, 6 % of
        // a run's time).
        // The rise to complete with, where the particle is at an edge and the rise is not zero.
        let edge_rise = if m_norm > 0.0 && self.surface.is_plane() {
            Some(rise()).filter(|&rise| rise != 0.0 && edge_particle())
        } else if m_norm > 0.0 && edge_particle() {
            Some(rise()).filter(|&rise| rise != 0.0)
        } else {
            None
        };
        if let Some(rise) = edge_rise {
            bx -= dpd * rise * mx;
            by -= dpd * rise * my;
        }
        let (u, v) = (ui, vi);
        let curvature = u * u * b.d2z_dx2 + 2.0 * u * v * b.d2z_dxdy + v * v * b.d2z_dy2;
        let (sx, sy) = (bx / g, by / g);
        let slope2 = sx * sx + sy * sy;
        // Taken before the bed-following projection, as a force along the ground.
        let (rx, ry) = match edge_rise {
            Some(_) if slope2 <= EDGE_RELAXATION_MAX_SLOPE2 => {
                self.edge_relaxation::<SHAPE>(i, list, distance)
            }
            _ => (0.0, 0.0),
        };
        let (nx, ny) = (tx + bx - rx, ty + by - ry);
        let correction = (curvature - (nx * sx + ny * sy)) / (1.0 + slope2);
        (-nx - correction * sx, -ny - correction * sy, dr)
    }

    /// The optional pairs' terms of the force pass, over the columns its lanes wrote: the
    /// stiffness's Σ (its force, before 1 / m) and the lattice-shear correction's Σ Λ · ∂D/∂x
    /// ([0, 0] for an option that is off).
    #[inline(never)]
    fn optional_pair_terms<const MUSCL: bool, const SHAPE: u8>(
        &self,
        i: usize,
        list: &[u32],
        (pair_dx, pair_dy): (&[f64], &[f64]),
        (distance, inv_distance): (&[f64], &[f64]),
        (factor_i, factor_j): (&[f64], &[f64]),
    ) -> ([f64; 2], [f64; 2]) {
        let points = self.points;
        let me = &points[i];
        let hi = me.h;
        let at_i = self.kernel.at(hi);
        let shear_on = !self.shear.is_empty();
        let (mut cx, mut cy) = (0.0, 0.0);
        let stiff_on = !self.stiffness.is_empty();
        let (mut kx, mut ky) = (0.0, 0.0);
        let (qi, w_norm_i, v_i) = if stiff_on {
            (self.stiffness[i], at_i.dw_norm() / at_i.inv_h(), me.volume)
        } else {
            ([0.0; 2], 0.0, 0.0)
        };
        for (k, &j) in list.iter().enumerate() {
            let nb = &points[j as usize];
            let r = distance[k];
            let hj = nb.h;
            // The gradient pass pruned the MUSCL lists to these pairs already.
            if !MUSCL && (r == 0.0 || (r >= 2.0 * hi && r >= 2.0 * hj)) {
                continue;
            }
            let (dx, dy) = (pair_dx[k], pair_dy[k]);
            let inv_r = inv_distance[k];
            let (fi, fj) = (factor_i[k], factor_j[k]);
            if shear_on {
                // Λ_i · ∂D_i/∂x_i + Λ_j · ∂D_j/∂x_i of this pair (see `compute_shear`):
                // ∂D/∂x = [∇W (e − D) + W ∂e/∂x] / t, e = e^{2iθ}, ∂θ/∂x_i = (−dy, dx) / r²,
                // and W / t = w(q) / Σ w.
                let (si, sj) = (&self.shear[i], &self.shear[j as usize]);
                let inv_r2 = inv_r * inv_r;
                let (ea, eb) = ((dx * dx - dy * dy) * inv_r2, 2.0 * dx * dy * inv_r2);
                let wi = unit_w_of::<SHAPE>(r * at_i.inv_h());
                let wj = unit_w_of::<SHAPE>(r * nb.inv_h);
                let radial =
                    |s: &ShearTerms| s.lambda_t[0] * ea + s.lambda_t[1] * eb - s.lambda_d_t;
                let turn = |s: &ShearTerms| s.lambda_w[1] * ea - s.lambda_w[0] * eb;
                let radial = radial(si) * fi + radial(sj) * fj;
                let turn = 2.0 * inv_r2 * (wi * turn(si) + wj * turn(sj));
                cx += radial * dx - turn * dy;
                cy += radial * dy + turn * dx;
            }
            if stiff_on {
                // −∂E/∂x_i through M_i and M_j: (V_j / h_i) [W(h_i) Q_i + f_i x_ij (x_ij · Q_i)]
                // − (V_i / h_j) [W(h_j) Q_j + f_j x_ij (x_ij · Q_j)].
                let qj = self.stiffness[j as usize];
                let w_i = w_norm_i * unit_w_of::<SHAPE>(r * at_i.inv_h());
                let w_j = nb.dw_norm / nb.inv_h * unit_w_of::<SHAPE>(r * nb.inv_h);
                let (di, dj) = (dx * qi[0] + dy * qi[1], dx * qj[0] + dy * qj[1]);
                let (si, sj) = (nb.volume * at_i.inv_h(), v_i * nb.inv_h);
                kx += si * (w_i * qi[0] + fi * dx * di) - sj * (w_j * qj[0] + fj * dx * dj);
                ky += si * (w_i * qi[1] + fi * dy * di) - sj * (w_j * qj[1] + fj * dy * dj);
            }
        }
        ([kx, ky], [cx, cy])
    }

    /// The acceleration that relaxes a completed edge particle's velocity towards the kernel
    /// mean of its neighbours' (Σ V_j W_ij u_j / Σ V_j W_ij at h_i), (0, 0) where nothing is to
    /// be done.
    ///
    /// The completion is a force that no neighbour feels back. On a bank at rest it fed a mode
    /// along the shore (the shoreline row moving along it, the row behind across it) that grew
    /// from round-off at 0.13–0.22 /s until the shoreline rows slid down the bank; without the
    /// completion the lake stayed at rest but the Thacker tests failed (BENCHMARKS.md, session
    /// 33). Where its rise is capped at the particle's depth, the completion turns the
    /// particle's pressure and bed force into the difference form ρ* Σ_j V_j (η_j − η_i)
    /// (P_i ∇W(h_i) + P_j ∇W(h_j)), η = d + b̃: zero for a level surface on a cut kernel, but
    /// not the gradient of an energy; giving it a reaction, or making this relaxation a pair
    /// damping, did not stop the mode (BENCHMARKS.md, session 35). The relaxation damps the
    /// mode and leaves a uniform flow as it is. Its rate is
    /// γ = α c_i / h_i (1 − Fr_i), Fr_i = |u_i| / √(g d_i): still water only, so a front running
    /// onto dry ground keeps its speed (down a 10 % slope the relaxation without the Froude
    /// factor slowed the leading particle by 12 %). Over the step it is the exact exponential,
    /// (1 − e^{−γΔt}) / Δt, which cannot overshoot whatever γΔt (the plain rate drove EA test
    /// 3's edge particles to 1e22 m/s). Left out on banks steeper than 1:1, where the
    /// bed-following motion weighs a force along the ground by 1 + |∇b|² (a particle on a 1:500
    /// ramp climbed its step at 0.7 m/s).
    #[inline(never)]
    fn edge_relaxation<const SHAPE: u8>(
        &self,
        i: usize,
        list: &[u32],
        distance: &[f64],
    ) -> (f64, f64) {
        let me = &self.points[i];
        let still_speed = (GRAVITY * me.density / self.dpd).sqrt();
        let speed = norm(me.ux, me.uy);
        let stillness = 1.0 - speed / still_speed;
        // (NaN where the particle holds no water: nothing to relax.)
        if stillness.is_nan() || stillness <= 0.0 || self.dt <= 0.0 {
            return (0.0, 0.0);
        }
        let gamma = EDGE_RELAXATION * me.signal_speed / me.h * stillness;
        let inv_h = me.inv_h;
        let (mut weight, mut u, mut v) = (0.0, 0.0, 0.0);
        for (&j, &r) in list.iter().zip(distance) {
            let q = r * inv_h;
            if q >= 2.0 {
                continue;
            }
            let nb = &self.points[j as usize];
            let w = nb.volume * unit_w_of::<SHAPE>(q);
            weight += w;
            u += w * nb.ux;
            v += w * nb.uy;
        }
        if weight <= 0.0 {
            return (0.0, 0.0);
        }
        let rate = -(-gamma * self.dt).exp_m1() / self.dt;
        (rate * (u / weight - me.ux), rate * (v / weight - me.uy))
    }
}

/// What the gradient and force passes read of a point j, in one record: the neighbour loops
/// then gather from one array (one base register, one or two cache lines per neighbour)
/// instead of thirteen, which left the loop spilling and reloading array pointers.
#[derive(Debug, Clone, Copy, Default)]
struct PairPoint {
    x: f64,
    y: f64,
    ux: f64,
    uy: f64,
    h: f64,
    /// The kernel factors 1 / h and σ / h^(D+1): the force pass multiplies by its neighbours'
    /// instead of dividing by their h.
    inv_h: f64,
    dw_norm: f64,
    /// c + |u|, for the stabilisation.
    signal_speed: f64,
    density: f64,
    mass: f64,
    /// The pressure term g / (2 ρ* Ω̃) and 1 / m (see `Simulation::pressure`).
    pressure: f64,
    inv_mass: f64,
    /// m / ρ (area in 2D, length in 1D).
    volume: f64,
    bed_z: f64,
}

/// |(x, y)|. `f64::hypot` guards against overflow that cannot happen here, at several times
/// the cost, and it sat in every pair loop.
#[inline(always)]
pub(crate) fn norm(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// h = (h^D ρ̃ / ρ̃)^(1/D), capped (ρ̃ the smoothing density, see `Simulation::smoothing_constant`;
/// ρ itself for a particle on a lattice of its own mass).
#[inline]
fn smoothing_length_of(p: &Params, constant: f64, smoothing_density: f64) -> f64 {
    let ratio = constant / smoothing_density;
    let h = if p.dim == 1 { ratio } else { ratio.sqrt() };
    h.min(p.max_smoothing_length)
}

/// The search radius the finest level of the point index is sized for: the largest one when
/// they are all within 1.5 times the 90th percentile (a near-uniform flow then sits on one
/// level, not split between two), else the 90th percentile, so the few wide supports of thin
/// water do not widen every search. Percentiles from at most about 4,096 evenly strided samples.
fn typical(radius: &[f64], scratch: &mut Vec<f64>) -> f64 {
    if radius.is_empty() {
        return 1.0;
    }
    let stride = (radius.len() / 4096).max(1);
    scratch.clear();
    scratch.extend(radius.iter().step_by(stride).copied());
    let k = (scratch.len() * 9 / 10).min(scratch.len() - 1);
    let (_, &mut p90, _) = scratch.select_nth_unstable_by(k, |a, b| a.total_cmp(b));
    let largest = radius.par_iter().cloned().reduce(|| 0.0, f64::max);
    let v = if largest <= 1.5 * p90 { largest } else { p90 };
    v.max(1e-12)
}

/// A point's sums for the lattice-shear correction (see `Simulation::compute_shear`): its D,
/// and 1 / t and 1 / Σ w (t = Σ_j W_ij = σ/h² Σ_j w(q_ij), j ≠ i).
#[derive(Debug, Clone, Copy, Default)]
struct ShearPoint {
    d: [f64; 2],
    inv_t: f64,
    inv_w: f64,
}

/// What the force pass reads of a point for the lattice-shear correction: Λ / t, (Λ · D) / t
/// and Λ / Σ w.
#[derive(Debug, Clone, Copy, Default)]
struct ShearTerms {
    lambda_t: [f64; 2],
    lambda_d_t: f64,
    lambda_w: [f64; 2],
}

/// Whose smoothing length a pair's weight takes in [`kernel_sum`].
#[derive(Clone, Copy, PartialEq, Eq)]
enum WeightAt {
    Own,
    Neighbour,
}

/// (Σ_j w(q_ij) v_j, Σ_j w(q_ij)) over point i and its listed neighbours (w(0) = 1 for i
/// itself), q at i's own smoothing length or at each neighbour's: the lattice-shear
/// correction's kernel average and its adjoint (the cubic spline's w, the only kernel fitted).
fn kernel_sum(
    points: &[PairPoint],
    lists: &NeighbourLists,
    i: usize,
    at: WeightAt,
    value: impl Fn(usize) -> [f64; 2],
) -> ([f64; 2], f64) {
    let pi = &points[i];
    let ([mut a, mut b], mut t) = (value(i), 1.0);
    for &j in lists.of(i) {
        let j = j as usize;
        if j == i {
            continue;
        }
        let pj = &points[j];
        let inv_h = if at == WeightAt::Own {
            pi.inv_h
        } else {
            pj.inv_h
        };
        let w = unit_w_of::<CUBIC_SPLINE>(norm(pi.x - pj.x, pi.y - pj.y) * inv_h);
        let v = value(j);
        a += w * v[0];
        b += w * v[1];
        t += w;
    }
    ([a, b], t)
}

/// The first `source.len()` ghosts after the `n` fluid points of `points` ← `image(k, their
/// source)`, in parallel; the points after them are left as they are.
fn mirror_to_ghosts<T: Copy + Send + Sync>(
    points: &mut [T],
    n: usize,
    source: &[u32],
    image: impl Fn(usize, &T) -> T + Sync,
) {
    let (fluid, ghosts) = points.split_at_mut(n);
    ghosts[..source.len()]
        .par_iter_mut()
        .enumerate()
        .for_each(|(k, g)| *g = image(k, &fluid[source[k] as usize]));
}

/// `pair(j, point j, dx, dy, r)` for each listed neighbour j of point i at r > 0, with
/// (dx, dy) = x_i − x_j: the lattice-shear stiffness's three gathers.
#[inline(always)]
fn for_each_pair(
    points: &[PairPoint],
    lists: &NeighbourLists,
    i: usize,
    mut pair: impl FnMut(usize, &PairPoint, f64, f64, f64),
) {
    let pi = &points[i];
    for &j in lists.of(i) {
        let j = j as usize;
        let pj = &points[j];
        let (dx, dy) = (pi.x - pj.x, pi.y - pj.y);
        let r = norm(dx, dy);
        if r > 0.0 {
            pair(j, pj, dx, dy, r);
        }
    }
}

/// ghost k ← fluid[source k], in parallel.
fn copy_to_ghosts(fluid: &[f64], ghosts: &mut [f64], source: &[u32]) {
    ghosts
        .par_iter_mut()
        .with_min_len(1024)
        .zip(source.par_iter())
        .for_each(|(g, &s)| *g = fluid[s as usize]);
}

/// Below this the smoothed bed's shift is a plane's rounding (see `complete_force_bed`).
const PLANE_ROUNDING_M: f64 = 1e-12;

/// The steepest slope (84°) a departure takes from the bed's own slopes. A point on a step's
/// ramp has the ramp's slope (500 for the 1 mm ramp of a 0.5 m step), and its prediction over
/// a kernel would be an error of several times the step, switched on and off as particles
/// cross the ramp: at 2.5 mm spacing that lake gained 823 J and reached 0.45 m/s; capped,
/// 0.04 m/s. Every bed meant for the bed-following equations is far below it (the EA DEMs'
/// steepest cell-to-cell slope is 0.016), and keeps its bits.
const SLOPE_CAP: f64 = 10.0;

thread_local! {
    /// Per-thread columns of the pairs for the density iterations.
    static PAIRS: std::cell::RefCell<DensityPairs> = std::cell::RefCell::new(DensityPairs::default());
    /// Per-thread per-pair scratch of the force pass.
    static FORCE_PAIRS: std::cell::RefCell<ForcePairs> = std::cell::RefCell::new(ForcePairs::default());
}

/// One particle's pairs in the density iterations (see `DensityInputs::at`), in columns that
/// the lanes load: the buffers only grow.
#[derive(Debug, Default)]
struct DensityPairs {
    distance: Vec<f64>,
    mass: Vec<f64>,
    /// min(m_i, m_j).
    mass_min: Vec<f64>,
    /// The bed's departure from the two slopes' prediction.
    departure: Vec<f64>,
}

impl DensityPairs {
    fn resize(&mut self, count: usize) {
        let columns = [
            &mut self.distance,
            &mut self.mass,
            &mut self.mass_min,
            &mut self.departure,
        ];
        grow_columns(columns, count);
    }
}

/// Grow each column of a per-thread pair scratch to at least `count` entries (they only grow).
fn grow_columns<const N: usize>(columns: [&mut Vec<f64>; N], count: usize) {
    for column in columns {
        if column.len() < count {
            column.resize(count, 0.0);
        }
    }
}

/// One particle's pairs in the force pass (see `ForceInputs::at`), in columns its lanes write
/// and the edge tests and optional terms read: the buffers only grow.
#[derive(Debug, Default)]
struct ForcePairs {
    dx: Vec<f64>,
    dy: Vec<f64>,
    /// r.
    distance: Vec<f64>,
    /// 1 / r.
    inv_distance: Vec<f64>,
    /// ∂W/∂r / r at h_i and at h_j.
    factor_i: Vec<f64>,
    factor_j: Vec<f64>,
}

impl ForcePairs {
    fn resize(&mut self, count: usize) {
        let columns = [
            &mut self.dx,
            &mut self.dy,
            &mut self.distance,
            &mut self.inv_distance,
            &mut self.factor_i,
            &mut self.factor_j,
        ];
        grow_columns(columns, count);
    }
}

/// Manning friction as a point-implicit factor.
struct FrictionModel<'a> {
    manning: &'a ManningField,
    dim: u8,
    density_per_depth: f64,
    width: f64,
    min_depth: f64,
}

impl<'a> FrictionModel<'a> {
    fn new(p: &Params, manning: &'a ManningField) -> Self {
        FrictionModel {
            manning,
            dim: p.dim,
            density_per_depth: p.density_per_depth,
            width: p.channel_width_m,
            min_depth: p.min_friction_depth_m,
        }
    }

    /// R^{4/3}, R the hydraulic radius at this density (the depth in 2D), at least the
    /// minimum friction depth.
    #[inline]
    fn radius_power(&self, density: f64) -> f64 {
        let depth = density / self.density_per_depth;
        let radius = if self.dim == 1 {
            self.width * depth / (self.width + 2.0 * depth)
        } else {
            depth
        };
        radius.max(self.min_depth).powf(4.0 / 3.0)
    }

    /// The factor s with v_new = s w, where w is the velocity before friction, from backward
    /// Euler in the friction alone: v_new (1 + Δt k |v_new|) = w with k = g n² / R^{4/3}, so
    /// s = 2 / (1 + √(1 + 4 Δt k |w|)), in (0, 1]: friction slows, never reverses. Evaluating
    /// |v| at w instead (the linearised form) biases a steady flow: k v² = a / (1 + Δt a / v),
    /// 1.6 % slow and 1.7 % deep in the M2 channel at 100 m spacing. `radius_power` is R^{4/3}
    /// ([`Self::radius_power`]).
    #[inline]
    fn factor(&self, x: f64, y: f64, radius_power: f64, vx: f64, vy: f64, dt: f64) -> f64 {
        let n = self.manning.at(x, y);
        if n == 0.0 {
            return 1.0;
        }
        let stiffness = dt * GRAVITY * n * n * norm(vx, vy) / radius_power;
        2.0 / (1.0 + (1.0 + 4.0 * stiffness).sqrt())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The SPH density and Ω on a regular lattice at h = 1.2 spacings (the buffers' spacing
    /// and pressure term), summed directly: 1D 1.0018 and 1.0205, 2D 0.99976 and 0.9910 (the
    /// sums checked by hand: 1D (1 + 2 x 0.39236 + 2 x 0.00926) x 2 / (3 x 1.2)).
    #[test]
    fn lattice_sums_of_the_cubic_spline() {
        let (sum_1d, omega_1d) = lattice_sums(&Kernel::cubic_spline(1), 1, 1.2);
        let (sum_2d, omega_2d) = lattice_sums(&Kernel::cubic_spline(2), 2, 1.2);
        assert!((sum_1d - 1.0018).abs() < 1e-4, "1D sum {sum_1d}");
        assert!((omega_1d - 1.0205).abs() < 1e-4, "1D {omega_1d}");
        assert!((sum_2d - 0.99976).abs() < 1e-5, "2D sum {sum_2d}");
        assert!((omega_2d - 0.9910).abs() < 1e-4, "2D {omega_2d}");
    }

    /// 2D parameters for the friction tests.
    fn params_2d() -> Params {
        Params {
            dim: 2,
            density_per_depth: WATER_DENSITY,
            channel_width_m: 1.0,
            cfl: 0.4,
            smoothing_ratio: 1.2,
            min_friction_depth_m: 1e-4,
            stabilization: Stabilization::LaxFriedrichsMuscl,
            kernel: KernelShape::CubicSpline,
            spacing_m: 0.1,
            max_smoothing_length: 1.0,
            shear_correction: 0.0,
            shear_stiffness: 0.0,
        }
    }

    #[test]
    fn friction_factor_slows_but_never_reverses() {
        let manning = ManningField::Uniform(0.1);
        let p = params_2d();
        let f = FrictionModel::new(&p, &manning);
        for depth in [1e-6, 1e-3, 0.1, 10.0] {
            for speed in [0.0, 1e-3, 1.0, 50.0] {
                for dt in [1e-4, 1.0, 1e3] {
                    let r = f.radius_power(depth * WATER_DENSITY);
                    let s = f.factor(0.0, 0.0, r, speed, 0.0, dt);
                    assert!(s > 0.0 && s <= 1.0, "factor {s}");
                }
            }
        }
        // Explicit friction would reverse this thin, fast sheet in one step (Δt k |v| = 49);
        // backward Euler slows it to the root of v (1 + Δt k v) = 5 m/s, 0.665 m/s.
        let s = f.factor(
            0.0,
            0.0,
            f.radius_power(1e-3 * WATER_DENSITY),
            5.0,
            0.0,
            0.01,
        );
        let (v, dt_k) = (5.0 * s, 0.01 * GRAVITY * 0.01 / 1e-3_f64.powf(4.0 / 3.0));
        assert!((v * (1.0 + dt_k * v) - 5.0).abs() < 1e-12 && v < 0.7, "{v}");
    }

    #[test]
    fn friction_balances_the_slope_at_manning_speed_whatever_the_step() {
        // Uniform flow: kicks of a = g S0 with friction converge to g n² v² / R^{4/3} = g S0.
        let manning = ManningField::Uniform(0.02);
        let p = params_2d();
        let f = FrictionModel::new(&p, &manning);
        let (depth, slope): (f64, f64) = (2.0, 1e-3);
        let exact = depth.powf(2.0 / 3.0) * slope.sqrt() / 0.02;
        for dt in [0.5, 3.0, 30.0] {
            let mut v = 0.0;
            for _ in 0..100_000 {
                let w = v + dt * GRAVITY * slope;
                v = w * f.factor(0.0, 0.0, f.radius_power(depth * WATER_DENSITY), w, 0.0, dt);
            }
            assert!((v - exact).abs() <= 1e-9 * exact, "dt {dt}: {v} vs {exact}");
        }
    }
}

/// The ghosts `add_ghosts` leaves out are in no list: farther from every fluid particle than
/// both the particle's search radius and their source's (the wide radii, which bound the
/// narrow lists' too), on a scene whose thin fronts make the step's largest radius many times
/// the typical one.
#[cfg(test)]
mod ghost_tests {
    use super::*;

    #[test]
    fn the_ghosts_left_out_are_in_no_support() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios");
        let path = std::path::Path::new(dir).join("paper_ea3_case1.json");
        let json = std::fs::read_to_string(&path).unwrap();
        let prepared = floodsph_scenario::prepare(
            &floodsph_scenario::parse(&json).unwrap(),
            floodsph_scenario::FileAccess::RelativeTo(std::path::Path::new(dir)),
        )
        .unwrap();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        let mut sim = Simulation::from_scenario(&prepared, &pool).unwrap();
        let (mut dropped, mut kept) = (0usize, 0usize);
        // Inside the spell of thin film with wide supports (about 125-575 s).
        for t in [200.0, 250.0, 300.0] {
            sim.advance_to(t, &pool).unwrap();
            // The last step's points are still in place after it: fluid, then the ghosts.
            let n = sim.n;
            let (x, y, radius) = (&sim.x, &sim.y, &sim.search_radius);
            let reach = radius[..n].iter().cloned().fold(0.0, f64::max);
            let typical = radius[..n].iter().sum::<f64>() / n as f64;
            assert!(
                reach > 4.0 * typical,
                "no wide support at {t} s: {reach} m, typical {typical} m"
            );
            let ghosts = sim.ghost_source.len();
            let kept_points: std::collections::HashSet<(u64, u64)> = (n..n + ghosts)
                .map(|k| (x[k].to_bits(), y[k].to_bits()))
                .collect();
            kept += ghosts;
            let mut mirrors = [Mirror::across([1.0, 0.0], [0.0, 0.0]); MAX_GHOSTS_PER_PARTICLE];
            for s in 0..n {
                let count = sim.walls.ghosts(x[s], y[s], reach, &mut mirrors);
                for mirror in &mirrors[..count] {
                    let (gx, gy) = mirror.point(x[s], y[s]);
                    if kept_points.contains(&(gx.to_bits(), gy.to_bits())) {
                        continue;
                    }
                    dropped += 1;
                    for i in 0..n {
                        let r = norm(x[i] - gx, y[i] - gy);
                        assert!(
                            r >= radius[i].max(radius[s]),
                            "a ghost of {s} left out at {r} m of particle {i} (radii {}, {})",
                            radius[i],
                            radius[s]
                        );
                    }
                }
            }
        }
        println!("{kept} ghosts kept, {dropped} left out");
        assert!(
            dropped > kept,
            "the test left out too few ghosts to show anything"
        );
    }
}
