//! The floodsph job service (DESIGN.md §3): `floodsph serve`.
//!
//! - [`router`]: the HTTP API (api/openapi.yaml), shared by the binary and the tests.
//! - [`start`]: the whole service on a listener — store, router, worker pool, lease recovery —
//!   returning a [`Server`] handle; [`serve_blocking`] is `floodsph serve`.
//! - Shutdown (SIGTERM/SIGINT, or [`Server::shutdown`]): stop accepting, end SSE streams, stop
//!   the running solvers and give their jobs back to the queue, close the database.
//!
//! One server per database file: at start-up every job still marked running belongs to a
//! server that died, and goes back to the queue (or fails after its last attempt).

mod api;
mod error;
mod metrics;
mod settings;
mod sse;
mod state;
mod worker;

pub use api::{route_table, router};
pub use error::ApiError;
pub use settings::{ServeArgs, Settings};
pub use state::AppState;
pub use worker::{TEST_PANIC_NAME, TEST_SLOW_PREFIX};

use floodsph_store::{Store, StoreError, StoreOptions};
use std::net::SocketAddr;
use std::sync::Arc;
use tokio::net::TcpListener;
use tokio::sync::watch;

#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("opening the database {path}: {source}")]
    Store {
        path: std::path::PathBuf,
        source: StoreError,
    },
    #[error("recovering the jobs of the previous run: {0}")]
    Recover(StoreError),
    #[error("listening on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        source: std::io::Error,
    },
    #[error("serving HTTP: {0}")]
    Http(std::io::Error),
    #[error("starting the solver threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
    #[error("starting the async runtime: {0}")]
    Runtime(std::io::Error),
}

/// A running service.
pub struct Server {
    addr: SocketAddr,
    state: AppState,
    shutdown: Arc<watch::Sender<bool>>,
    task: tokio::task::JoinHandle<Result<(), ServeError>>,
}

impl Server {
    /// The address it listens on (the real port when started on port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    pub fn state(&self) -> &AppState {
        &self.state
    }

    /// Graceful shutdown: running jobs go back to the queue. Returns once everything stopped.
    pub async fn shutdown(self) -> Result<(), ServeError> {
        let _ = self.shutdown.send(true);
        self.wait().await
    }

    /// Wait until the server stops (after a shutdown).
    pub async fn wait(self) -> Result<(), ServeError> {
        match self.task.await {
            Ok(r) => r,
            Err(e) => Err(ServeError::Http(std::io::Error::other(e))),
        }
    }
}

/// Open the store, recover the previous run's jobs, and serve on `settings.addr`.
pub async fn start(settings: Settings) -> Result<Server, ServeError> {
    let listener = TcpListener::bind(settings.addr)
        .await
        .map_err(|source| ServeError::Bind {
            addr: settings.addr,
            source,
        })?;
    start_on(listener, settings).await
}

/// [`start`] on a listener that is already bound.
pub async fn start_on(listener: TcpListener, settings: Settings) -> Result<Server, ServeError> {
    let addr = listener.local_addr().map_err(ServeError::Http)?;
    let store = Store::open(&settings.database, &StoreOptions::default())
        .await
        .map_err(|source| ServeError::Store {
            path: settings.database.clone(),
            source,
        })?;
    let (recovered, _) = store.recover(true).await.map_err(ServeError::Recover)?;
    if recovered != Default::default() {
        tracing::warn!(
            ?recovered,
            "jobs of a previous run that did not end cleanly"
        );
    }
    let mut pool = rayon::ThreadPoolBuilder::new().thread_name(|i| format!("solver-{i}"));
    if let Some(n) = settings.solver_threads {
        pool = pool.num_threads(n.max(1));
    }
    let pool = Arc::new(pool.build()?);
    let (shutdown_tx, shutdown_rx) = watch::channel(false);
    // The serving task keeps the sender alive: receivers then only ever see `true`, never a
    // closed channel (which would make their `changed()` return at once, in a loop).
    let shutdown_tx = Arc::new(shutdown_tx);
    let keep_sender = shutdown_tx.clone();
    let state = AppState::new(store.clone(), settings.clone(), shutdown_rx.clone());
    let workers = tokio::spawn(worker::run_pool(state.clone(), pool));
    let app = router(state.clone());
    let grace = settings.shutdown_grace;
    let task = tokio::spawn(async move {
        let mut stop = shutdown_rx.clone();
        let served = axum::serve(listener, app)
            .with_graceful_shutdown(async move {
                let _ = stop.wait_for(|s| *s).await;
            })
            .await;
        // The workers saw the same signal; wait for them to give their jobs back.
        if tokio::time::timeout(grace, workers).await.is_err() {
            tracing::error!("workers did not stop in time; their leases will expire");
        }
        store.close().await;
        drop(keep_sender);
        served.map_err(ServeError::Http)
    });
    tracing::info!(%addr, "floodsph serving");
    Ok(Server {
        addr,
        state,
        shutdown: shutdown_tx,
        task,
    })
}

/// `floodsph serve`: run until SIGTERM or SIGINT.
pub fn serve_blocking(args: ServeArgs) -> Result<(), ServeError> {
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| "info,tower_http=info,sqlx=warn".into()),
        )
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_writer(std::io::stderr)
        .try_init();
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(ServeError::Runtime)?;
    runtime.block_on(async move {
        let server = start(Settings::from(args)).await?;
        shutdown_signal().await;
        tracing::info!("shutting down: running jobs go back to the queue");
        server.shutdown().await
    })
}

async fn shutdown_signal() {
    let ctrl_c = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await
        }
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
    }
}
