//! The invariants every hard case must keep, checked after every step: no NaN or infinity, no
//! particle lost (none outside the domain; in a closed domain none created or removed), the
//! volume balance closed to round-off, the time step never collapsing, and the total energy
//! watched (the caller asserts how far it may rise, where the case is frictionless and closed).
//!
//! # Energy of SWE-SPH
//!
//! Per unit area the shallow-water energy is ρw (½ d |v|² + ½ g d² + g b d): the kinetic energy of
//! the column, and the potential energy of a column of depth d standing on the bed b (its centre
//! of mass is at b + d/2). A particle carries the mass m = ρw d ΔA of its area ΔA, so per particle
//! (and the same in 1D, where the mass per unit length is ρw A = ρw width d):
//!
//!   E_i = m_i ( ½ |v_i|² + ½ (v_i·∇b_i)² + g b_i + ½ g d_i ).
//!
//! The ½ (v·∇b)² term is the vertical velocity w = v·∇b of a particle that follows the bed: it is
//! the term from which the bed's acceleration −(g + v·K·v − t·∇b)/(1 + |∇b|²) ∇b derives (the
//! Lagrangian of a particle constrained to z = b(x)), so it belongs to the energy the
//! semi-discrete equations conserve; on a 10 % slope it is 1 % of the kinetic energy. The term
//! ½ g d_i is the discrete internal energy of SPH-SWE (depth from the kernel-summed density).
//! Without friction the semi-discrete system conserves Σ E_i and the Lax–Friedrichs term only
//! dissipates it, so the total may fall but not rise beyond the time integrator's error.

use floodsph_sph::{ParticleState, Simulation, GRAVITY};

/// What the invariants reached over a run, for the test's own bounds and its printout.
#[derive(Debug, Clone)]
pub struct Invariants {
    pub steps: u64,
    /// The first step taken (s): the reference of the collapse check.
    pub dt_first: f64,
    /// The smallest step taken, the steps that land on a checkpoint (shortened by design)
    /// excepted (s).
    pub dt_min: f64,
    pub particles_initial: usize,
    pub particles_max: usize,
    /// Largest |V − V0 − inflow + outflow| / max(V0 + inflow) seen.
    pub balance_worst: f64,
    pub energy_initial_j: f64,
    pub energy_final_j: f64,
    /// Largest rise of the energy above its running minimum (J).
    pub energy_rise_j: f64,
    /// Largest kinetic energy seen (J), the scale of the energy bound.
    pub kinetic_peak_j: f64,
    /// Largest particle speed seen (m/s).
    pub speed_max: f64,
    energy_min_j: f64,
    /// The same rise without the vertical kinetic energy ½ m (v·∇b)², for diagnosis (J).
    pub energy_rise_flat_j: f64,
    energy_flat_min_j: f64,
}

impl Invariants {
    /// The energy rise above its running minimum as a fraction of the peak kinetic energy.
    pub fn energy_rise_fraction(&self) -> f64 {
        self.energy_rise_j / self.kinetic_peak_j.max(f64::MIN_POSITIVE)
    }

    pub fn dt_ratio(&self) -> f64 {
        self.dt_min / self.dt_first
    }

    pub fn summary(&self) -> String {
        format!(
            "{} steps, dt min/first {:.3e}, particles {} -> max {}, balance {:.1e}, \
             energy rise {:.2e} of peak KE ({:.3e} J; {:.2e} without the vertical term), \
             energy final - initial {:.2e} of peak KE, max |v| {:.3} m/s",
            self.steps,
            self.dt_ratio(),
            self.particles_initial,
            self.particles_max,
            self.balance_worst,
            self.energy_rise_fraction(),
            self.kinetic_peak_j,
            self.energy_rise_flat_j / self.kinetic_peak_j.max(f64::MIN_POSITIVE),
            (self.energy_final_j - self.energy_initial_j)
                / self.kinetic_peak_j.max(f64::MIN_POSITIVE),
            self.speed_max
        )
    }
}

/// Total energy per the module docs (J), and the kinetic part.
pub fn energy_j(sim: &Simulation, particles: &[ParticleState]) -> (f64, f64) {
    let (mut total, mut kinetic) = (0.0, 0.0);
    for p in particles {
        let (sx, sy) = sim.bed_slope(p.x, p.y);
        let w = p.vx * sx + p.vy * sy;
        let k = 0.5 * p.mass * (p.vx * p.vx + p.vy * p.vy + w * w);
        kinetic += k;
        total += k + p.mass * GRAVITY * (sim.bed_z(p.x, p.y) + 0.5 * p.depth);
    }
    (total, kinetic)
}

/// The vertical kinetic energy Σ ½ m (v·∇b)² (J).
pub fn vertical_kinetic_j(sim: &Simulation, particles: &[ParticleState]) -> f64 {
    particles
        .iter()
        .map(|p| {
            let (sx, sy) = sim.bed_slope(p.x, p.y);
            let w = p.vx * sx + p.vy * sy;
            0.5 * p.mass * w * w
        })
        .sum()
}

/// A simulation stepped one step at a time, the invariants checked after each.
pub struct Watched {
    pub sim: Simulation,
    pub pool: rayon::ThreadPool,
    pub stats: Invariants,
    /// No open boundary: the particle count is fixed.
    closed: bool,
    volume_initial_m3: f64,
    started: std::time::Instant,
}

