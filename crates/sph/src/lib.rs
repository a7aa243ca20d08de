//! SPH for the shallow-water equations (the SPH-SWE method), pure computation on rayon.
//!
//! [`run`] takes a [`Prepared`] scenario and a rayon pool injected by the caller, steps the
//! particles to `duration_s`, and reports through an [`Observer`] at every output time.

mod bed;
mod boundaries;
mod kernel;
mod lanes;
mod neighbours;
mod observe;
mod setup;
mod sim;
mod steady;
mod walls;

#[doc(hidden)]
pub use sim::Pass;
pub use sim::{Simulation, GRAVITY, WATER_DENSITY};

use floodsph_results::{
    BoundaryVolume, GaugeSample, GaugeSeries, Grid, PassWall, Summary, VolumeBalance,
};
use floodsph_scenario::{Boundary, Prepared};
use std::ops::ControlFlow;
use std::time::Instant;

/// How far a run has got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    pub simulated_s: f64,
    pub duration_s: f64,
    pub steps: u64,
    pub particles: usize,
    pub wall_s: f64,
}

impl Progress {
    pub fn fraction(&self) -> f64 {
        (self.simulated_s / self.duration_s).clamp(0.0, 1.0)
    }
    /// Estimated wall time left, from the average rate so far.
    pub fn eta_s(&self) -> Option<f64> {
        let f = self.fraction();
        (f > 0.0).then(|| self.wall_s * (1.0 - f) / f)
    }
}

/// One line for a person watching: the CLI's progress bar and the report's progress lines.
impl std::fmt::Display for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "t = {:.0} of {:.0} s simulated, {} steps, {} particles, {:.0} s wall, ETA ",
            self.simulated_s, self.duration_s, self.steps, self.particles, self.wall_s
        )?;
        match self.eta_s() {
            Some(eta) => write!(f, "{eta:.0} s (to the full duration)"),
            None => write!(f, "?"),
        }
    }
}

/// Receives results while a run goes. Called on one of the run's pool threads (the whole run
/// loop executes inside the pool, see [`run`]), hence `Send`.
pub trait Observer: Send {
    /// At every output time (t = 0, interval, ..., duration): one sample per gauge, in the
    /// scenario's order.
    fn on_output(&mut self, _t: f64, _samples: &[GaugeSample]) {}
    /// A few times a second of wall time; `Break` cancels the run (the summary then says
    /// `cancelled`).
    fn on_progress(&mut self, _progress: &Progress) -> ControlFlow<()> {
        ControlFlow::Continue(())
    }
}

/// An observer that wants nothing.
pub struct NoObserver;
impl Observer for NoObserver {}

/// Everything a finished (or cancelled) run produced.
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub summary: Summary,
    pub gauges: Vec<GaugeSeries>,
    /// Maximum depth reached per cell of the extent grid (NaN outside the domain).
    pub max_depth: Grid,
    /// Per cell of the extent grid, the time (s) the depth first exceeded `output.wet_depth_m`
    /// (NaN where it never did, and outside the domain).
    pub arrival_time: Grid,
    /// Per cell of the extent grid, the maximum speed |v| (m/s) reached while the depth
    /// exceeded `output.wet_depth_m` (NaN where it never did, and outside the domain).
    pub max_velocity: Grid,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolverError {
    /// A valid scenario that this version cannot simulate yet; `path` names the field.
    #[error("{path}: not supported yet: {what}")]
    Unsupported { path: String, what: String },
    /// The scene cannot be set up (for example no water and no inflow).
    #[error("{0}")]
    Setup(String),
    /// The state became invalid (NaN, collapsing time step): the run stops rather than lie.
    #[error("the run diverged at t = {t_s} s: {reason}")]
    Diverged { t_s: f64, reason: String },
}

/// Whether the observer is due a progress report (a few times a second of wall time); if so
/// the clock restarts.
fn progress_due(last: &mut Instant) -> bool {
    let due = last.elapsed().as_secs_f64() > 0.2;
    if due {
        *last = Instant::now();
    }
    due
}

/// Run a scenario to its end on `pool`.
pub fn run(
    prepared: &Prepared,
    pool: &rayon::ThreadPool,
    observer: &mut dyn Observer,
) -> Result<RunOutput, SolverError> {
    // The whole loop runs on a pool thread, so the steps' parallel loops need no hand-over
    // between threads and back (two futex wake-ups each, a few times a step), which
    // cost small scenes from a few percent to more than half of their wall time, as the host's
    // wake-up latency went (BENCHMARKS.md, session 13).
    pool.install(|| run_in_pool(prepared, pool, observer))
}

