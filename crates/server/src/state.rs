//! Shared state of the service: the store, settings, the event hub, metrics, running jobs.

use crate::metrics::Metrics;
use crate::settings::Settings;
use floodsph_store::Store;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use tokio::sync::{broadcast, watch, Notify};
use uuid::Uuid;

/// Flags a running solver checks at every progress report.
#[derive(Debug, Default)]
pub(crate) struct StopFlags {
    /// A client cancelled the job.
    pub cancel: AtomicBool,
    /// The server is shutting down: the job goes back to the queue.
    pub shutdown: AtomicBool,
    /// Another worker holds the job now: stop without writing.
    pub lease_lost: AtomicBool,
}

impl StopFlags {
    pub fn should_stop(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
            || self.shutdown.load(Ordering::Relaxed)
            || self.lease_lost.load(Ordering::Relaxed)
    }
}

#[derive(Clone)]
pub struct AppState {
    pub(crate) inner: Arc<Inner>,
}

pub(crate) struct Inner {
    pub store: Store,
    pub settings: Settings,
    /// "Job X has new events": SSE streams then read the log. Only a wake-up, never the data,
    /// so a lagging receiver loses nothing (it re-reads the log).
    pub events: broadcast::Sender<Uuid>,
    pub metrics: Metrics,
    pub running: Mutex<HashMap<Uuid, Arc<StopFlags>>>,
    /// A job was submitted: wake an idle worker.
    pub work_available: Notify,
    pub shutdown: watch::Receiver<bool>,
}

impl AppState {
    pub fn new(store: Store, settings: Settings, shutdown: watch::Receiver<bool>) -> AppState {
        AppState {
            inner: Arc::new(Inner {
                store,
                settings,
                events: broadcast::channel(4096).0,
                metrics: Metrics::default(),
                running: Mutex::new(HashMap::new()),
                work_available: Notify::new(),
                shutdown,
            }),
        }
    }

    pub fn store(&self) -> &Store {
        &self.inner.store
    }

    pub fn settings(&self) -> &Settings {
        &self.inner.settings
    }

    pub(crate) fn publish(&self, job: Uuid) {
        // No receiver is fine: nobody follows this job.
        let _ = self.inner.events.send(job);
    }

    pub(crate) fn running(&self) -> std::sync::MutexGuard<'_, HashMap<Uuid, Arc<StopFlags>>> {
        // A poisoned map is still a valid map (inserts and removes are single operations).
        self.inner.running.lock().unwrap_or_else(|e| e.into_inner())
    }
}
