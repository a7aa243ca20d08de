//! Shared by the tests/server_*.rs tests: the real server on an ephemeral port with a real SQLite
//! file in a temporary directory, an HTTP client, an SSE reader and tiny scenarios.
#![allow(dead_code)]

use floodsph_server::{Server, Settings};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long a test waits for something that should happen before it gives up (a hang guard,
/// not a timing assertion).
pub const PATIENCE: Duration = Duration::from_secs(120);

pub struct TestServer {
    pub server: Option<Server>,
    pub base: String,
    pub client: reqwest::Client,
    pub dir: tempfile::TempDir,
}

pub fn settings(dir: &tempfile::TempDir) -> Settings {
    let mut s = Settings::new(dir.path().join("floodsph.db"));
    s.addr = "127.0.0.1:0".parse().unwrap();
    // One solver thread per run: the suite shares 2 cores, and results do not depend on it.
    s.solver_threads = Some(1);
    s.test_hooks = true;
    s
}

impl TestServer {
    pub async fn start() -> TestServer {
        Self::start_with(|_| {}).await
    }

    pub async fn start_with(configure: impl FnOnce(&mut Settings)) -> TestServer {
        let dir = tempfile::tempdir().unwrap();
        let mut s = settings(&dir);
        configure(&mut s);
        Self::start_in(dir, s).await
    }

    pub async fn start_in(dir: tempfile::TempDir, settings: Settings) -> TestServer {
        let server = floodsph_server::start(settings)
            .await
            .expect("server starts");
        let base = format!("http://{}", server.addr());
        TestServer {
            server: Some(server),
            base,
            client: reqwest::Client::new(),
            dir,
        }
    }

    pub fn db_path(&self) -> PathBuf {
        self.dir.path().join("floodsph.db")
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    /// Graceful shutdown; returns the temporary directory (to start again on the same database).
    pub async fn stop(mut self) -> tempfile::TempDir {
        if let Some(s) = self.server.take() {
            s.shutdown().await.expect("clean shutdown");
        }
        self.dir
    }

    pub async fn post(&self, path: &str, body: impl Into<reqwest::Body>) -> (u16, Value) {
        let r = self
            .client
            .post(self.url(path))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .expect("request");
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    pub async fn get(&self, path: &str) -> (u16, Value) {
        let r = self
            .client
            .get(self.url(path))
            .send()
            .await
            .expect("request");
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    pub async fn get_text(&self, path: &str) -> (u16, String) {
        let r = self
            .client
            .get(self.url(path))
            .send()
            .await
            .expect("request");
        (r.status().as_u16(), r.text().await.unwrap())
    }

    /// Submit; asserts 202 and returns the job id.
    pub async fn submit(&self, scenario: &Value) -> String {
        let (status, body) = self.post("/v1/jobs", scenario.to_string()).await;
        assert_eq!(status, 202, "{body}");
        assert_eq!(body["status"], "queued");
        body["id"].as_str().unwrap().to_string()
    }

    pub async fn job(&self, id: &str) -> Value {
        let (status, body) = self.get(&format!("/v1/jobs/{id}")).await;
        assert_eq!(status, 200, "{body}");
        body
    }

    /// Poll until the job's status is one of `statuses`.
    pub async fn wait_status(&self, id: &str, statuses: &[&str]) -> Value {
        let start = Instant::now();
        loop {
            let job = self.job(id).await;
            if statuses.contains(&job["status"].as_str().unwrap()) {
                return job;
            }
            assert!(
                start.elapsed() < PATIENCE,
                "job {id} never reached {statuses:?}: {job}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Poll until the job has stored at least `n` output times of its first gauge.
    pub async fn wait_samples(&self, id: &str, n: usize) {
        let start = Instant::now();
        loop {
            let (_, g) = self.get(&format!("/v1/jobs/{id}/gauges")).await;
            let have = g["gauges"][0]["samples"].as_array().map_or(0, |a| a.len());
            if have >= n {
                return;
            }
            assert!(start.elapsed() < PATIENCE, "job {id} never got {n} samples");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    /// Read the job's SSE stream (from after `last_event_id`) until it ends, or until `max`
    /// events were read.
    pub async fn events(&self, id: &str, last_event_id: Option<i64>, max: usize) -> Vec<SseEvent> {
        let mut req = self.client.get(self.url(&format!("/v1/jobs/{id}/events")));
        if let Some(n) = last_event_id {
            req = req.header("last-event-id", n.to_string());
        }
        let mut resp = req.send().await.expect("events request");
        assert_eq!(resp.status().as_u16(), 200);
        assert!(resp.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/event-stream"));
        let mut buf = String::new();
        let mut out = vec![];
        let deadline = Instant::now() + PATIENCE;
        loop {
            while let Some(end) = buf.find("\n\n") {
                let block: String = buf.drain(..end + 2).collect();
                if let Some(ev) = SseEvent::parse(&block) {
                    out.push(ev);
                    if out.len() >= max {
                        return out;
                    }
                }
            }
            let chunk = tokio::time::timeout_at(deadline.into(), resp.chunk())
                .await
                .unwrap_or_else(|_| {
                    panic!("the event stream stalled after {out:?}, buffer {buf:?}")
                })
                .expect("reading events");
            match chunk {
                Some(bytes) => buf.push_str(std::str::from_utf8(&bytes).unwrap()),
                None => return out,
            }
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct SseEvent {
    pub id: i64,
    pub event: String,
    pub data: Value,
}

impl SseEvent {
    /// One event block; `None` for a comment-only block (keep-alive).
    fn parse(block: &str) -> Option<SseEvent> {
        let (mut id, mut event, mut data) = (None, None, String::new());
        for line in block.lines() {
            if let Some(v) = line.strip_prefix("id:") {
                id = Some(v.trim().parse().unwrap());
            } else if let Some(v) = line.strip_prefix("event:") {
                event = Some(v.trim().to_string());
            } else if let Some(v) = line.strip_prefix("data:") {
                data.push_str(v.strip_prefix(' ').unwrap_or(v));
            }
        }
        Some(SseEvent {
            id: id?,
            event: event.expect("an event name"),
            data: serde_json::from_str(&data).expect("JSON data"),
        })
    }
}

/// A 1D closed box, water on its left half (a dam break against the far wall), one point gauge.
/// About 50 particles: a run takes milliseconds of solver time.
pub fn dam_break_1d(name: &str, duration_s: f64, interval_s: f64) -> Value {
    json!({
        "version": 1,
        "name": name,
        "dimensions": 1,
        "duration_s": duration_s,
        "terrain": { "plane": { "extent": [0.0, 10.0], "z0": 0.0 } },
        "channel": { "width_m": 1.0 },
        "manning": 0.01,
        "initial_water": [ { "box": [0.0, 5.0], "depth": 0.5 } ],
        "gauges": [ { "name": "P1", "x": 2.5 }, { "name": "P2", "x": 7.5 } ],
        "output": { "interval_s": interval_s },
        "numerics": { "particle_spacing_m": 0.1 }
    })
}

/// A 2D closed box (4 m x 2 m on a 0.5 m grid) with a pool in one corner.
pub fn pool_2d(name: &str, duration_s: f64) -> Value {
    json!({
        "version": 1,
        "name": name,
        "dimensions": 2,
        "duration_s": duration_s,
        "terrain": { "grid": { "x0": 0.0, "y0": 0.0, "cell_size": 0.5, "ncols": 8, "nrows": 4,
                               "z": vec![0.0; 32] } },
        "manning": 0.02,
        "initial_water": [ { "box": [0.0, 0.0, 1.5, 2.0], "depth": 0.3 } ],
        "gauges": [ { "name": "G1", "x": 3.0, "y": 1.0 }, { "name": "G2", "x": 0.5, "y": 1.5 } ],
        "output": { "interval_s": duration_s / 10.0 },
        "numerics": { "particle_spacing_m": 0.1 }
    })
}
