//! `floodsph bench` (no subcommand): solver throughput on a 2D wet dam break against particle count and threads.
//!
//! Each configuration (particle count x thread count) sets the basin up afresh, runs a fixed
//! number of steps, and repeats; the median wall time of the steps alone (set-up excluded) gives
//! the particle-steps per second. Memory per particle is the rise of the process's peak resident
//! set (VmHWM, reset through /proc/self/clear_refs before each configuration) over what it held
//! before, divided by the particles: everything one run allocates, transient buffers included.
//! Run it alone on the machine: other processes share the cores.

use anyhow::Context;
use floodsph_cases::metrics::median;
use floodsph_results::PassWall;
use floodsph_scenario::{prepare, FileAccess};
use floodsph_sph::Simulation;
use std::time::Instant;

#[derive(clap::Args, Debug, Clone)]
pub struct ThroughputArgs {
    /// A smaller sweep that takes seconds (1e3 to 1e5 particles, 3 repetitions).
    #[arg(long)]
    pub quick: bool,
    /// Particle counts, comma-separated (default 1000,10000,100000,1000000).
    #[arg(long, value_delimiter = ',')]
    pub particles: Vec<usize>,
    /// Thread counts, comma-separated (default 1,2).
    #[arg(long, value_delimiter = ',')]
    pub threads: Vec<usize>,
    /// Steps per run (default: about 2e6 particle-steps, between 10 and 200 steps).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Runs per configuration, the median is reported (default 5; 3 with --quick).
    #[arg(long)]
    pub repeats: Option<usize>,
}

/// A square basin, 100 m a side, half at 1 m and half at 0.5 m depth (a wet dam break).
fn dam_break(particles: usize) -> String {
    let side = 100.0;
    let spacing = side / (particles as f64).sqrt();
    format!(
        r#"{{ "version": 1, "dimensions": 2, "duration_s": 1000,
        "terrain": {{ "plane": {{ "extent": [0, 0, {side}, {side}], "z0": 0 }} }},
        "manning": 0.02,
        "initial_water": [ {{ "box": [0, 0, 50, {side}], "depth": 1.0 }}, {{ "box": [50, 0, {side}, {side}], "depth": 0.5 }} ],
        "numerics": {{ "particle_spacing_m": {spacing} }} }}"#
    )
}

/// A field of /proc/self/status in bytes.
fn status_bytes(field: &str) -> Option<u64> {
    super::proc_status_bytes("/proc/self/status", field)
}

/// CPU time of the whole process (all threads, user + system), from /proc/self/stat, in
/// seconds (clock ticks of 1/100 s, the Linux default).
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Reset the peak resident set to the current one (Linux 4.0 and later); false if refused.
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

struct Row {
    threads: usize,
    particles: usize,
    steps: usize,
    median_s: f64,
    min_s: f64,
    max_s: f64,
    /// Median CPU time (all threads) per particle-step, ns.
    cpu_ns: Option<f64>,
    bytes_per_particle: Option<f64>,
    /// Per pass, the median over the runs of its wall time per particle-step (ns).
    pass_ns: Vec<f64>,
}

/// The step's passes' wall seconds (a throughput run has no outputs), as [`PassWall`] names
/// them.
fn pass_seconds(w: &PassWall) -> Vec<f64> {
    w.step_passes().iter().map(|&(_, s)| s).collect()
}

impl Row {
    fn rate(&self) -> f64 {
        (self.particles * self.steps) as f64 / self.median_s
    }
}

