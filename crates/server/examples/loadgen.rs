//! Load generator for BENCHMARKS.md ("Job service"): submissions per second and the latency of
//! `POST /v1/jobs` and `GET /v1/jobs/{id}`, with the worker pool idle and busy.
//!
//! It starts the real service in this process on an ephemeral loopback port with a fresh SQLite
//! file in a temporary directory, and sends a bounded number of requests:
//!
//! ```text
//! cargo run --release -p floodsph-server --example loadgen -- [--requests N] [--concurrency C]
//! ```
//!
//! - idle: `--workers 0`, so submissions queue and nothing runs;
//! - busy: one worker running a 2D scenario of about 10 000 particles on a solver pool with all
//!   cores, while the same requests are sent (the submitted jobs queue behind it).

use floodsph_server::Settings;
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::{Duration, Instant};

struct Args {
    requests: usize,
    concurrency: usize,
}

fn args() -> Args {
    let mut a = Args {
        requests: 2000,
        concurrency: 16,
    };
    let argv: Vec<String> = std::env::args().skip(1).collect();
    for pair in argv.chunks(2) {
        let value = pair.get(1).and_then(|v| v.parse().ok());
        match (pair[0].as_str(), value) {
            ("--requests", Some(n)) => a.requests = n,
            ("--concurrency", Some(n)) => a.concurrency = n,
            _ => {
                eprintln!("usage: loadgen [--requests N] [--concurrency C]");
                std::process::exit(2);
            }
        }
    }
    a.requests = a.requests.clamp(1, 100_000);
    a.concurrency = a.concurrency.clamp(1, 256);
    a
}

/// A small job: a 1D dam break of 50 particles.
fn small_job(i: usize) -> String {
    json!({
        "version": 1, "name": format!("loadgen {i}"), "dimensions": 1, "duration_s": 1.0,
        "terrain": { "plane": { "extent": [0.0, 10.0], "z0": 0.0 } },
        "channel": { "width_m": 1.0 }, "manning": 0.01,
        "initial_water": [ { "box": [0.0, 5.0], "depth": 0.5 } ],
        "gauges": [ { "name": "P1", "x": 7.5 } ],
        "output": { "interval_s": 0.1 },
        "numerics": { "particle_spacing_m": 0.1 }
    })
    .to_string()
}

/// A job that keeps the solver pool busy for minutes: a 40 m x 20 m basin, water on half of it.
fn busy_job() -> String {
    let (ncols, nrows) = (40, 20);
    json!({
        "version": 1, "name": "loadgen: keep the pool busy", "dimensions": 2, "duration_s": 3600.0,
        "terrain": { "grid": { "x0": 0.0, "y0": 0.0, "cell_size": 1.0, "ncols": ncols,
                               "nrows": nrows, "z": vec![0.0; ncols * nrows] } },
        "manning": 0.03,
        "initial_water": [ { "box": [0.0, 0.0, 20.0, 20.0], "depth": 0.5 } ],
        "gauges": [ { "name": "G", "x": 30.0, "y": 10.0 } ],
        "output": { "interval_s": 10.0 },
        "numerics": { "particle_spacing_m": 0.2 }
    })
    .to_string()
}

struct Stats {
    label: String,
    n: usize,
    wall: Duration,
    latencies_ms: Vec<f64>,
}

impl Stats {
    fn pct(&self, p: f64) -> f64 {
        let mut v = self.latencies_ms.clone();
        v.sort_by(f64::total_cmp);
        let k = ((p / 100.0) * (v.len() as f64 - 1.0)).round() as usize;
        v[k.min(v.len() - 1)]
    }
    fn print(&self) {
        println!(
            "| {} | {} | {:.0} | {:.2} | {:.2} | {:.2} |",
            self.label,
            self.n,
            self.n as f64 / self.wall.as_secs_f64(),
            self.pct(50.0),
            self.pct(99.0),
            self.latencies_ms.iter().cloned().fold(0.0, f64::max),
        );
    }
}

