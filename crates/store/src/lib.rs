//! The job service's store: SQLite through sqlx (DESIGN.md §3).
//!
//! - One writer connection and a read pool, WAL mode, `busy_timeout` in the connect options so
//!   every connection has it. Every write goes through the single writer, so writers never fight
//!   over SQLite's lock ("database is locked" cannot happen between our own writes); readers never
//!   block the writer in WAL mode.
//! - The queue: [`Store::claim`] takes the oldest queued job in one `UPDATE … RETURNING`
//!   statement, bumps `attempts` and the fencing token `lease_token`. Every later write of that
//!   worker names its [`Lease`]; once the lease was taken over (expired and recovered) or the job
//!   was finished by someone else, the write fails with [`StoreError::LeaseLost`] and changes
//!   nothing.
//! - The event log `job_events` is the SSE stream: every state change writes its event in the same
//!   transaction, so the log and the job never disagree.
//! - A claim deletes the earlier attempt's gauge samples and extents, and the samples' primary key
//!   is (job, output index, gauge): a retried job's results replace the earlier ones, with neither
//!   duplicates nor gaps.

mod jobs;
mod results;

pub use jobs::*;
pub use results::*;

use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};
use std::path::Path;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database: {0}")]
    Database(#[from] sqlx::Error),
    #[error("migrating the database: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// The worker's lease was taken over, or the job is no longer running: stop writing.
    #[error("the lease on job {0} is lost")]
    LeaseLost(uuid::Uuid),
    #[error("corrupt row in {table}: {message}")]
    Corrupt {
        table: &'static str,
        message: String,
    },
}

impl StoreError {
    fn corrupt(table: &'static str, message: impl std::fmt::Display) -> Self {
        StoreError::Corrupt {
            table,
            message: message.to_string(),
        }
    }
}

pub type Result<T, E = StoreError> = std::result::Result<T, E>;

/// How to open the store.
#[derive(Debug, Clone)]
pub struct StoreOptions {
    /// Connections of the read pool.
    pub read_connections: u32,
    /// How long a statement waits for SQLite's lock before failing.
    pub busy_timeout: Duration,
}

impl Default for StoreOptions {
    fn default() -> Self {
        StoreOptions {
            read_connections: 8,
            busy_timeout: Duration::from_secs(10),
        }
    }
}

/// The database: a single writer connection and a pool of readers.
#[derive(Clone, Debug)]
pub struct Store {
    writer: SqlitePool,
    reader: SqlitePool,
}

static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("../../migrations");

impl Store {
    /// Open (creating it if missing) the database file and apply the migrations.
    pub async fn open(path: &Path, options: &StoreOptions) -> Result<Store> {
        let base = SqliteConnectOptions::new()
            .filename(path)
            .busy_timeout(options.busy_timeout)
            .foreign_keys(true);
        let writer_options = base
            .clone()
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            // Durable across a process crash in WAL mode; an OS crash may lose the last commits.
            .synchronous(SqliteSynchronous::Normal);
        let writer = SqlitePoolOptions::new()
            .max_connections(1)
            .min_connections(1)
            // Keep the writer forever: it holds the WAL open for the readers.
            .idle_timeout(None)
            .max_lifetime(None)
            .acquire_timeout(Duration::from_secs(60))
            .connect_with(writer_options)
            .await?;
        MIGRATOR.run(&writer).await?;
        let reader = SqlitePoolOptions::new()
            .max_connections(options.read_connections.max(1))
            .acquire_timeout(Duration::from_secs(60))
            .connect_with(base.read_only(true))
            .await?;
        Ok(Store { writer, reader })
    }

    /// Close both pools (waits for connections in use to be returned).
    pub async fn close(&self) {
        self.reader.close().await;
        self.writer.close().await;
    }

    /// A cheap query on the read pool.
    pub async fn ping(&self) -> Result<()> {
        sqlx::query("SELECT 1").execute(&self.reader).await?;
        Ok(())
    }
}

/// Milliseconds since the Unix epoch.
pub fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}
