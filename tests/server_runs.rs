//! Real runs through the job service: submit → SSE to `done` → results identical to
//! `floodsph run`; Last-Event-ID resume; cancel a running job; graceful shutdown gives a running
//! job back to the queue.

mod server_support;

use serde_json::{json, Value};
use server_support::*;
use std::process::Command;

/// `floodsph run` on the same scenario; returns the output folder.
fn cli_run(scenario: &Value, dir: &std::path::Path) -> std::path::PathBuf {
    let file = dir.join("scenario.json");
    std::fs::write(&file, scenario.to_string()).unwrap();
    let out = dir.join("out");
    let status = Command::new(env!("CARGO_BIN_EXE_floodsph"))
        .args(["run", "--quiet", "--threads", "1", "--out"])
        .arg(&out)
        .arg(&file)
        .status()
        .unwrap();
    assert!(status.success(), "floodsph run failed");
    out
}

async fn submit_stream_and_compare(scenario: Value) {
    let srv = TestServer::start().await;
    let id = srv.submit(&scenario).await;
    let events = srv.events(&id, None, usize::MAX).await;
    // Ids increase by one; the stream ends with `done`.
    for (k, e) in events.iter().enumerate() {
        assert_eq!(e.id, k as i64 + 1, "{events:?}");
    }
    let last = events.last().expect("events");
    assert_eq!(last.event, "done");
    assert_eq!(last.data["status"], "succeeded", "{}", last.data);
    assert_eq!(last.data["summary"]["status"], "completed");
    let kinds: Vec<&str> = events.iter().map(|e| e.event.as_str()).collect();
    assert_eq!(&kinds[..2], ["status", "status"]);
    assert!(kinds.contains(&"gauge"), "{kinds:?}");

    // The gauge events carry every sample once, in order.
    let n_gauges = scenario["gauges"].as_array().unwrap().len();
    let mut streamed: Vec<Vec<Value>> = vec![vec![]; n_gauges];
    for e in events.iter().filter(|e| e.event == "gauge") {
        for (g, series) in e.data["gauges"].as_array().unwrap().iter().enumerate() {
            streamed[g].extend(series["samples"].as_array().unwrap().iter().cloned());
        }
    }

    let job = srv.job(&id).await;
    assert_eq!(job["status"], "succeeded");
    assert_eq!(job["attempts"], 1);
    assert_eq!(job["results_complete"], true);
    assert_eq!(job["summary"], last.data["summary"]);

    let (status, gauges) = srv.get(&format!("/v1/jobs/{id}/gauges")).await;
    assert_eq!(status, 200);
    assert_eq!(gauges["complete"], true);
    let series = gauges["gauges"].as_array().unwrap();
    assert_eq!(series.len(), n_gauges);
    for (g, s) in series.iter().enumerate() {
        assert_eq!(s["name"], scenario["gauges"][g]["name"]);
        assert_eq!(s["samples"].as_array().unwrap(), &streamed[g], "gauge {g}");
    }
    // ?since=T: only what came after T.
    let samples = series[0]["samples"].as_array().unwrap();
    let mid = samples[samples.len() / 2]["t"].as_f64().unwrap();
    let (_, after) = srv.get(&format!("/v1/jobs/{id}/gauges?since={mid}")).await;
    let later: Vec<&Value> = samples
        .iter()
        .filter(|s| s["t"].as_f64().unwrap() > mid)
        .collect();
    assert_eq!(
        after["gauges"][0]["samples"]
            .as_array()
            .unwrap()
            .iter()
            .collect::<Vec<_>>(),
        later
    );

    // Byte-identical to the command line's files.
    let dir = tempfile::tempdir().unwrap();
    let out = cli_run(&scenario, dir.path());
    let r = srv
        .client
        .get(srv.url(&format!("/v1/jobs/{id}/gauges?format=csv")))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/csv"));
    assert_eq!(r.headers()["floodsph-results-complete"], "true");
    let csv = r.text().await.unwrap();
    assert_eq!(
        csv,
        std::fs::read_to_string(out.join("gauges.csv")).unwrap()
    );
    let (status, extent) = srv.get_text(&format!("/v1/jobs/{id}/extent")).await;
    assert_eq!(status, 200);
    assert_eq!(
        extent,
        std::fs::read_to_string(out.join("extent.geojson")).unwrap()
    );
    for (route, file) in [
        ("max-depth", "max_depth.asc"),
        ("arrival-time", "arrival_time.asc"),
        ("max-velocity", "max_velocity.asc"),
    ] {
        let (status, asc) = srv.get_text(&format!("/v1/jobs/{id}/{route}")).await;
        assert_eq!(status, 200, "{route}");
        assert_eq!(
            asc,
            std::fs::read_to_string(out.join(file)).unwrap(),
            "{route}"
        );
    }
    let links = &srv.job(&id).await["links"];
    assert_eq!(
        links["arrival_time"],
        format!("/v1/jobs/{id}/arrival-time"),
        "{links}"
    );
    // A finished job cannot be cancelled.
    let (status, _) = srv.post(&format!("/v1/jobs/{id}/cancel"), "").await;
    assert_eq!(status, 409);
    srv.stop().await;
}