/// Send `n` requests made by `make` with `concurrency` in flight; every answer must be `expect`.
async fn measure<F>(
    label: &str,
    n: usize,
    concurrency: usize,
    expect: u16,
    make: F,
) -> (Stats, Vec<Value>)
where
    F: Fn(usize) -> reqwest::RequestBuilder + Send + Sync + 'static,
{
    let make = Arc::new(make);
    let next = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let start = Instant::now();
    let mut tasks = tokio::task::JoinSet::new();
    for _ in 0..concurrency {
        let (make, next) = (make.clone(), next.clone());
        tasks.spawn(async move {
            let mut lat = vec![];
            let mut bodies = vec![];
            loop {
                let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                if i >= n {
                    return (lat, bodies);
                }
                let t0 = Instant::now();
                let r = make(i).send().await.expect("request");
                let status = r.status().as_u16();
                let body: Value = r.json().await.unwrap_or(Value::Null);
                lat.push(t0.elapsed().as_secs_f64() * 1e3);
                assert_eq!(status, expect, "{body}");
                bodies.push(body);
            }
        });
    }
    let mut latencies_ms = vec![];
    let mut bodies = vec![];
    while let Some(r) = tasks.join_next().await {
        let (l, b) = r.expect("a load task failed");
        latencies_ms.extend(l);
        bodies.extend(b);
    }
    let stats = Stats {
        label: label.to_string(),
        n,
        wall: start.elapsed(),
        latencies_ms,
    };
    (stats, bodies)
}

async fn phase(name: &str, busy: bool, a: &Args) {
    let dir = tempfile::tempdir().expect("temporary directory");
    let mut settings = Settings::new(dir.path().join("floodsph.db"));
    settings.addr = "127.0.0.1:0".parse().unwrap();
    settings.workers = usize::from(busy);
    settings.shutdown_grace = Duration::from_secs(10);
    let server = floodsph_server::start(settings).await.expect("server");
    let base = format!("http://{}", server.addr());
    let client = reqwest::Client::builder()
        .pool_max_idle_per_host(a.concurrency)
        .build()
        .unwrap();
    let mut busy_id = None;
    if busy {
        let r = client
            .post(format!("{base}/v1/jobs"))
            .body(busy_job())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status().as_u16(), 202);
        let id = r.json::<Value>().await.unwrap()["id"]
            .as_str()
            .unwrap()
            .to_string();
        // Wait until it runs and reports progress: the pool is saturated from then on.
        loop {
            let j: Value = client
                .get(format!("{base}/v1/jobs/{id}"))
                .send()
                .await
                .unwrap()
                .json()
                .await
                .unwrap();
            if j["status"] == "running" && !j["progress"].is_null() {
                break;
            }
            assert_ne!(j["status"], "failed", "{j}");
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        busy_id = Some(id);
    }
    let (c, b) = (client.clone(), base.clone());
    let (post, bodies) = measure(
        &format!("POST /v1/jobs, {name}"),
        a.requests,
        a.concurrency,
        202,
        move |i| c.post(format!("{b}/v1/jobs")).body(small_job(i)),
    )
    .await;
    let ids: Arc<Vec<String>> = Arc::new(
        bodies
            .iter()
            .map(|b| b["id"].as_str().unwrap().to_string())
            .collect(),
    );
    let (c, b) = (client.clone(), base.clone());
    let (get, _) = measure(
        &format!("GET /v1/jobs/{{id}}, {name}"),
        a.requests,
        a.concurrency,
        200,
        move |i| c.get(format!("{b}/v1/jobs/{}", ids[i % ids.len()])),
    )
    .await;
    post.print();
    get.print();
    if let Some(id) = busy_id {
        // Show that the pool was busy all along.
        let j: Value = client
            .get(format!("{base}/v1/jobs/{id}"))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        let metrics = client
            .get(format!("{base}/metrics"))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        let rate = metrics
            .lines()
            .find(|l| l.starts_with("floodsph_particle_steps_per_second "))
            .unwrap_or_default();
        eprintln!(
            "busy job after the measurement: {} at {:.1} s of {} s, {} particles; {rate}",
            j["status"], j["progress"]["simulated_s"], j["duration_s"], j["progress"]["particles"]
        );
    }
    server.shutdown().await.expect("shutdown");
}

#[tokio::main]
async fn main() {
    let a = args();
    println!(
        "{} requests per row, {} in flight, {} cores",
        a.requests,
        a.concurrency,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    println!("| requests | n | per s | p50 ms | p99 ms | max ms |\n|---|---|---|---|---|---|");
    phase("worker pool idle", false, &a).await;
    phase("worker pool busy", true, &a).await;
}
