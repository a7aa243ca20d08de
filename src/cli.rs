//! Command-line wiring: argument parsing, files in and out, exit codes. No logic of its own.

use anyhow::Context;
use clap::{Parser, Subcommand};
use floodsph_results::{ascii_grid, extent_geojson, gauges_csv, GaugeSample};
use floodsph_scenario::{FileAccess, Prepared, ScenarioError};
use floodsph_sph::{Observer, Progress};
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit status for invalid input (the scenario, or the command line itself).
const EXIT_INVALID: u8 = 2;

#[derive(Parser)]
#[command(
    name = "floodsph",
    version,
    about = "Flood modelling with SPH for the shallow-water equations"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario file and write its results to a folder.
    Run {
        /// The scenario (JSON, SCENARIO.md).
        file: PathBuf,
        /// Output folder (created if missing).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Solver threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Check a scenario file without running it.
    Validate { file: PathBuf },
    /// Measure solver throughput (particle-steps per second) against particles and threads.
    Bench(crate::bench::BenchArgs),
    /// Run the paper's cases (CASES.md) and write paper-cases.md with SVG plots.
    Report(crate::report::ReportArgs),
    /// Run the job service (HTTP API, job queue in SQLite, worker pool); see docs/service.md.
    Serve(floodsph_server::ServeArgs),
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(EXIT_INVALID)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    let result = match cli.command {
        Command::Run {
            file,
            out,
            threads,
            quiet,
        } => run(&file, &out, threads, quiet),
        Command::Bench(args) => crate::bench::run(&args),
        Command::Report(args) => crate::report::run(args),
        Command::Serve(args) => floodsph_server::serve_blocking(args).map_err(anyhow::Error::from),
        Command::Validate { file } => load(&file).map(|p| {
            println!(
                "{}: valid ({}D, {} s)",
                file.display(),
                p.scenario.dimensions,
                p.scenario.duration_s
            );
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(invalid) = e.downcast_ref::<Invalid>() {
                eprintln!("error: {}", invalid.0);
                ExitCode::from(EXIT_INVALID)
            } else {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        }
    }
}

/// Input that was refused before any work started (exit status 2).
#[derive(Debug)]
struct Invalid(String);

impl std::fmt::Display for Invalid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for Invalid {}

fn invalid(file: &Path, e: ScenarioError) -> anyhow::Error {
    anyhow::Error::new(Invalid(format!("{}: {e}", file.display())))
}

fn load(file: &Path) -> anyhow::Result<Prepared> {
    let text = std::fs::read_to_string(file).map_err(|e| {
        anyhow::Error::new(Invalid(format!("{}: cannot read: {e}", file.display())))
    })?;
    let scenario = floodsph_scenario::parse(&text).map_err(|e| invalid(file, e))?;
    let dir = file.parent().unwrap_or(Path::new("."));
    floodsph_scenario::prepare(&scenario, FileAccess::RelativeTo(dir)).map_err(|e| invalid(file, e))
}

fn run(file: &Path, out: &Path, threads: Option<usize>, quiet: bool) -> anyhow::Result<()> {
    let prepared = load(file)?;
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(anyhow::Error::new(Invalid(
                "--threads: must be at least 1".into(),
            )));
        }
        builder = builder.num_threads(n);
    }
    let pool = builder.build().context("starting the solver threads")?;
    let mut observer = ProgressBar::new(quiet, prepared.scenario.duration_s);
    let output = match floodsph_sph::run(&prepared, &pool, &mut observer) {
        Ok(o) => o,
        Err(floodsph_sph::SolverError::Unsupported { path, what }) => {
            return Err(anyhow::Error::new(Invalid(format!(
                "{}: {path}: not supported yet: {what}",
                file.display()
            ))))
        }
        Err(e) => return Err(e.into()),
    };
    observer.finish();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let write = |name: &str, text: String| {
        let path = out.join(name);
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
    };
    write("gauges.csv", gauges_csv(&output.gauges))?;
    write("max_depth.asc", ascii_grid(&output.max_depth))?;
    write("arrival_time.asc", ascii_grid(&output.arrival_time))?;
    write("max_velocity.asc", ascii_grid(&output.max_velocity))?;
    let wet = prepared.scenario.output.wet_depth_m();
    write(
        "extent.geojson",
        serde_json::to_string(&extent_geojson(&output.max_depth, wet))?,
    )?;
    // The summary last: its presence says the other files are complete.
    write(
        "summary.json",
        serde_json::to_string_pretty(&output.summary)? + "\n",
    )?;
    if !quiet {
        let s = &output.summary;
        eprintln!(
            "{}: {} steps, {} particles, {:.2} s wall, volume error {:.2e} %, {} particles lost -> {}",
            s.status,
            s.steps,
            s.particles_final,
            s.wall_s,
            s.volume.error_pct,
            s.particles_lost,
            out.display()
        );
    }
    Ok(())
}

/// Progress on stderr: simulated time, steps/s, ETA.
struct ProgressBar {
    bar: Option<indicatif::ProgressBar>,
}

impl ProgressBar {
    fn new(quiet: bool, duration_s: f64) -> Self {
        let bar = (!quiet).then(|| {
            let bar = indicatif::ProgressBar::new((duration_s * 1000.0).round() as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar
        });
        ProgressBar { bar }
    }
    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

impl Observer for ProgressBar {
    fn on_output(&mut self, _t: f64, _samples: &[GaugeSample]) {}
    fn on_progress(&mut self, p: &Progress) -> ControlFlow<()> {
        if let Some(bar) = &self.bar {
            bar.set_position((p.simulated_s * 1000.0).round() as u64);
            bar.set_message(p.to_string());
        }
        ControlFlow::Continue(())
    }
}