#[tokio::test]
async fn submit_follow_events_to_done_and_fetch_results_identical_to_the_cli_1d() {
    submit_stream_and_compare(dam_break_1d("dam break 1d", 2.0, 0.1)).await;
}

#[tokio::test]
async fn submit_follow_events_to_done_and_fetch_results_identical_to_the_cli_2d_line_gauge() {
    let mut scenario = pool_2d("pool 2d", 1.0);
    scenario["gauges"]
        .as_array_mut()
        .unwrap()
        .push(json!({ "name": "XS", "segment": [[2.0, 2.0], [2.0, 0.0]] }));
    submit_stream_and_compare(scenario).await;
}

#[tokio::test]
async fn submit_follow_events_to_done_and_fetch_results_identical_to_the_cli_open_boundaries() {
    // Water drains through a free edge while an inflow feeds the other side.
    let mut scenario = pool_2d("pool 2d with open boundaries", 1.0);
    scenario["boundaries"] = json!([
        { "type": "free", "segment": [[4.0, 0.0], [4.0, 2.0]] },
        { "type": "inflow", "segment": [[0.0, 0.0], [0.0, 2.0]], "discharge": [[0, 0.0], [0.5, 0.2]] }
    ]);
    submit_stream_and_compare(scenario).await;
}

#[tokio::test]
async fn submit_follow_events_to_done_and_fetch_results_identical_to_the_cli_2d() {
    submit_stream_and_compare(pool_2d("pool 2d", 1.0)).await;
}

#[tokio::test]
async fn last_event_id_resume_loses_and_repeats_nothing() {
    let srv = TestServer::start().await;
    // Slowed down (test hook) so that the resume happens while the job runs.
    let name = format!("{}30", floodsph_server::TEST_SLOW_PREFIX);
    let id = srv.submit(&dam_break_1d(&name, 2.0, 0.05)).await;
    // Read the beginning, drop the connection, resume from the last id seen, repeatedly.
    let mut resumed = vec![];
    let mut last: Option<i64> = None;
    loop {
        let part = srv.events(&id, last, 3).await;
        assert!(!part.is_empty());
        last = Some(part.last().unwrap().id);
        let done = part.iter().any(|e| e.event == "done");
        resumed.extend(part);
        if done {
            break;
        }
    }
    // The whole log, read again in one go, is exactly what the resumed reads got.
    let whole = srv.events(&id, None, usize::MAX).await;
    assert_eq!(resumed, whole);
    assert!(
        whole.iter().filter(|e| e.event == "gauge").count() >= 2,
        "{whole:?}"
    );
    assert_eq!(whole.last().unwrap().event, "done");
    // Resuming after the middle gives exactly the suffix; after `done`, nothing.
    let mid = whole[whole.len() / 2].id;
    let tail = srv.events(&id, Some(mid), usize::MAX).await;
    assert_eq!(tail, whole[whole.len() / 2 + 1..]);
    let after_done = srv
        .events(&id, Some(whole.last().unwrap().id), usize::MAX)
        .await;
    assert!(after_done.is_empty());
    let (status, _) = srv
        .client
        .get(srv.url(&format!("/v1/jobs/{id}/events")))
        .header("last-event-id", "yesterday")
        .send()
        .await
        .map(|r| (r.status().as_u16(), ()))
        .unwrap();
    assert_eq!(status, 400);
    srv.stop().await;
}