/// [`run`]'s body, on a thread of `pool`: its passes' parallel loops run on that pool.
fn run_in_pool(
    prepared: &Prepared,
    pool: &rayon::ThreadPool,
    observer: &mut dyn Observer,
) -> Result<RunOutput, SolverError> {
    let started = Instant::now();
    let mut sim = Simulation::unsettled(prepared, pool)?;
    let scenario = &prepared.scenario;
    let duration = scenario.duration_s;
    // The initial settling reports progress (at t = 0) and can be cancelled like the run.
    let mut cancelled_settling = false;
    if let Some(settling_s) = scenario.numerics.initial_settling_s {
        let mut last_progress = Instant::now();
        let flow = sim.settle(settling_s, pool, &mut |sim: &Simulation| {
            if !progress_due(&mut last_progress) {
                return ControlFlow::Continue(());
            }
            observer.on_progress(&Progress {
                simulated_s: 0.0,
                duration_s: duration,
                steps: 0,
                particles: sim.particles(),
                wall_s: started.elapsed().as_secs_f64(),
            })
        })?;
        cancelled_settling = flow.is_break();
    }
    let times = output_times(duration, prepared.output_interval_s);
    let mut gauges: Vec<GaugeSeries> = scenario
        .gauges
        .iter()
        .map(|g| GaugeSeries {
            name: g.name.clone(),
            kind: observe::gauge_kind(g),
            samples: Vec::with_capacity(times.len()),
        })
        .collect();
    let mut grids = observe::ExtentGrids::new(prepared, &sim);
    let record =
        |sim: &Simulation, t: f64, observer: &mut dyn Observer, gauges: &mut Vec<GaugeSeries>| {
            let samples =
                observe::sample_gauges(sim, &scenario.gauges, t, scenario.output.wet_depth_m());
            observer.on_output(t, &samples);
            for (series, s) in gauges.iter_mut().zip(samples) {
                series.samples.push(s);
            }
        };
    let before_grids = Instant::now();
    grids.update(&sim);
    let mut extent_grids_s = before_grids.elapsed().as_secs_f64();
    let before_outputs = Instant::now();
    record(&sim, 0.0, observer, &mut gauges);
    let mut outputs_s = before_outputs.elapsed().as_secs_f64();
    let initial_volume = sim.volume_m3();
    let first_dt = sim.stable_dt();
    let mut status = if cancelled_settling {
        "cancelled"
    } else {
        "completed"
    };
    let times = if cancelled_settling {
        &times[..1]
    } else {
        &times[..]
    };
    let mut last_progress = Instant::now();
    let mut particle_steps = 0u64;
    let mut particles_max = sim.particles();
    // Particles outside the domain (through a wall, or onto NODATA), the most at any output.
    let mut particles_lost = sim.particles_outside();
    let mut steady = scenario.numerics.stop_when_steady.as_ref().map(|stop| {
        steady::SteadyMonitor::new(
            stop,
            prepared.output_interval_s,
            scenario.output.wet_depth_m(),
        )
    });
    if let Some(m) = steady.as_mut() {
        let samples: Vec<GaugeSample> = gauges.iter().map(|g| g.samples[0]).collect();
        m.record(0.0, sim.volume_m3(), sim.kinetic_energy_j(), &samples);
    }
    for &target in &times[1..] {
        while sim.t < target {
            sim.step_towards(target, first_dt)?;
            particle_steps += sim.particles() as u64;
            particles_max = particles_max.max(sim.particles());
            let before_grids = Instant::now();
            grids.update(&sim);
            extent_grids_s += before_grids.elapsed().as_secs_f64();
            if sim.steps % 64 == 0 && sim.has_invalid_state() {
                return Err(SolverError::Diverged {
                    t_s: sim.t,
                    reason: "a particle's state is not finite".into(),
                });
            }
            if progress_due(&mut last_progress) {
                let progress = Progress {
                    simulated_s: sim.t,
                    duration_s: duration,
                    steps: sim.steps,
                    particles: sim.particles(),
                    wall_s: started.elapsed().as_secs_f64(),
                };
                if observer.on_progress(&progress).is_break() {
                    status = "cancelled";
                    break;
                }
            }
        }
        if status == "cancelled" {
            break;
        }
        if sim.has_invalid_state() {
            return Err(SolverError::Diverged {
                t_s: sim.t,
                reason: "a particle's state is not finite".into(),
            });
        }
        let before_outputs = Instant::now();
        record(&sim, target, observer, &mut gauges);
        particles_lost = particles_lost.max(sim.particles_outside());
        let now_steady = steady.as_mut().is_some_and(|m| {
            let samples: Vec<GaugeSample> = gauges
                .iter()
                .map(|g| *g.samples.last().expect("just recorded"))
                .collect();
            m.record(target, sim.volume_m3(), sim.kinetic_energy_j(), &samples)
        });
        outputs_s += before_outputs.elapsed().as_secs_f64();
        if now_steady && target < duration {
            status = "steady";
            break;
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let summary = Summary {
        status: status.into(),
        simulated_s: sim.t,
        wall_s,
        steps: sim.steps,
        particles_max,
        particles_final: sim.particles(),
        particles_lost,
        particle_steps_per_s: particle_steps as f64 / wall_s.max(1e-9),
        particle_spacing_m: sim.params.spacing_m,
        threads: pool.current_num_threads(),
        wall_by_pass: Some(PassWall {
            extent_grids_s,
            outputs_s,
            ..sim.pass_wall()
        }),
        volume: VolumeBalance {
            boundaries: sim
                .open
                .volumes()
                .into_iter()
                .enumerate()
                .map(|(index, (kind, inflow_m3, outflow_m3))| BoundaryVolume {
                    index,
                    kind: kind.to_string(),
                    inflow_m3,
                    outflow_m3,
                })
                .collect(),
            ..VolumeBalance::new(
                initial_volume,
                sim.inflow_m3(),
                sim.outflow_m3(),
                sim.volume_m3(),
            )
        },
    };
    Ok(RunOutput {
        summary,
        gauges,
        max_depth: grids.max_depth,
        arrival_time: grids.arrival_time,
        max_velocity: grids.max_velocity,
    })
}

/// Whether this version of the solver can simulate a valid scenario: callers that queue work
/// (the service) refuse what it cannot before accepting it.
pub fn check_supported(prepared: &Prepared) -> Result<(), SolverError> {
    let scenario = &prepared.scenario;
    // Every valid scenario of format v1 is simulated by this version: the hook stays for
    // what a later format adds before the solver does.
    let _ = scenario;
    Ok(())
}

/// t = 0, interval, 2 x interval, ..., and the duration itself.
pub fn output_times(duration_s: f64, interval_s: f64) -> Vec<f64> {
    let mut times = vec![0.0];
    let mut k = 1u64;
    loop {
        let t = k as f64 * interval_s;
        if t >= duration_s * (1.0 - 1e-12) {
            break;
        }
        times.push(t);
        k += 1;
    }
    times.push(duration_s);
    times
}

/// The initial settling's damping rate times its duration.
const SETTLING_DAMPING: f64 = 20.0;

impl Simulation {
    /// Set up the particles of a scenario (refusing what this version cannot simulate yet).
    pub fn from_scenario(
        prepared: &Prepared,
        pool: &rayon::ThreadPool,
    ) -> Result<Simulation, SolverError> {
        let mut sim = Simulation::unsettled(prepared, pool)?;
        if let Some(duration_s) = prepared.scenario.numerics.initial_settling_s {
            // A watcher that never stops it.
            let _ = sim.settle(duration_s, pool, &mut |_| ControlFlow::Continue(()))?;
        }
        Ok(sim)
    }

    /// As [`Simulation::from_scenario`], without the initial settling.
    fn unsettled(prepared: &Prepared, pool: &rayon::ThreadPool) -> Result<Simulation, SolverError> {
        check_supported(prepared)?;
        let spacing = setup::choose_spacing(prepared)?;
        let params = setup::params(prepared, spacing);
        let seed = setup::seed(prepared, &params);
        let water_can_enter = prepared
            .scenario
            .boundaries
            .iter()
            .any(|b| matches!(b, Boundary::Inflow { .. } | Boundary::Level { .. }));
        if seed.x.is_empty() && !water_can_enter {
            return Err(SolverError::Setup(
                "the initial water covers no part of the domain".into(),
            ));
        }
        Ok(pool.install(|| Simulation::new(prepared, params, seed)))
    }

    /// Let the initial water settle for `duration_s` before t = 0 (`numerics.initial_settling_s`,
    /// closed domains only): the particles move under their own forces with their velocities
    /// damped, then stop, and the clock starts. Where the bed is rough at the kernel's scale (a
    /// step: d + b̃ off by centimetres at the particles beside it) the lattice the water is laid
    /// on is not in balance with the discrete bed, and undamped that imbalance rings through a
    /// lake without decaying. The damping takes e^-20 off any motion over the settling time;
    /// heavier damping is not better: the lattice's rearrangement is a slow creep that
    /// overdamping slows further (BENCHMARKS.md, session 10).
    /// `watch` sees the state after every step; `Break` stops the settling where it is (the
    /// caller then reports the run as cancelled).
    fn settle(
        &mut self,
        duration_s: f64,
        pool: &rayon::ThreadPool,
        watch: &mut (dyn FnMut(&Simulation) -> ControlFlow<()> + Send),
    ) -> Result<ControlFlow<()>, SolverError> {
        pool.install(|| self.settle_in_pool(duration_s, watch))
    }

    /// [`Self::settle`]'s loop, on a thread of the run's pool.
    fn settle_in_pool(
        &mut self,
        duration_s: f64,
        watch: &mut (dyn FnMut(&Simulation) -> ControlFlow<()> + Send),
    ) -> Result<ControlFlow<()>, SolverError> {
        // (A closed domain without water was refused above, so there are particles.)
        let damping_per_s = SETTLING_DAMPING / duration_s;
        let first_dt = self.stable_dt();
        let mut flow = ControlFlow::Continue(());
        while self.t < duration_s {
            let t0 = self.t;
            self.step_towards(duration_s, first_dt)?;
            let keep = (-damping_per_s * (self.t - t0)).exp();
            self.scale_velocities(keep);
            // Checked every 64 steps, as in `run`, and once settled: a full scan per step
            // costs as much as the damping.
            if self.steps.is_multiple_of(64) && self.has_invalid_state() {
                return Err(self.diverged_while_settling(duration_s));
            }
            if watch(self).is_break() {
                flow = ControlFlow::Break(());
                break;
            }
        }
        if self.has_invalid_state() {
            return Err(self.diverged_while_settling(duration_s));
        }
        // Stopped early or not, the clock starts here.
        self.scale_velocities(0.0);
        self.t = 0.0;
        self.steps = 0;
        self.widened_steps = 0;
        Ok(flow)
    }

    fn diverged_while_settling(&self, duration_s: f64) -> SolverError {
        SolverError::Diverged {
            t_s: self.t - duration_s,
            reason: "a particle's state is not finite while the initial water settled".into(),
        }
    }

    /// Step (at the stable time step) until exactly `t_s`.
    pub fn advance_to(&mut self, t_s: f64, pool: &rayon::ThreadPool) -> Result<(), SolverError> {
        // The whole loop on a thread of the pool, as in `run`.
        pool.install(|| {
            let first_dt = self.stable_dt();
            while self.t < t_s {
                self.step_towards(t_s, first_dt)?;
                if self.has_invalid_state() {
                    return Err(SolverError::Diverged {
                        t_s: self.t,
                        reason: "a particle's state is not finite".into(),
                    });
                }
            }
            Ok(())
        })
    }

    /// One step towards `t_s` at the stable time step (shortened to land on `t_s` exactly, as
    /// [`Simulation::advance_to`] does), for callers that watch every step: returns the step
    /// taken (s), 0 once at `t_s`. Only a non-finite or non-positive step is refused here; the
    /// caller judges a collapse against its own reference.
    pub fn advance_one_step(
        &mut self,
        t_s: f64,
        pool: &rayon::ThreadPool,
    ) -> Result<f64, SolverError> {
        if self.t >= t_s {
            return Ok(0.0);
        }
        let t0 = self.t;
        pool.install(|| self.step_towards(t_s, f64::INFINITY))?;
        Ok(self.t - t0)
    }

    /// One step at the stable time step, shortened to land exactly on `target` without leaving
    /// a sliver of a step before it. A step below 1e-9 of `reference_dt` is a collapse. Called
    /// on a thread of the run's pool (its callers enter it once, not once a step).
    fn step_towards(&mut self, target: f64, reference_dt: f64) -> Result<(), SolverError> {
        let h0 = self.params.smoothing_ratio * self.params.spacing_m;
        let dt = self
            .stable_dt()
            .min(self.open.max_dt(self.t, self.params.cfl, h0));
        // Nothing moves and nothing enters: step to the target.
        let dt = if dt.is_infinite() {
            target - self.t
        } else {
            dt
        };
        let reference_dt = if reference_dt.is_finite() {
            reference_dt
        } else {
            dt
        };
        if !(dt.is_finite() && dt > 0.0) || dt < 1e-9 * reference_dt {
            return Err(SolverError::Diverged {
                t_s: self.t,
                reason: format!("time step collapsed to {dt:e} s"),
            });
        }
        let remaining = target - self.t;
        if dt >= remaining {
            self.step(remaining);
            self.t = target;
        } else {
            let dt = if dt > 0.5 * remaining {
                0.5 * remaining
            } else {
                dt
            };
            self.step(dt);
        }
        Ok(())
    }

    /// Volume that entered through open boundaries so far (m³).
    pub fn inflow_m3(&self) -> f64 {
        self.open.inflow_m3()
    }

    /// Volume that left through open boundaries so far (m³).
    pub fn outflow_m3(&self) -> f64 {
        self.open.outflow_m3()
    }

    /// Steps taken so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Steps whose density pass was redone with the wide neighbour lists, because a
    /// particle's smoothing length outgrew the narrow ones (for tests and diagnostics).
    pub fn widened_steps(&self) -> u64 {
        self.widened_steps
    }

    /// Build every step's neighbour lists at the wide margin, as before the narrow lists:
    /// the reference the narrow lists are tested against.
    #[doc(hidden)]
    pub fn always_wide_lists(&mut self) {
        self.wide_search_steps = u32::MAX;
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.t
    }

    /// Positions, velocities and depths of the fluid particles (for tests and diagnostics).
    pub fn snapshot(&self) -> Vec<ParticleState> {
        (0..self.n)
            .map(|i| ParticleState {
                id: self.id[i],
                x: self.x[i],
                y: self.y[i],
                vx: self.vx[i],
                vy: self.vy[i],
                depth: self.depth(i),
                mass: self.mass[i],
                smoothing_length: self.smoothing_length[i],
            })
            .collect()
    }

    /// Depth and velocity interpolated at a point, `None` where dry.
    pub fn probe(&self, x: f64, y: f64) -> Option<(f64, f64, f64)> {
        observe::interpolate(self, x, y)
    }

    /// The gauges' readings now, as `run` records them at output times (`wet_depth_m` as
    /// `output.wet_depth_m`).
    pub fn sample_gauges(
        &self,
        gauges: &[floodsph_scenario::Gauge],
        wet_depth_m: f64,
    ) -> Vec<GaugeSample> {
        observe::sample_gauges(self, gauges, self.t, wet_depth_m)
    }

    /// Fluid particles outside the domain: through a wall or onto NODATA (0 unless a wall leaks).
    pub fn particles_outside(&self) -> usize {
        use rayon::prelude::*;
        (0..self.n)
            .into_par_iter()
            .filter(|&i| !self.domain.contains(self.x[i], self.y[i]))
            .count()
    }

    /// Whether a point lies inside the domain.
    pub fn in_domain(&self, x: f64, y: f64) -> bool {
        self.domain.contains(x, y)
    }

    /// Bed elevation at a point.
    pub fn bed_z(&self, x: f64, y: f64) -> f64 {
        self.bed.z(x, y)
    }

    /// Bed slope (∂b/∂x, ∂b/∂y) at a point, from the same interpolant the forces use.
    pub fn bed_slope(&self, x: f64, y: f64) -> (f64, f64) {
        let b = self.bed.sample(x, y);
        (b.dz_dx, b.dz_dy)
    }
}

/// One fluid particle, for inspection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleState {
    /// Stable identity (the particle's index when it was created).
    pub id: u32,
    pub x: f64,
    pub y: f64,
    pub vx: f64,
    pub vy: f64,
    pub depth: f64,
    pub mass: f64,
    pub smoothing_length: f64,
}

#[cfg(test)]
mod tests {
    use super::Progress;

    #[test]
    fn progress_line_names_time_steps_particles_and_eta() {
        let p = Progress {
            simulated_s: 250.0,
            duration_s: 1000.0,
            steps: 1200,
            particles: 5000,
            wall_s: 30.0,
        };
        assert_eq!(
            p.to_string(),
            "t = 250 of 1000 s simulated, 1200 steps, 5000 particles, 30 s wall, ETA 90 s (to the full duration)"
        );
        let start = Progress {
            simulated_s: 0.0,
            ..p
        };
        assert!(start.to_string().ends_with("ETA ?"), "{start}");
    }
}
