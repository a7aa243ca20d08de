//! 100 concurrent submissions of small scenarios: all accepted (no 5xx, no "database is
//! locked"), all finish. Latency is measured by the load generator
//! (crates/server/examples/loadgen.rs), not asserted here.

mod server_support;

use server_support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hundred_concurrent_submissions_are_all_accepted_and_all_finish() {
    let srv = TestServer::start_with(|s| s.workers = 2).await;
    let srv = std::sync::Arc::new(srv);
    let mut tasks = tokio::task::JoinSet::new();
    for i in 0..100 {
        let srv = srv.clone();
        tasks.spawn(async move {
            let doc = dam_break_1d(&format!("load {i}"), 0.5, 0.1).to_string();
            let (status, body) = srv.post("/v1/jobs", doc).await;
            (status, body)
        });
    }
    let mut ids = vec![];
    while let Some(r) = tasks.join_next().await {
        let (status, body) = r.unwrap();
        assert_eq!(status, 202, "{body}");
        ids.push(body["id"].as_str().unwrap().to_string());
    }
    assert_eq!(ids.len(), 100);
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 100, "ids are unique");
    for id in &ids {
        let job = srv
            .wait_status(id, &["succeeded", "failed", "cancelled"])
            .await;
        assert_eq!(job["status"], "succeeded", "{job}");
        assert_eq!(job["attempts"], 1);
    }
    let (_, list) = srv.get("/v1/jobs?status=succeeded&limit=1000").await;
    assert_eq!(list["jobs"].as_array().unwrap().len(), 100);
    let srv = std::sync::Arc::into_inner(srv).expect("no other handle");
    srv.stop().await;
}
