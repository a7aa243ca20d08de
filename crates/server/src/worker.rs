//! The worker pool: N job slots. Each claims a job, runs the solver on the dedicated rayon pool
//! inside `spawn_blocking` (never on tokio's threads), and records what the solver reports.
//!
//! The solver's observer sends through a bounded channel to a tokio task, the recorder, which
//! batches the gauge samples and progress into one transaction every [`FLUSH`] and renews the
//! lease with every write (and at least every lease/4 when there is nothing to write). A full
//! channel slows the solver down rather than losing samples. Cancellation, shutdown and a lost
//! lease are flags the observer turns into `ControlFlow::Break`. A panic in the solver is caught
//! and fails that job only.

use crate::state::{AppState, StopFlags};
use floodsph_results::{ascii_grid, extent_geojson, GaugeSample, GaugeSeries};
use floodsph_scenario::{FileAccess, Prepared};
use floodsph_sph::{Observer, Progress, RunOutput, SolverError};
use floodsph_store::{Batch, Claim, Lease, Outcome, RunResults, SampleRow, StoreError};
use serde_json::{json, Value};
use std::ops::ControlFlow;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::sync::mpsc;
use uuid::Uuid;

/// How often the recorder writes a batch.
const FLUSH: Duration = Duration::from_millis(250);
/// Progress goes to the event log at most this often (the job row gets every flush's).
const PROGRESS_EVENT_EVERY: Duration = Duration::from_secs(1);
/// A batch is written early once it holds this many samples.
const MAX_BATCH_ROWS: usize = 5_000;
/// Scenario names that trigger test hooks (only with `Settings::test_hooks`).
pub const TEST_PANIC_NAME: &str = "floodsph-test:panic";
/// `floodsph-test:slow=MS`: the observer sleeps MS milliseconds at every output time.
pub const TEST_SLOW_PREFIX: &str = "floodsph-test:slow=";

enum Report {
    Output {
        index: u32,
        samples: Vec<GaugeSample>,
    },
    Progress(Progress),
}

/// What the solver thread hands to the recorder. Runs on the solver's thread.
struct ChannelObserver {
    tx: mpsc::Sender<Report>,
    stop: Arc<StopFlags>,
    next_index: u32,
    test_panic: bool,
    test_sleep: Option<Duration>,
}

impl Observer for ChannelObserver {
    fn on_output(&mut self, _t: f64, samples: &[GaugeSample]) {
        if self.test_panic {
            panic!("test hook: a solver panic");
        }
        if let Some(d) = self.test_sleep {
            std::thread::sleep(d);
        }
        let index = self.next_index;
        self.next_index += 1;
        // Blocking send: backpressure on the solver, never a dropped sample. Fails only when the
        // recorder is gone, and then nobody wants the samples.
        let _ = self.tx.blocking_send(Report::Output {
            index,
            samples: samples.to_vec(),
        });
    }

    fn on_progress(&mut self, p: &Progress) -> ControlFlow<()> {
        // Progress is lossy: a newer report follows soon.
        let _ = self.tx.try_send(Report::Progress(*p));
        if self.stop.should_stop() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    }
}

fn progress_json(p: &Progress) -> Value {
    json!({
        "simulated_s": p.simulated_s,
        "duration_s": p.duration_s,
        "fraction": p.fraction(),
        "steps": p.steps,
        "particles": p.particles,
        "wall_s": p.wall_s,
        "eta_s": p.eta_s(),
    })
}

/// Runs the worker slots and the lease recovery until shutdown; returns when every running job
/// has been finished or given back to the queue.
pub(crate) async fn run_pool(state: AppState, pool: Arc<rayon::ThreadPool>) {
    let mut tasks = tokio::task::JoinSet::new();
    let owner = format!("{}-{}", std::process::id(), Uuid::new_v4());
    for slot in 0..state.settings().workers {
        let (state, pool, owner) = (state.clone(), pool.clone(), format!("{owner}/{slot}"));
        tasks.spawn(async move { slot_loop(state, pool, owner).await });
    }
    tasks.spawn(recovery_loop(state.clone()));
    while let Some(r) = tasks.join_next().await {
        if let Err(e) = r {
            tracing::error!(error = %e, "a worker task ended abnormally");
        }
    }
}

