//! The job service's HTTP contract against the real server (ephemeral port, SQLite file in a
//! temporary directory): the OpenAPI document, submissions and their errors, listing, cancel of
//! queued jobs, 404s, the body limit, health and metrics, a solver panic.

mod server_support;

use serde_json::{json, Value};
use server_support::*;
use std::collections::BTreeSet;

/// (path, method) pairs under `paths:` of api/openapi.yaml (paths at indent 2, methods at 4).
fn openapi_routes() -> BTreeSet<(String, String)> {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/api/openapi.yaml"))
        .expect("api/openapi.yaml");
    let mut out = BTreeSet::new();
    let mut in_paths = false;
    let mut path: Option<String> = None;
    for line in text.lines() {
        if !line.starts_with(' ') && !line.is_empty() {
            in_paths = line.trim_end() == "paths:";
            continue;
        }
        if !in_paths {
            continue;
        }
        if let Some(p) = line.strip_prefix("  /") {
            path = Some(format!("/{}", p.trim_end().trim_end_matches(':')));
        } else if let Some(m) = line.strip_prefix("    ") {
            let m = m.trim_end();
            for verb in ["get", "post", "put", "patch", "delete"] {
                if m == format!("{verb}:") || m.starts_with(&format!("{verb}: ")) {
                    let p = path.clone().expect("a method under a path");
                    out.insert((p, verb.to_uppercase()));
                }
            }
        }
    }
    out
}

#[tokio::test]
async fn openapi_document_matches_the_router() {
    let documented = openapi_routes();
    let routed: BTreeSet<(String, String)> = floodsph_server::route_table().into_iter().collect();
    assert!(documented.len() >= 11, "{documented:?}");
    assert_eq!(
        documented, routed,
        "api/openapi.yaml and the router disagree"
    );
    // And the router really answers each documented route (not "no such route", not 405).
    let srv = TestServer::start_with(|s| s.workers = 0).await;
    let id = srv.submit(&dam_break_1d("contract", 0.5, 0.1)).await;
    for (path, method) in &documented {
        let url = srv.url(&path.replace("{id}", &id));
        let req = match method.as_str() {
            "GET" => srv.client.get(&url),
            "POST" => srv.client.post(&url).body("{}"),
            other => panic!("unexpected method {other}"),
        };
        let resp = req.send().await.unwrap();
        let status = resp.status().as_u16();
        if path.ends_with("/events") {
            // The stream stays open (the job is queued); its status is what counts.
            assert_eq!(status, 200, "{method} {path}");
            continue;
        }
        let body = resp.text().await.unwrap();
        assert_ne!(status, 405, "{method} {path}");
        assert!(!body.contains("no such route"), "{method} {path}: {body}");
    }
    srv.stop().await;
}

#[tokio::test]
async fn submit_get_scenario_and_list_newest_first_with_cursor() {
    let srv = TestServer::start_with(|s| s.workers = 0).await;
    let scenario = dam_break_1d("listing", 0.5, 0.1);
    let text = scenario.to_string();
    let r = srv
        .client
        .post(srv.url("/v1/jobs"))
        .body(text.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 202);
    let location = r.headers()["location"].to_str().unwrap().to_string();
    let first: Value = r.json().await.unwrap();
    let id = first["id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/v1/jobs/{id}"));
    assert_eq!(first["status"], "queued");
    assert_eq!(first["attempts"], 0);
    assert_eq!(first["name"], "listing");
    assert_eq!(first["results_complete"], false);

    let job = srv.job(&id).await;
    assert_eq!(job["id"], id.as_str());
    assert_eq!(job["status"], "queued");
    let (status, stored) = srv.get_text(&format!("/v1/jobs/{id}/scenario")).await;
    assert_eq!(status, 200);
    assert_eq!(stored, text, "the scenario comes back as submitted");

    let mut ids = vec![id];
    for i in 0..4 {
        ids.push(
            srv.submit(&dam_break_1d(&format!("listing {i}"), 0.5, 0.1))
                .await,
        );
    }
    // Newest first, two per page, following the cursor.
    let mut seen = vec![];
    let mut cursor: Option<String> = None;
    loop {
        let q = match &cursor {
            Some(c) => format!("/v1/jobs?limit=2&status=queued&cursor={c}"),
            None => "/v1/jobs?limit=2&status=queued".to_string(),
        };
        let (status, page) = srv.get(&q).await;
        assert_eq!(status, 200, "{page}");
        let jobs = page["jobs"].as_array().unwrap();
        assert!(jobs.len() <= 2);
        seen.extend(jobs.iter().map(|j| j["id"].as_str().unwrap().to_string()));
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => break,
        }
    }
    ids.reverse();
    assert_eq!(seen, ids);
    let (_, none) = srv.get("/v1/jobs?status=succeeded").await;
    assert_eq!(none["jobs"], json!([]));
    let (status, err) = srv.get("/v1/jobs?status=sleeping").await;
    assert_eq!(status, 400);
    assert_eq!(err["error"], "bad_request");
    let (status, _) = srv.get("/v1/jobs?limit=0").await;
    assert_eq!(status, 400);
    srv.stop().await;
}

