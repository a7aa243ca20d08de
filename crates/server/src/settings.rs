//! Configuration: `floodsph serve` arguments (also read from FLOODSPH_* variables).

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

/// `floodsph serve`: the job service.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "FLOODSPH_ADDR", default_value = "127.0.0.1:8080")]
    pub addr: SocketAddr,
    /// The SQLite database file (created with its schema on first start).
    #[arg(long, env = "FLOODSPH_DATABASE", default_value = "floodsph.db")]
    pub database: PathBuf,
    /// Jobs run at once (each run uses the whole solver pool; 0 accepts jobs but runs none).
    #[arg(long, env = "FLOODSPH_WORKERS", default_value_t = 1)]
    pub workers: usize,
    /// Threads of the solver's rayon pool (default: all cores).
    #[arg(long, env = "FLOODSPH_SOLVER_THREADS")]
    pub solver_threads: Option<usize>,
    /// Largest request body in MiB (a scenario carries its DEM as text).
    #[arg(long, env = "FLOODSPH_BODY_LIMIT_MIB", default_value_t = 64)]
    pub body_limit_mib: usize,
    /// Attempts before a job whose worker keeps getting lost is failed.
    #[arg(long, env = "FLOODSPH_MAX_ATTEMPTS", default_value_t = 3)]
    pub max_attempts: u32,
    /// Lease of a running job in seconds; a worker renews it several times per lease.
    #[arg(long, env = "FLOODSPH_LEASE_S", default_value_t = 30.0)]
    pub lease_s: f64,
    /// Test hooks (magic scenario names that make a run panic or slow down). Never in production.
    #[arg(long, env = "FLOODSPH_TEST_HOOKS", hide = true,
          value_parser = clap::builder::BoolishValueParser::new())]
    pub test_hooks: bool,
}

/// The service's settings, resolved.
#[derive(Debug, Clone)]
pub struct Settings {
    pub addr: SocketAddr,
    pub database: PathBuf,
    pub workers: usize,
    pub solver_threads: Option<usize>,
    pub body_limit_bytes: usize,
    pub max_attempts: u32,
    pub lease: Duration,
    /// How often expired leases are looked for.
    pub recovery_interval: Duration,
    /// Keep-alive comments on idle SSE streams.
    pub sse_keep_alive: Duration,
    /// How long shutdown waits for running jobs to be given back to the queue.
    pub shutdown_grace: Duration,
    pub test_hooks: bool,
}

impl Settings {
    /// Defaults for `database` (what `floodsph serve` without arguments does).
    pub fn new(database: PathBuf) -> Settings {
        Settings {
            addr: SocketAddr::from(([127, 0, 0, 1], 8080)),
            database,
            workers: 1,
            solver_threads: None,
            body_limit_bytes: 64 << 20,
            max_attempts: 3,
            lease: Duration::from_secs(30),
            recovery_interval: Duration::from_secs(5),
            sse_keep_alive: Duration::from_secs(15),
            shutdown_grace: Duration::from_secs(30),
            test_hooks: false,
        }
    }
}

impl From<ServeArgs> for Settings {
    fn from(a: ServeArgs) -> Settings {
        let mut s = Settings::new(a.database);
        s.addr = a.addr;
        s.workers = a.workers;
        s.solver_threads = a.solver_threads;
        s.body_limit_bytes = a.body_limit_mib.saturating_mul(1 << 20);
        s.max_attempts = a.max_attempts.max(1);
        s.lease = Duration::from_secs_f64(a.lease_s.clamp(1.0, 86_400.0));
        s.recovery_interval = (s.lease / 3).min(Duration::from_secs(5));
        s.test_hooks = a.test_hooks;
        s
    }
}