async fn recovery_loop(state: AppState) {
    let mut shutdown = state.inner.shutdown.clone();
    loop {
        tokio::select! {
            _ = tokio::time::sleep(state.settings().recovery_interval) => {}
            _ = shutdown.changed() => return,
        }
        match state.store().recover(false).await {
            Ok((recovered, events)) => {
                for (job, _) in &events {
                    state.publish(*job);
                }
                if !recovered.requeued.is_empty() {
                    tracing::warn!(jobs = ?recovered.requeued, "expired leases: jobs back in the queue");
                    state.inner.work_available.notify_waiters();
                }
                if !recovered.failed.is_empty() {
                    tracing::warn!(jobs = ?recovered.failed, "expired leases: jobs failed after their last attempt");
                }
            }
            Err(e) => tracing::error!(error = %e, "recovering expired leases"),
        }
    }
}

async fn slot_loop(state: AppState, pool: Arc<rayon::ThreadPool>, owner: String) {
    let mut shutdown = state.inner.shutdown.clone();
    loop {
        if *shutdown.borrow() {
            return;
        }
        match state.store().claim(&owner, state.settings().lease).await {
            Ok(Some(claim)) => {
                state.publish(claim.lease.job_id);
                run_job(&state, &pool, claim).await;
            }
            Ok(None) => {
                tokio::select! {
                    _ = state.inner.work_available.notified() => {}
                    // A safety net for wake-ups from other processes or recovery.
                    _ = tokio::time::sleep(Duration::from_millis(500)) => {}
                    _ = shutdown.changed() => {}
                }
            }
            Err(e) => {
                tracing::error!(error = %e, "claiming a job");
                tokio::time::sleep(Duration::from_secs(1)).await;
            }
        }
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// How the solver thread ended.
enum Ran {
    Output(Box<RunOutput>),
    Error(SolverError),
    Panicked(String),
}

#[tracing::instrument(skip_all, fields(job = %claim.lease.job_id, attempt = claim.attempt))]
async fn run_job(state: &AppState, pool: &Arc<rayon::ThreadPool>, claim: Claim) {
    let lease = claim.lease.clone();
    let job = lease.job_id;
    tracing::info!("job started");
    // The scenario was validated at submission; it is checked again since the code may differ.
    let prepared = match floodsph_scenario::parse(&claim.scenario)
        .and_then(|s| floodsph_scenario::prepare(&s, FileAccess::Denied))
    {
        Ok(p) => p,
        Err(e) => {
            finish(
                state,
                &lease,
                Outcome::Failed {
                    error: format!("invalid scenario: {e}"),
                },
                None,
            )
            .await;
            return;
        }
    };
    let stop = Arc::new(StopFlags::default());
    state.running().insert(job, stop.clone());
    let (tx, rx) = mpsc::channel(256);
    let name = prepared.scenario.name.clone().unwrap_or_default();
    let hooks = state.settings().test_hooks;
    let observer = ChannelObserver {
        tx,
        stop: stop.clone(),
        next_index: 0,
        test_panic: hooks && name == TEST_PANIC_NAME,
        test_sleep: name
            .strip_prefix(TEST_SLOW_PREFIX)
            .filter(|_| hooks)
            .and_then(|ms| ms.parse().ok())
            .map(Duration::from_millis),
    };
    let prepared = Arc::new(prepared);
    let solver = {
        let (prepared, pool) = (prepared.clone(), pool.clone());
        tokio::task::spawn_blocking(move || {
            let mut observer = observer;
            match std::panic::catch_unwind(AssertUnwindSafe(|| {
                floodsph_sph::run(&prepared, &pool, &mut observer)
            })) {
                Ok(Ok(output)) => Ran::Output(Box::new(output)),
                Ok(Err(e)) => Ran::Error(e),
                Err(p) => Ran::Panicked(panic_message(p.as_ref())),
            }
        })
    };
    let gauge_names: Vec<(String, floodsph_results::GaugeKind)> = claim_gauges(&prepared);
    record(state, &lease, claim.attempt, &gauge_names, &stop, rx).await;
    let ran = match solver.await {
        Ok(ran) => ran,
        Err(e) => Ran::Panicked(format!("the solver task failed: {e}")),
    };
    state.running().remove(&job);
    state.inner.metrics.set_rate(job, None);
    if stop.lease_lost.load(Ordering::Relaxed) {
        tracing::warn!("lease lost: another worker owns the job now; results dropped");
        return;
    }
    let cancelled = stop.cancel.load(Ordering::Relaxed);
    let shutting_down = stop.shutdown.load(Ordering::Relaxed);
    match ran {
        Ran::Output(output)
            if output.summary.status == "cancelled" && !cancelled && shutting_down =>
        {
            release(state, &lease).await
        }
        Ran::Output(output) if output.summary.status == "cancelled" => {
            let summary = serde_json::to_value(&output.summary).ok();
            finish(state, &lease, Outcome::Cancelled { summary }, None).await
        }
        Ran::Output(output) => {
            let wet = prepared.scenario.output.wet_depth_m();
            let results = RunResults {
                max_depth_asc: ascii_grid(&output.max_depth),
                arrival_time_asc: ascii_grid(&output.arrival_time),
                max_velocity_asc: ascii_grid(&output.max_velocity),
                extent_geojson: extent_geojson(&output.max_depth, wet).to_string(),
                gauges: output.gauges,
            };
            match serde_json::to_value(&output.summary) {
                Ok(summary) => {
                    finish(
                        state,
                        &lease,
                        Outcome::Succeeded { summary },
                        Some(&results),
                    )
                    .await
                }
                Err(e) => {
                    let error = format!("encoding the summary: {e}");
                    finish(state, &lease, Outcome::Failed { error }, None).await
                }
            }
        }
        Ran::Error(e) if shutting_down && !cancelled => {
            // The run may have stopped because of the shutdown; run it again after the restart.
            tracing::info!(error = %e, "solver error during shutdown; giving the job back");
            release(state, &lease).await
        }
        Ran::Error(e) => {
            finish(
                state,
                &lease,
                Outcome::Failed {
                    error: e.to_string(),
                },
                None,
            )
            .await
        }
        Ran::Panicked(msg) => {
            tracing::error!(panic = %msg, "the solver panicked");
            let error = format!("internal error: the solver panicked: {msg}");
            finish(state, &lease, Outcome::Failed { error }, None).await
        }
    }
}

fn claim_gauges(prepared: &Prepared) -> Vec<(String, floodsph_results::GaugeKind)> {
    prepared
        .scenario
        .gauges
        .iter()
        .map(|g| {
            let kind = if g.segment.is_some() {
                floodsph_results::GaugeKind::Line
            } else {
                floodsph_results::GaugeKind::Point
            };
            (g.name.clone(), kind)
        })
        .collect()
}

async fn finish(state: &AppState, lease: &Lease, outcome: Outcome, results: Option<&RunResults>) {
    let status = match &outcome {
        Outcome::Succeeded { .. } => "succeeded",
        Outcome::Cancelled { .. } => "cancelled",
        Outcome::Failed { .. } => "failed",
    };
    // Retry a failing write a few times: the job must not stay "running" for a passing hiccup.
    for attempt in 0..5u32 {
        match state.store().finish(lease, &outcome, results).await {
            Ok(_) => {
                state.publish(lease.job_id);
                tracing::info!(status, "job finished");
                return;
            }
            Err(StoreError::LeaseLost(_)) => {
                tracing::warn!("lease lost before the job could be finished");
                return;
            }
            Err(e) => {
                tracing::error!(error = %e, attempt, "finishing the job");
                tokio::time::sleep(Duration::from_millis(200 << attempt)).await;
            }
        }
    }
    // Left running: its lease expires and recovery runs it again.
}

async fn release(state: &AppState, lease: &Lease) {
    match state.store().release(lease).await {
        Ok(_) => {
            state.publish(lease.job_id);
            tracing::info!("job given back to the queue");
        }
        // Otherwise its lease expires and recovery puts it back.
        Err(e) => tracing::error!(error = %e, "giving the job back to the queue"),
    }
}

/// Receive the solver's reports until it is done, writing them in batches.
async fn record(
    state: &AppState,
    lease: &Lease,
    attempt: u32,
    gauges: &[(String, floodsph_results::GaugeKind)],
    stop: &Arc<StopFlags>,
    mut rx: mpsc::Receiver<Report>,
) {
    let heartbeat_every = state.settings().lease / 4;
    let mut shutdown = state.inner.shutdown.clone();
    let mut pending: Vec<SampleRow> = vec![];
    let mut progress: Option<Progress> = None;
    let mut progress_dirty = false;
    let mut last_progress_event = Instant::now() - PROGRESS_EVENT_EVERY;
    let mut last_write = Instant::now();
    let mut last_rate: Option<(Instant, u64, usize)> = None;
    let mut tick = tokio::time::interval(FLUSH);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut open = true;
    while open || !pending.is_empty() || progress_dirty {
        let mut force = false;
        // Also when the shutdown began before this run did (the select below only sees changes).
        if *shutdown.borrow() {
            stop.shutdown.store(true, Ordering::Relaxed);
        }
        if open {
            tokio::select! {
                msg = rx.recv() => match msg {
                    Some(Report::Output { index, samples }) => {
                        pending.extend(samples.into_iter().enumerate().map(|(g, sample)| SampleRow {
                            output_idx: index,
                            gauge_idx: g as u32,
                            sample: without_negative_zero(sample),
                        }));
                        if pending.len() < MAX_BATCH_ROWS {
                            continue;
                        }
                    }
                    Some(Report::Progress(p)) => {
                        if let Some((t0, steps0, _)) = last_rate {
                            let dt = t0.elapsed().as_secs_f64();
                            let dsteps = p.steps.saturating_sub(steps0);
                            state.inner.metrics.add_particle_steps(dsteps * p.particles as u64);
                            if dt > 0.0 {
                                state.inner.metrics.set_rate(lease.job_id, Some(dsteps as f64 * p.particles as f64 / dt));
                            }
                        }
                        last_rate = Some((Instant::now(), p.steps, p.particles));
                        progress = Some(p);
                        progress_dirty = true;
                        continue;
                    }
                    None => {
                        open = false;
                        force = true;
                    }
                },
                _ = tick.tick() => {}
                _ = shutdown.changed(), if !*shutdown.borrow() => {
                    stop.shutdown.store(true, Ordering::Relaxed);
                    continue;
                }
            }
        } else {
            force = true;
        }
        if stop.lease_lost.load(Ordering::Relaxed) {
            // Keep draining so the solver is never blocked, but write nothing.
            pending.clear();
            progress_dirty = false;
            continue;
        }
        let due = force
            || !pending.is_empty()
            || progress_dirty
            || last_write.elapsed() >= heartbeat_every;
        if !due {
            continue;
        }
        let mut batch = Batch::default();
        if !pending.is_empty() {
            batch.gauge_event = Some(gauge_event(attempt, gauges, &pending));
            batch.samples = std::mem::take(&mut pending);
        }
        if progress_dirty {
            if let Some(p) = &progress {
                batch.progress = Some(progress_json(p));
                batch.progress_event =
                    last_progress_event.elapsed() >= PROGRESS_EVENT_EVERY || force;
            }
        }
        match state.store().record_batch(lease, &batch).await {
            Ok((cancel, events)) => {
                last_write = Instant::now();
                progress_dirty = false;
                if batch.progress_event {
                    last_progress_event = Instant::now();
                }
                if cancel {
                    stop.cancel.store(true, Ordering::Relaxed);
                }
                if !events.is_empty() {
                    state.publish(lease.job_id);
                }
            }
            Err(StoreError::LeaseLost(_)) => {
                stop.lease_lost.store(true, Ordering::Relaxed);
            }
            Err(e) => {
                // Keep the samples and try again at the next tick.
                tracing::error!(error = %e, "writing a batch");
                pending = batch.samples;
                if !open {
                    tokio::time::sleep(FLUSH).await;
                }
            }
        }
    }
}

/// SQLite stores a whole REAL as an integer, so -0 reads back as 0: stream what the database
/// will give back. (Equal as numbers, and the same in the CSV.)
fn without_negative_zero(s: GaugeSample) -> GaugeSample {
    let z = |v: Option<f64>| v.map(|x| if x == 0.0 { 0.0 } else { x });
    GaugeSample {
        t: if s.t == 0.0 { 0.0 } else { s.t },
        depth: z(s.depth),
        level: z(s.level),
        vx: z(s.vx),
        vy: z(s.vy),
        discharge: z(s.discharge),
    }
}

/// A `gauge` event: the batch's samples grouped per gauge, in the /gauges format.
fn gauge_event(
    attempt: u32,
    gauges: &[(String, floodsph_results::GaugeKind)],
    rows: &[SampleRow],
) -> Value {
    let mut series: Vec<GaugeSeries> = gauges
        .iter()
        .map(|(name, kind)| GaugeSeries {
            name: name.clone(),
            kind: *kind,
            samples: vec![],
        })
        .collect();
    for r in rows {
        if let Some(s) = series.get_mut(r.gauge_idx as usize) {
            s.samples.push(r.sample);
        }
    }
    json!({ "attempt": attempt, "gauges": series })
}