#[tokio::test]
async fn invalid_scenarios_get_422_with_the_json_path_and_malformed_json_400() {
    let srv = TestServer::start_with(|s| s.workers = 0).await;
    let base = dam_break_1d("bad", 1.0, 0.1);
    let with = |f: &dyn Fn(&mut Value)| {
        let mut v = base.clone();
        f(&mut v);
        v
    };
    // (class, document, expected path)
    let cases: Vec<(&str, Value, &str)> = vec![
        (
            "wrong type",
            with(&|v| v["duration_s"] = json!("long")),
            "duration_s",
        ),
        (
            "negative duration",
            with(&|v| v["duration_s"] = json!(-1.0)),
            "duration_s",
        ),
        (
            "unknown field",
            with(&|v| v["colour"] = json!("blue")),
            "colour",
        ),
        (
            "nested wrong type",
            with(&|v| v["initial_water"][0]["depth"] = json!("deep")),
            "initial_water[0].depth",
        ),
        (
            "non-increasing series",
            with(&|v| {
                v["boundaries"] = json!([{ "type": "inflow", "x": 0.0,
                    "discharge": [[0.0, 1.0], [5.0, 2.0], [4.0, 1.0]] }])
            }),
            "boundaries[0].discharge[2]",
        ),
        (
            "gauge outside the domain",
            with(&|v| v["gauges"][1]["x"] = json!(50.0)),
            "gauges[1]",
        ),
        (
            "file terrain refused by the server",
            with(&|v| v["terrain"] = json!({ "ascii_grid_file": "dem.asc" })),
            "terrain",
        ),
        (
            "grid length",
            {
                let mut v = pool_2d("bad grid", 1.0);
                v["terrain"]["grid"]["z"] = json!([0.0, 0.0, 0.0]);
                v
            },
            "terrain.grid.z",
        ),
    ];
    for (class, doc, path) in cases {
        let (status, body) = srv.post("/v1/jobs", doc.to_string()).await;
        assert_eq!(status, 422, "{class}: {body}");
        assert_eq!(body["error"], "invalid_scenario", "{class}: {body}");
        let got = body["path"].as_str().unwrap_or_default();
        assert!(
            got == path
                || got.starts_with(&format!("{path}."))
                || got.starts_with(&format!("{path}[")),
            "{class}: path {got:?}, expected {path:?}: {body}"
        );
        assert!(!body["message"].as_str().unwrap().is_empty());
    }
    for malformed in ["{\"version\": 1,", "not json", ""] {
        let (status, body) = srv.post("/v1/jobs", malformed).await;
        assert_eq!(status, 400, "{malformed:?}: {body}");
        assert_eq!(body["error"], "malformed_json");
    }
    // Nothing was stored.
    let (_, list) = srv.get("/v1/jobs").await;
    assert_eq!(list["jobs"], json!([]));
    srv.stop().await;
}

#[tokio::test]
async fn body_over_the_limit_is_413() {
    let srv = TestServer::start_with(|s| {
        s.workers = 0;
        s.body_limit_bytes = 256 << 10;
    })
    .await;
    // A valid document padded past the limit with whitespace.
    let mut big = dam_break_1d("big", 1.0, 0.1).to_string();
    big.push_str(&" ".repeat(300 << 10));
    let (status, body) = srv.post("/v1/jobs", big).await;
    assert_eq!(status, 413, "{body}");
    assert_eq!(body["error"], "body_too_large");
    // Under the limit it is accepted.
    let mut fits = dam_break_1d("fits", 1.0, 0.1).to_string();
    fits.push_str(&" ".repeat(100 << 10));
    let (status, _) = srv.post("/v1/jobs", fits).await;
    assert_eq!(status, 202);
    srv.stop().await;
}

#[tokio::test]
async fn the_default_body_limit_takes_a_real_dem() {
    let srv = TestServer::start_with(|s| s.workers = 0).await;
    assert!(
        srv.server
            .as_ref()
            .unwrap()
            .state()
            .settings()
            .body_limit_bytes
            >= 64 << 20
    );
    // A 1000 x 1000 DEM as ESRI ASCII text (about 8 MB).
    let mut asc = String::from("ncols 1000\nnrows 1000\nxllcorner 0\nyllcorner 0\ncellsize 1\n");
    for _ in 0..1000 {
        asc.push_str(&"1.2345 ".repeat(1000));
        asc.push('\n');
    }
    let doc = json!({
        "version": 1, "dimensions": 2, "duration_s": 1.0,
        "terrain": { "ascii_grid": asc }, "manning": 0.03,
        "initial_water": [ { "box": [10.0, 10.0, 20.0, 20.0], "depth": 0.1 } ]
    });
    let (status, body) = srv.post("/v1/jobs", doc.to_string()).await;
    assert_eq!(status, 202, "{body}");
    srv.stop().await;
}