pub fn run(args: &ThroughputArgs) -> anyhow::Result<()> {
    let particles = if !args.particles.is_empty() {
        args.particles.clone()
    } else if args.quick {
        vec![1_000, 10_000, 100_000]
    } else {
        vec![1_000, 10_000, 100_000, 1_000_000]
    };
    let threads = if args.threads.is_empty() {
        vec![1, 2]
    } else {
        args.threads.clone()
    };
    let repeats = args
        .repeats
        .unwrap_or(if args.quick { 3 } else { 5 })
        .max(1);
    println!(
        "2D wet dam break, 100 x 100 m basin; median of {repeats} runs per row (min..max in brackets)\n"
    );
    println!("| threads | particles | steps | median wall (s) | particle-steps/s | wall ns per particle-step | CPU ns per particle-step | memory / particle (B) |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut rows: Vec<Row> = Vec::new();
    for &requested in &particles {
        let scenario = floodsph_scenario::parse(&dam_break(requested)).context("bench scenario")?;
        let prepared = prepare(&scenario, FileAccess::Denied).context("bench scenario")?;
        let steps = args
            .steps
            .unwrap_or_else(|| (2_000_000 / requested.max(1)).clamp(10, 200));
        for &t in &threads {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(t).build()?;
            let mut walls = Vec::with_capacity(repeats);
            let mut cpus = Vec::with_capacity(repeats);
            let mut n = 0;
            let mut bytes = None;
            let mut passes = Vec::with_capacity(repeats);
            for k in 0..repeats {
                let before = status_bytes("VmRSS:");
                let reset = reset_peak_rss();
                let mut sim = Simulation::from_scenario(&prepared, &pool)?;
                n = sim.particles();
                // The construction evaluated the forces once: not a step.
                let constructed = pass_seconds(&sim.pass_wall());
                let started = Instant::now();
                let cpu_before = process_cpu_s();
                // All steps inside the pool, as `floodsph_sph::run` takes them: no hand-over
                // between threads per step.
                pool.install(|| {
                    for _ in 0..steps {
                        let dt = sim.stable_dt();
                        sim.step(dt);
                    }
                });
                walls.push(started.elapsed().as_secs_f64());
                let stepped = pass_seconds(&sim.pass_wall());
                passes.push(
                    stepped
                        .iter()
                        .zip(&constructed)
                        .map(|(after, before)| after - before)
                        .collect::<Vec<f64>>(),
                );
                if let (Some(a), Some(b)) = (cpu_before, process_cpu_s()) {
                    cpus.push((b - a) * 1e9 / (n * steps) as f64);
                }
                if k == 0 && reset {
                    if let (Some(before), Some(peak)) = (before, status_bytes("VmHWM:")) {
                        bytes = Some(peak.saturating_sub(before) as f64 / n as f64);
                    }
                }
                drop(sim);
            }
            let (min_s, max_s) = walls
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
            let row = Row {
                threads: t,
                particles: n,
                steps,
                median_s: median(&walls),
                min_s,
                max_s,
                cpu_ns: (cpus.len() == walls.len()).then(|| median(&cpus)),
                bytes_per_particle: bytes,
                pass_ns: (0..passes.first().map_or(0, Vec::len))
                    .map(|p| {
                        let of_pass: Vec<f64> = passes.iter().map(|r| r[p]).collect();
                        median(&of_pass) * 1e9 / (n * steps) as f64
                    })
                    .collect(),
            };
            println!(
                "| {} | {} | {} | {:.3} ({:.3}..{:.3}) | {:.3e} | {:.0} | {} | {} |",
                row.threads,
                row.particles,
                row.steps,
                row.median_s,
                row.min_s,
                row.max_s,
                row.rate(),
                1e9 / row.rate(),
                row.cpu_ns.map_or("?".into(), |c| format!("{c:.0}")),
                row.bytes_per_particle
                    .map_or("?".into(), |b| format!("{b:.0}")),
            );
            rows.push(row);
        }
    }
    // Where the step's time goes (the construction's evaluation left out).
    println!("\nWall ns per particle-step by pass (medians over the runs):\n");
    let names: Vec<&str> = PassWall::default()
        .step_passes()
        .iter()
        .map(|&(name, _)| name.trim_end_matches("_s"))
        .collect();
    println!("| threads | particles | {} |", names.join(" | "));
    println!("|---|---|{}", "---|".repeat(names.len()));
    for row in &rows {
        let cells: Vec<String> = row.pass_ns.iter().map(|ns| format!("{ns:.0}")).collect();
        println!(
            "| {} | {} | {} |",
            row.threads,
            row.particles,
            cells.join(" | ")
        );
    }
    // Speed-up from the fewest to the most threads, per particle count.
    if let (Some(&lo), Some(&hi)) = (threads.iter().min(), threads.iter().max()) {
        if lo != hi {
            println!();
            for &requested in &particles {
                let find = |t: usize| {
                    rows.iter().find(|r| {
                        r.threads == t && r.particles.abs_diff(requested) * 10 < requested
                    })
                };
                if let (Some(a), Some(b)) = (find(lo), find(hi)) {
                    println!(
                        "speed-up {lo} -> {hi} threads at {} particles: {:.2}x",
                        a.particles,
                        b.rate() / a.rate()
                    );
                }
            }
        }
    }
    Ok(())
}
