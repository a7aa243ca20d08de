//! `floodsph bench`: the solver's throughput sweep ([`throughput`], no subcommand) and the
//! speed-against-error suite of reference cases (`floodsph bench suite`, [`suite`]).

mod metrics;
mod suite;
mod throughput;

#[derive(clap::Args, Debug, Clone)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: Option<BenchCommand>,
    #[command(flatten)]
    pub throughput: throughput::ThroughputArgs,
}

#[derive(clap::Subcommand, Debug, Clone)]
pub enum BenchCommand {
    /// Run the reference cases at several particle spacings: wall time, particles, steps,
    /// particle-steps/s, peak memory and the error against the reference; writes
    /// speed-vs-error.md and one SVG per case (docs/speed-vs-error.md says how).
    Suite(suite::SuiteArgs),
}

pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    match &args.command {
        None => throughput::run(&args.throughput),
        Some(BenchCommand::Suite(suite)) => suite::run(suite),
    }
}

/// A `kB` field (`VmHWM:`, `VmRSS:`) of a /proc/PID/status file, in bytes.
pub(crate) fn proc_status_bytes(path: &str, field: &str) -> Option<u64> {
    let status = std::fs::read_to_string(path).ok()?;
    let line = status.lines().find(|l| l.starts_with(field))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The 1, 5 and 15 minute load averages, as /proc/loadavg gives them ("?" elsewhere).
pub(crate) fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

/// The commit the binary was built from, as `git describe --always --dirty` gave it ("unknown"
/// outside git).
pub(crate) fn commit() -> String {
    // Set by build.rs at build time: a copied binary run from a checkout that has moved on
    // still names its own code.
    env!("FLOODSPH_BUILD_COMMIT").to_string()
}