#[tokio::test]
async fn unknown_jobs_are_404() {
    let srv = TestServer::start_with(|s| s.workers = 0).await;
    let unknown = uuid::Uuid::new_v4();
    for path in [
        format!("/v1/jobs/{unknown}"),
        format!("/v1/jobs/{unknown}/scenario"),
        format!("/v1/jobs/{unknown}/gauges"),
        format!("/v1/jobs/{unknown}/extent"),
        format!("/v1/jobs/{unknown}/max-depth"),
        format!("/v1/jobs/{unknown}/arrival-time"),
        format!("/v1/jobs/{unknown}/max-velocity"),
        format!("/v1/jobs/{unknown}/events"),
        "/v1/jobs/not-a-uuid".to_string(),
    ] {
        let (status, body) = srv.get(&path).await;
        assert_eq!(status, 404, "{path}: {body}");
        assert_eq!(body["error"], "not_found", "{path}");
    }
    let (status, body) = srv.post(&format!("/v1/jobs/{unknown}/cancel"), "").await;
    assert_eq!(status, 404, "{body}");
    let (status, body) = srv.get("/v2/nothing").await;
    assert_eq!(status, 404);
    assert_eq!(body["error"], "not_found");
    srv.stop().await;
}

#[tokio::test]
async fn a_queued_job_is_cancelled_at_once_and_a_finished_one_gives_409() {
    // No workers: the job stays queued.
    let srv = TestServer::start_with(|s| s.workers = 0).await;
    let id = srv.submit(&dam_break_1d("to cancel", 1.0, 0.1)).await;
    let (status, body) = srv.post(&format!("/v1/jobs/{id}/cancel"), "").await;
    assert_eq!(status, 200, "{body}");
    assert_eq!(body["status"], "cancelled");
    assert_eq!(srv.job(&id).await["status"], "cancelled");
    let (status, body) = srv.post(&format!("/v1/jobs/{id}/cancel"), "").await;
    assert_eq!(status, 409, "{body}");
    assert_eq!(body["error"], "job_finished");
    // Its event stream ends with `done`.
    let events = srv.events(&id, None, usize::MAX).await;
    let kinds: Vec<&str> = events.iter().map(|e| e.event.as_str()).collect();
    assert_eq!(kinds, ["status", "status", "done"]);
    assert_eq!(events[2].data["status"], "cancelled");
    // No results for a cancelled job.
    let (status, body) = srv.get(&format!("/v1/jobs/{id}/extent")).await;
    assert_eq!(status, 409, "{body}");
    assert_eq!(body["error"], "not_ready");
    srv.stop().await;
}

#[tokio::test]
async fn healthz_and_metrics() {
    let srv = TestServer::start_with(|s| s.workers = 0).await;
    let (status, body) = srv.get("/healthz").await;
    assert_eq!(status, 200);
    assert_eq!(body["status"], "ok");
    srv.submit(&dam_break_1d("metrics", 1.0, 0.1)).await;
    let r = srv.client.get(srv.url("/metrics")).send().await.unwrap();
    assert_eq!(r.status().as_u16(), 200);
    assert!(r.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/plain"));
    let text = r.text().await.unwrap();
    for needle in [
        "floodsph_jobs{status=\"queued\"} 1",
        "floodsph_jobs{status=\"running\"} 0",
        "floodsph_queue_depth 1",
        "# TYPE floodsph_particle_steps_per_second gauge",
        "floodsph_http_requests_total{method=\"POST\",route=\"/v1/jobs\",status=\"202\"} 1",
        "floodsph_http_requests_total{method=\"GET\",route=\"/healthz\",status=\"200\"} 1",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    // Every response carries a request id.
    let r = srv.client.get(srv.url("/healthz")).send().await.unwrap();
    assert!(!r.headers()["x-request-id"].is_empty());
    srv.stop().await;
}

#[tokio::test]
async fn a_solver_panic_fails_that_job_and_the_server_goes_on() {
    let srv = TestServer::start().await;
    let id = srv
        .submit(&dam_break_1d(floodsph_server::TEST_PANIC_NAME, 0.5, 0.1))
        .await;
    let job = srv
        .wait_status(&id, &["failed", "succeeded", "cancelled"])
        .await;
    assert_eq!(job["status"], "failed", "{job}");
    assert!(job["error"].as_str().unwrap().contains("panicked"), "{job}");
    assert_eq!(job["results_complete"], false);
    // The server still works: the next job runs to the end.
    let next = srv.submit(&dam_break_1d("after the panic", 0.5, 0.1)).await;
    let job = srv
        .wait_status(&next, &["failed", "succeeded", "cancelled"])
        .await;
    assert_eq!(job["status"], "succeeded", "{job}");
    let (status, _) = srv.get("/healthz").await;
    assert_eq!(status, 200);
    srv.stop().await;
}