#[tokio::test]
async fn a_running_job_is_cancelled() {
    let srv = TestServer::start().await;
    let name = format!("{}100", floodsph_server::TEST_SLOW_PREFIX);
    // 200 output times at 100 ms each: it runs until cancelled.
    let id = srv.submit(&dam_break_1d(&name, 20.0, 0.1)).await;
    srv.wait_samples(&id, 2).await;
    assert_eq!(srv.job(&id).await["status"], "running");
    let (status, body) = srv.post(&format!("/v1/jobs/{id}/cancel"), "").await;
    assert_eq!(status, 202, "{body}");
    assert_eq!(body["cancel_requested"], true);
    let job = srv
        .wait_status(&id, &["cancelled", "succeeded", "failed"])
        .await;
    assert_eq!(job["status"], "cancelled", "{job}");
    assert_eq!(job["results_complete"], false);
    let (status, _) = srv.post(&format!("/v1/jobs/{id}/cancel"), "").await;
    assert_eq!(status, 409);
    let events = srv.events(&id, None, usize::MAX).await;
    assert_eq!(events.last().unwrap().event, "done");
    assert_eq!(events.last().unwrap().data["status"], "cancelled");
    // Partial results are served, marked incomplete.
    let (_, gauges) = srv.get(&format!("/v1/jobs/{id}/gauges")).await;
    assert_eq!(gauges["complete"], false);
    srv.stop().await;
}

/// A job is cancelled while its water settles (`numerics.initial_settling_s`, before t = 0):
/// settling for 1e6 s would take hours, and the cancel ends it at once.
#[tokio::test]
async fn a_job_is_cancelled_while_its_water_settles() {
    let srv = TestServer::start().await;
    let mut scenario = dam_break_1d("settling", 1.0, 0.1);
    scenario["numerics"]["initial_settling_s"] = json!(1e6);
    let id = srv.submit(&scenario).await;
    srv.wait_status(&id, &["running"]).await;
    let (status, body) = srv.post(&format!("/v1/jobs/{id}/cancel"), "").await;
    assert_eq!(status, 202, "{body}");
    let job = srv
        .wait_status(&id, &["cancelled", "succeeded", "failed"])
        .await;
    assert_eq!(job["status"], "cancelled", "{job}");
    assert_eq!(job["results_complete"], false);
    srv.stop().await;
}

#[tokio::test]
async fn graceful_shutdown_gives_a_running_job_back_and_it_completes_after_restart() {
    let srv = TestServer::start().await;
    let name = format!("{}50", floodsph_server::TEST_SLOW_PREFIX);
    let scenario = dam_break_1d(&name, 2.0, 0.1);
    let id = srv.submit(&scenario).await;
    srv.wait_samples(&id, 3).await;
    let settings = settings(&srv.dir);
    let dir = srv.stop().await;
    let srv = TestServer::start_in(dir, settings).await;
    let job = srv
        .wait_status(&id, &["succeeded", "failed", "cancelled"])
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    // Given back, not lost: the stopped run does not count as an attempt.
    assert_eq!(job["attempts"], 1, "{job}");
    let (_, gauges) = srv.get(&format!("/v1/jobs/{id}/gauges")).await;
    let times: Vec<f64> = gauges["gauges"][0]["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["t"].as_f64().unwrap())
        .collect();
    assert_eq!(times.len(), 21, "{times:?}");
    assert!(times.windows(2).all(|w| w[0] < w[1]), "{times:?}");
    srv.stop().await;
}
