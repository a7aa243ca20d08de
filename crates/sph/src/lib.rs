//! SPH for the shallow-water equations (the SPH-SWE method), pure computation on rayon.
//!
//! [`run`] takes a [`Prepared`] scenario and a rayon pool injected by the caller, steps the
//! particles to `duration_s`, and reports through an [`Observer`] at every output time.

use floodsph_results::{GaugeSample, GaugeSeries, Grid, Summary};
use floodsph_scenario::Prepared;
use std::ops::ControlFlow;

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

/// Receives results while a run goes. Called on the thread that called [`run`].
pub trait Observer {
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

/// Run a scenario to its end on `pool`.
pub fn run(
    prepared: &Prepared,
    pool: &rayon::ThreadPool,
    observer: &mut dyn Observer,
) -> Result<RunOutput, SolverError> {
    let _ = (prepared, pool, observer);
    Err(SolverError::Setup("the solver is being written".into()))
}
