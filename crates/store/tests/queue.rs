//! The queue on a real SQLite file: claims, fencing, recovery, results replaced on retry.

use floodsph_results::{GaugeKind, GaugeSample};
use floodsph_store::*;
use std::time::Duration;

fn sample(t: f64) -> GaugeSample {
    GaugeSample {
        t,
        depth: Some(0.5),
        level: Some(0.5),
        vx: None,
        vy: None,
        discharge: Some(-0.0),
    }
}

fn new_job(max_attempts: u32) -> NewJob {
    NewJob {
        name: Some("q".into()),
        scenario: "{}".into(),
        gauges: vec![GaugeMeta {
            name: "P".into(),
            kind: GaugeKind::Point,
        }],
        duration_s: 1.0,
        max_attempts,
    }
}

fn batch(from: u32, to: u32) -> Batch {
    Batch {
        samples: (from..to)
            .map(|k| SampleRow {
                output_idx: k,
                gauge_idx: 0,
                sample: sample(k as f64 * 0.1),
            })
            .collect(),
        ..Default::default()
    }
}

#[tokio::test]
async fn a_taken_over_lease_writes_nothing_and_the_retry_starts_clean() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("q.db"), &StoreOptions::default())
        .await
        .unwrap();
    let job = store.insert_job(&new_job(3)).await.unwrap();
    assert_eq!(job.status, JobStatus::Queued);
    let first = store
        .claim("a", Duration::from_secs(30))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(first.attempt, 1);
    assert!(store
        .claim("b", Duration::from_secs(30))
        .await
        .unwrap()
        .is_none());
    store
        .record_batch(&first.lease, &batch(0, 5))
        .await
        .unwrap();

    // The server "died": recovery puts the job back, a new claim takes it.
    let (recovered, _) = store.recover(true).await.unwrap();
    assert_eq!(recovered.requeued, vec![job.id]);
    let second = store
        .claim("b", Duration::from_secs(30))
        .await
        .unwrap()
        .unwrap();
    assert_eq!(second.attempt, 2);
    assert!(second.lease.token > first.lease.token);
    // The earlier attempt's samples are gone; the old worker is fenced off.
    let g = store.gauges(job.id, None).await.unwrap().unwrap();
    assert!(g[0].samples.is_empty());
    assert!(matches!(
        store.record_batch(&first.lease, &batch(5, 6)).await,
        Err(StoreError::LeaseLost(_))
    ));
    assert!(matches!(
        store.heartbeat(&first.lease).await,
        Err(StoreError::LeaseLost(_))
    ));

    store
        .record_batch(&second.lease, &batch(0, 3))
        .await
        .unwrap();
    store
        .record_batch(&second.lease, &batch(3, 10))
        .await
        .unwrap();
    let g = store.gauges(job.id, None).await.unwrap().unwrap();
    let times: Vec<f64> = g[0].samples.iter().map(|s| s.t).collect();
    assert_eq!(times.len(), 10);
    // REAL round-trips exactly (SQLite keeps whole numbers as integers, so -0 reads back as 0,
    // which compares equal and writes the same CSV).
    assert_eq!(g[0].samples[0], sample(0.0));
    assert_eq!(g[0].samples[1].t, 0.1);
    let since = store.gauges(job.id, Some(0.45)).await.unwrap().unwrap();
    assert_eq!(since[0].samples.len(), 5);
    // A duplicate output time is refused, not stored twice.
    assert!(store
        .record_batch(&second.lease, &batch(9, 10))
        .await
        .is_err());

    store
        .finish(&second.lease, &Outcome::Failed { error: "x".into() }, None)
        .await
        .unwrap();
    let done = store.job(job.id).await.unwrap().unwrap();
    assert_eq!(done.status, JobStatus::Failed);
    assert_eq!(done.attempts, 2);
    let (outcome, _) = store.cancel(job.id).await.unwrap();
    assert_eq!(outcome, CancelOutcome::Finished(JobStatus::Failed));
    let kinds: Vec<String> = store
        .events_after(job.id, 0, 100)
        .await
        .unwrap()
        .into_iter()
        .map(|e| e.kind)
        .collect();
    assert_eq!(kinds.first().map(String::as_str), Some("status"));
    assert_eq!(kinds.last().map(String::as_str), Some("done"));
}

#[tokio::test]
async fn a_job_lost_on_its_last_attempt_fails_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let store = Store::open(&dir.path().join("q.db"), &StoreOptions::default())
        .await
        .unwrap();
    let job = store.insert_job(&new_job(1)).await.unwrap();
    store
        .claim("a", Duration::from_secs(30))
        .await
        .unwrap()
        .unwrap();
    // Not expired yet: periodic recovery leaves it alone.
    let (r, _) = store.recover(false).await.unwrap();
    assert_eq!(r, Recovered::default());
    let (r, _) = store.recover(true).await.unwrap();
    assert_eq!(r.failed, vec![job.id]);
    let j = store.job(job.id).await.unwrap().unwrap();
    assert_eq!(j.status, JobStatus::Failed);
    assert!(j.error.unwrap().contains("1 attempts"));
}
