//! Prometheus text exposition (`GET /metrics`), written by hand: a few counters and gauges.

use floodsph_store::Store;
use std::collections::{BTreeMap, HashMap};
use std::fmt::Write;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use uuid::Uuid;

#[derive(Default)]
pub(crate) struct Metrics {
    /// (method, route template, status) -> count.
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
    particle_steps: AtomicU64,
    /// Current rate of each running job of this process.
    rates: Mutex<HashMap<Uuid, f64>>,
}

impl Metrics {
    pub fn count_request(&self, method: &str, route: &str, status: u16) {
        let mut m = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        *m.entry((method.to_string(), route.to_string(), status))
            .or_default() += 1;
    }

    pub fn add_particle_steps(&self, n: u64) {
        self.particle_steps.fetch_add(n, Ordering::Relaxed);
    }

    pub fn set_rate(&self, job: Uuid, particle_steps_per_s: Option<f64>) {
        let mut m = self.rates.lock().unwrap_or_else(|e| e.into_inner());
        match particle_steps_per_s {
            Some(r) => m.insert(job, r),
            None => m.remove(&job),
        };
    }

    pub async fn render(&self, store: &Store) -> Result<String, floodsph_store::StoreError> {
        let counts = store.count_by_status().await?;
        let mut out = String::new();
        out.push_str(
            "# HELP floodsph_jobs Jobs in the database by status.\n# TYPE floodsph_jobs gauge\n",
        );
        for (status, n) in &counts {
            let _ = writeln!(out, "floodsph_jobs{{status=\"{}\"}} {n}", status.as_str());
        }
        let queued = counts
            .iter()
            .find(|(s, _)| *s == floodsph_store::JobStatus::Queued)
            .map_or(0, |c| c.1);
        let _ = write!(
            out,
            "# HELP floodsph_queue_depth Jobs waiting for a worker.\n# TYPE floodsph_queue_depth gauge\nfloodsph_queue_depth {queued}\n"
        );
        let (running, rate) = {
            let m = self.rates.lock().unwrap_or_else(|e| e.into_inner());
            (m.len(), m.values().fold(0.0, |a, b| a + b))
        };
        let _ = write!(
            out,
            "# HELP floodsph_running_jobs Jobs running in this process.\n# TYPE floodsph_running_jobs gauge\nfloodsph_running_jobs {running}\n\
             # HELP floodsph_particle_steps_per_second Solver throughput of the running jobs.\n# TYPE floodsph_particle_steps_per_second gauge\nfloodsph_particle_steps_per_second {rate}\n\
             # HELP floodsph_particle_steps_total Particle-steps computed by this process.\n# TYPE floodsph_particle_steps_total counter\nfloodsph_particle_steps_total {}\n",
            self.particle_steps.load(Ordering::Relaxed)
        );
        out.push_str("# HELP floodsph_http_requests_total HTTP requests by route and status.\n# TYPE floodsph_http_requests_total counter\n");
        let m = self.requests.lock().unwrap_or_else(|e| e.into_inner());
        for ((method, route, status), n) in m.iter() {
            let _ = writeln!(
                out,
                "floodsph_http_requests_total{{method=\"{method}\",route=\"{route}\",status=\"{status}\"}} {n}"
            );
        }
        Ok(out)
    }
}
