//! Crash recovery: the real `floodsph serve` process is killed hard (SIGKILL) while a job runs,
//! then started again on the same database. The job runs again (attempts = 2) and its gauge
//! series is whole: every output time exactly once, identical to `floodsph run`.

mod server_support;

use server_support::*;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

struct Serve(Child);

impl Drop for Serve {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn_serve(db: &std::path::Path, port: u16) -> Serve {
    let child = Command::new(env!("CARGO_BIN_EXE_floodsph"))
        .args([
            "serve",
            "--workers",
            "1",
            "--solver-threads",
            "1",
            "--lease-s",
            "5",
        ])
        .arg("--addr")
        .arg(format!("127.0.0.1:{port}"))
        .arg("--database")
        .arg(db)
        .env("FLOODSPH_TEST_HOOKS", "true")
        .env("RUST_LOG", "warn")
        .stdin(Stdio::null())
        .spawn()
        .expect("floodsph serve starts");
    Serve(child)
}

async fn wait_healthy(client: &reqwest::Client, base: &str) {
    let start = Instant::now();
    loop {
        if let Ok(r) = client.get(format!("{base}/healthz")).send().await {
            if r.status().is_success() {
                return;
            }
        }
        assert!(
            start.elapsed() < PATIENCE,
            "the server never became healthy"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test]
async fn sigkill_mid_job_then_restart_completes_it_with_attempts_2_and_a_whole_series() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("floodsph.db");
    let port = free_port();
    let base = format!("http://127.0.0.1:{port}");
    // The handle for the HTTP helpers; the server itself is the child process.
    let client = TestServer {
        server: None,
        base: base.clone(),
        client: reqwest::Client::new(),
        dir: tempfile::tempdir().unwrap(),
    };

    let mut serve = spawn_serve(&db, port);
    wait_healthy(&client.client, &base).await;
    // 41 output times, slowed to 50 ms each by the test hook: about 2 s of wall time.
    let name = format!("{}50", floodsph_server::TEST_SLOW_PREFIX);
    let scenario = dam_break_1d(&name, 2.0, 0.05);
    let id = client.submit(&scenario).await;
    client.wait_samples(&id, 5).await;
    let job = client.job(&id).await;
    assert_eq!(job["status"], "running", "{job}");
    assert_eq!(job["attempts"], 1);

    serve.0.kill().expect("SIGKILL");
    serve.0.wait().unwrap();
    drop(serve);

    let _serve = spawn_serve(&db, port);
    wait_healthy(&client.client, &base).await;
    let job = client
        .wait_status(&id, &["succeeded", "failed", "cancelled"])
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    assert_eq!(job["attempts"], 2, "{job}");

    let (_, gauges) = client.get(&format!("/v1/jobs/{id}/gauges")).await;
    assert_eq!(gauges["complete"], true);
    for series in gauges["gauges"].as_array().unwrap() {
        let times: Vec<f64> = series["samples"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["t"].as_f64().unwrap())
            .collect();
        assert_eq!(times.len(), 41, "{times:?}");
        assert_eq!(times[0], 0.0);
        assert_eq!(*times.last().unwrap(), 2.0);
        assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    }
    // Identical to the command line's run of the same scenario.
    let file = dir.path().join("scenario.json");
    std::fs::write(&file, scenario.to_string()).unwrap();
    let out = dir.path().join("out");
    let ok = Command::new(env!("CARGO_BIN_EXE_floodsph"))
        .args(["run", "--quiet", "--threads", "1", "--out"])
        .arg(&out)
        .arg(&file)
        .status()
        .unwrap();
    assert!(ok.success());
    let (_, csv) = client
        .get_text(&format!("/v1/jobs/{id}/gauges?format=csv"))
        .await;
    assert_eq!(
        csv,
        std::fs::read_to_string(out.join("gauges.csv")).unwrap()
    );

    // The event log tells the story: queued, running 1, (killed), queued again, running 2, done.
    let events = client.events(&id, None, usize::MAX).await;
    let statuses: Vec<String> = events
        .iter()
        .filter(|e| e.event == "status")
        .map(|e| {
            format!(
                "{}{}",
                e.data["status"].as_str().unwrap(),
                e.data["attempt"]
            )
        })
        .collect();
    assert_eq!(
        statuses,
        [
            "queued0",
            "running1",
            "queuednull",
            "running2",
            "succeedednull"
        ],
        "{events:?}"
    );
    assert_eq!(events.last().unwrap().event, "done");
}

#[tokio::test]
async fn sigterm_gives_the_running_job_back_and_the_next_start_completes_it() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("floodsph.db");
    let port = free_port();
    let base = format!("http://127.0.0.1:{port}");
    let client = TestServer {
        server: None,
        base: base.clone(),
        client: reqwest::Client::new(),
        dir: tempfile::tempdir().unwrap(),
    };
    let mut serve = spawn_serve(&db, port);
    wait_healthy(&client.client, &base).await;
    let name = format!("{}50", floodsph_server::TEST_SLOW_PREFIX);
    let id = client.submit(&dam_break_1d(&name, 2.0, 0.05)).await;
    client.wait_samples(&id, 3).await;

    let pid = serve.0.id().to_string();
    let sent = Command::new("kill").args(["-TERM", &pid]).status().unwrap();
    assert!(sent.success());
    let exit = serve.0.wait().unwrap();
    assert!(
        exit.success(),
        "floodsph serve exits cleanly on SIGTERM: {exit:?}"
    );
    drop(serve);

    let _serve = spawn_serve(&db, port);
    wait_healthy(&client.client, &base).await;
    let job = client
        .wait_status(&id, &["succeeded", "failed", "cancelled"])
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    // Given back, not lost: the stopped run is not counted.
    assert_eq!(job["attempts"], 1, "{job}");
    let events = client.events(&id, None, usize::MAX).await;
    assert!(
        events.iter().any(|e| e.event == "status"
            && e.data["reason"]
                .as_str()
                .is_some_and(|r| r.contains("shut down"))),
        "{events:?}"
    );
}