/// The collapse bound: a step below this fraction of the first one fails.
pub const DT_COLLAPSE: f64 = 1e-3;
/// The volume balance must close to this (relative).
pub const BALANCE_TOLERANCE: f64 = 1e-10;

impl Watched {
    pub fn new(json: &str, threads: usize) -> Watched {
        let prepared = super::prepared(json);
        let closed = prepared.scenario.boundaries.is_empty();
        let pool = super::pool(threads);
        let sim = Simulation::from_scenario(&prepared, &pool).expect("set up");
        let snap = sim.snapshot();
        let (e0, k0) = energy_j(&sim, &snap);
        let stats = Invariants {
            steps: 0,
            dt_first: f64::NAN,
            dt_min: f64::INFINITY,
            particles_initial: sim.particles(),
            particles_max: sim.particles(),
            balance_worst: 0.0,
            energy_initial_j: e0,
            energy_final_j: e0,
            energy_rise_j: 0.0,
            kinetic_peak_j: k0,
            speed_max: snap.iter().map(|p| p.vx.hypot(p.vy)).fold(0.0, f64::max),
            energy_min_j: e0,
            energy_rise_flat_j: 0.0,
            energy_flat_min_j: e0 - vertical_kinetic_j(&sim, &snap),
        };
        Watched {
            volume_initial_m3: sim.volume_m3(),
            sim,
            pool,
            stats,
            closed,
            started: std::time::Instant::now(),
        }
    }

    /// The invariants' figures and the wall time since set-up.
    pub fn summary(&self) -> String {
        format!(
            "{}; {:.1} s wall",
            self.stats.summary(),
            self.started.elapsed().as_secs_f64()
        )
    }

    /// Step to `t_s`, checking the invariants after every step.
    pub fn advance_to(&mut self, t_s: f64) {
        self.advance_to_with(t_s, |_, _| {});
    }

    /// Step to `t_s`, checking the invariants after every step, then calling `per_step` with
    /// the simulation and its particles.
    pub fn advance_to_with(
        &mut self,
        t_s: f64,
        mut per_step: impl FnMut(&Simulation, &[ParticleState]),
    ) {
        loop {
            let t0 = self.sim.time_s();
            let dt = self
                .sim
                .advance_one_step(t_s, &self.pool)
                .unwrap_or_else(|e| panic!("at t = {t0} s: {e}"));
            if dt == 0.0 {
                break;
            }
            let landed = self.sim.time_s() >= t_s;
            let snap = self.sim.snapshot();
            self.check(dt, landed, &snap);
            per_step(&self.sim, &snap);
        }
    }

    fn check(&mut self, dt: f64, landed: bool, snap: &[ParticleState]) {
        let sim = &self.sim;
        let t = sim.time_s();
        let s = &mut self.stats;
        s.steps += 1;
        if s.dt_first.is_nan() {
            s.dt_first = dt;
        }
        if !landed {
            s.dt_min = s.dt_min.min(dt);
        }
        if !(!landed && dt >= DT_COLLAPSE * s.dt_first || landed && dt > 0.0) {
            // Name the particle that limits the step, for the report.
            let limiting = snap.iter().min_by(|a, b| {
                let r = |p: &ParticleState| {
                    p.smoothing_length / ((GRAVITY * p.depth).sqrt() + p.vx.hypot(p.vy))
                };
                r(a).total_cmp(&r(b))
            });
            panic!(
                "time step collapsed at t = {t} s: {dt:e} s, first {:e} s; limiting particle {limiting:?}",
                s.dt_first
            );
        }
        assert!(!sim.has_invalid_state(), "non-finite state at t = {t} s");
        for p in snap {
            assert!(
                [p.x, p.y, p.vx, p.vy, p.depth, p.smoothing_length]
                    .iter()
                    .all(|v| v.is_finite())
                    && p.depth > 0.0,
                "particle {} invalid at t = {t} s: {p:?}",
                p.id
            );
            assert!(
                sim.in_domain(p.x, p.y),
                "particle {} at ({}, {}) left the domain at t = {t} s",
                p.id,
                p.x,
                p.y
            );
            s.speed_max = s.speed_max.max(p.vx.hypot(p.vy));
        }
        if self.closed {
            assert_eq!(
                sim.particles(),
                s.particles_initial,
                "a particle was lost or created at t = {t} s"
            );
        }
        s.particles_max = s.particles_max.max(sim.particles());
        let (inflow, outflow) = (sim.inflow_m3(), sim.outflow_m3());
        let scale = (self.volume_initial_m3 + inflow).max(1e-300);
        let balance = (sim.volume_m3() - self.volume_initial_m3 - inflow + outflow).abs() / scale;
        s.balance_worst = s.balance_worst.max(balance);
        assert!(
            balance <= BALANCE_TOLERANCE,
            "volume balance open by {balance:e} at t = {t} s"
        );
        let (e, k) = energy_j(sim, snap);
        s.energy_final_j = e;
        s.kinetic_peak_j = s.kinetic_peak_j.max(k);
        s.energy_min_j = s.energy_min_j.min(e);
        s.energy_rise_j = s.energy_rise_j.max(e - s.energy_min_j);
        let flat = e - vertical_kinetic_j(sim, snap);
        s.energy_flat_min_j = s.energy_flat_min_j.min(flat);
        s.energy_rise_flat_j = s.energy_rise_flat_j.max(flat - s.energy_flat_min_j);
    }
}
