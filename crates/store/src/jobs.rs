//! Jobs, the queue (claims, leases, heartbeats, recovery) and the event log.

use crate::{now_ms, Result, Store, StoreError};
use floodsph_results::GaugeKind;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use sqlx::{Row, SqliteConnection};
use std::time::Duration;
use uuid::Uuid;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JobStatus {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobStatus {
    pub const ALL: [JobStatus; 5] = [
        JobStatus::Queued,
        JobStatus::Running,
        JobStatus::Succeeded,
        JobStatus::Failed,
        JobStatus::Cancelled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobStatus::Queued => "queued",
            JobStatus::Running => "running",
            JobStatus::Succeeded => "succeeded",
            JobStatus::Failed => "failed",
            JobStatus::Cancelled => "cancelled",
        }
    }

    pub fn parse(s: &str) -> Option<JobStatus> {
        JobStatus::ALL.into_iter().find(|v| v.as_str() == s)
    }

    /// Succeeded, failed or cancelled: nothing will change any more.
    pub fn is_finished(self) -> bool {
        matches!(
            self,
            JobStatus::Succeeded | JobStatus::Failed | JobStatus::Cancelled
        )
    }
}

/// A gauge as the job knows it: its name and kind, in scenario order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct GaugeMeta {
    pub name: String,
    pub kind: GaugeKind,
}

/// What a submission stores.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub name: Option<String>,
    /// The scenario document as submitted.
    pub scenario: String,
    pub gauges: Vec<GaugeMeta>,
    pub duration_s: f64,
    pub max_attempts: u32,
}

/// A job as stored.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    pub seq: i64,
    pub id: Uuid,
    pub name: Option<String>,
    pub status: JobStatus,
    pub duration_s: f64,
    pub attempts: u32,
    pub max_attempts: u32,
    pub cancel_requested: bool,
    pub progress: Option<Value>,
    pub error: Option<String>,
    pub summary: Option<Value>,
    pub gauges: Vec<GaugeMeta>,
    pub created_ms: i64,
    pub started_ms: Option<i64>,
    pub finished_ms: Option<i64>,
    pub updated_ms: i64,
}

const JOB_COLUMNS: &str = "seq, id, name, status, duration_s, attempts, max_attempts, \
    cancel_requested, progress, error, summary, gauges, created_ms, started_ms, finished_ms, \
    updated_ms";

fn parse_json(table: &'static str, text: Option<String>) -> Result<Option<Value>> {
    text.map(|t| serde_json::from_str(&t).map_err(|e| StoreError::corrupt(table, e)))
        .transpose()
}

fn job_from_row(row: &sqlx::sqlite::SqliteRow) -> Result<Job> {
    let id: String = row.try_get("id")?;
    let status: String = row.try_get("status")?;
    let gauges: String = row.try_get("gauges")?;
    Ok(Job {
        seq: row.try_get("seq")?,
        id: Uuid::parse_str(&id).map_err(|e| StoreError::corrupt("jobs", e))?,
        name: row.try_get("name")?,
        status: JobStatus::parse(&status)
            .ok_or_else(|| StoreError::corrupt("jobs", format!("status {status:?}")))?,
        duration_s: row.try_get("duration_s")?,
        attempts: row.try_get::<i64, _>("attempts")? as u32,
        max_attempts: row.try_get::<i64, _>("max_attempts")? as u32,
        cancel_requested: row.try_get::<i64, _>("cancel_requested")? != 0,
        progress: parse_json("jobs", row.try_get("progress")?)?,
        error: row.try_get("error")?,
        summary: parse_json("jobs", row.try_get("summary")?)?,
        gauges: serde_json::from_str(&gauges).map_err(|e| StoreError::corrupt("jobs", e))?,
        created_ms: row.try_get("created_ms")?,
        started_ms: row.try_get("started_ms")?,
        finished_ms: row.try_get("finished_ms")?,
        updated_ms: row.try_get("updated_ms")?,
    })
}

/// A worker's hold on a running job. Every write it makes is fenced by `token`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Lease {
    pub job_id: Uuid,
    pub token: i64,
    pub owner: String,
    pub duration: Duration,
}

/// A claimed job.
#[derive(Debug, Clone)]
pub struct Claim {
    pub lease: Lease,
    pub scenario: String,
    pub attempt: u32,
    /// The event seqs written by the claim (to publish).
    pub events: Vec<i64>,
}

/// What `cancel` did.
#[derive(Debug, Clone, PartialEq)]
pub enum CancelOutcome {
    NotFound,
    /// Already succeeded, failed or cancelled.
    Finished(JobStatus),
    /// A queued job: cancelled at once.
    Cancelled(Job),
    /// A running job: the worker stops it at its next progress report.
    Requested(Job),
}

/// One entry of the SSE log.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub seq: i64,
    pub kind: String,
    /// JSON text as written (not re-encoded, so numbers stay exactly as the writer wrote them).
    pub payload: String,
}

/// How a run ended, for [`Store::finish`].
#[derive(Debug, Clone)]
pub enum Outcome {
    Succeeded { summary: Value },
    Cancelled { summary: Option<Value> },
    Failed { error: String },
}

/// Jobs that recovery put back in the queue or gave up on.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recovered {
    pub requeued: Vec<Uuid>,
    pub failed: Vec<Uuid>,
    pub cancelled: Vec<Uuid>,
}

/// Append an event to a job's log; returns its seq. Call inside the transaction that made the
/// change the event reports.
pub(crate) async fn push_event(
    conn: &mut SqliteConnection,
    job: Uuid,
    kind: &str,
    payload: &Value,
) -> Result<i64> {
    let id = job.to_string();
    let seq: i64 = sqlx::query_scalar(
        "UPDATE jobs SET event_seq = event_seq + 1 WHERE id = ? RETURNING event_seq",
    )
    .bind(&id)
    .fetch_one(&mut *conn)
    .await?;
    sqlx::query("INSERT INTO job_events (job_id, seq, kind, payload) VALUES (?, ?, ?, ?)")
        .bind(&id)
        .bind(seq)
        .bind(kind)
        .bind(payload.to_string())
        .execute(&mut *conn)
        .await?;
    Ok(seq)
}

/// Check the lease and extend it; returns whether a cancel was requested.
pub(crate) async fn fence(conn: &mut SqliteConnection, lease: &Lease) -> Result<bool> {
    let now = now_ms();
    let cancel: Option<i64> = sqlx::query_scalar(
        "UPDATE jobs SET heartbeat_ms = ?, lease_expires_ms = ?, updated_ms = ? \
         WHERE id = ? AND lease_token = ? AND status = 'running' RETURNING cancel_requested",
    )
    .bind(now)
    .bind(now + lease.duration.as_millis() as i64)
    .bind(now)
    .bind(lease.job_id.to_string())
    .bind(lease.token)
    .fetch_optional(&mut *conn)
    .await?;
    cancel
        .map(|c| c != 0)
        .ok_or(StoreError::LeaseLost(lease.job_id))
}

/// The payload of a `done` event (also what a finished job's status says).
fn done_payload(status: JobStatus, summary: Option<&Value>, error: Option<&str>) -> Value {
    json!({ "status": status.as_str(), "summary": summary, "error": error })
}

impl Store {
    /// Store a new queued job (with its first `status` event).
    pub async fn insert_job(&self, new: &NewJob) -> Result<Job> {
        let id = Uuid::now_v7();
        let now = now_ms();
        let gauges =
            serde_json::to_string(&new.gauges).map_err(|e| StoreError::corrupt("jobs", e))?;
        let mut tx = self.writer.begin().await?;
        sqlx::query(
            "INSERT INTO jobs (id, name, scenario, gauges, duration_s, max_attempts, created_ms, updated_ms) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(id.to_string())
        .bind(&new.name)
        .bind(&new.scenario)
        .bind(gauges)
        .bind(new.duration_s)
        .bind(new.max_attempts as i64)
        .bind(now)
        .bind(now)
        .execute(&mut *tx)
        .await?;
        push_event(
            &mut tx,
            id,
            "status",
            &json!({ "status": "queued", "attempt": 0 }),
        )
        .await?;
        let row = sqlx::query(&format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?"))
            .bind(id.to_string())
            .fetch_one(&mut *tx)
            .await?;
        let job = job_from_row(&row)?;
        tx.commit().await?;
        Ok(job)
    }

    pub async fn job(&self, id: Uuid) -> Result<Option<Job>> {
        sqlx::query(&format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?"))
            .bind(id.to_string())
            .fetch_optional(&self.reader)
            .await?
            .as_ref()
            .map(job_from_row)
            .transpose()
    }

    /// Newest first; `before_seq` is the cursor (the `seq` of the last job of the previous page).
    pub async fn list_jobs(
        &self,
        status: Option<JobStatus>,
        limit: u32,
        before_seq: Option<i64>,
    ) -> Result<Vec<Job>> {
        let rows = sqlx::query(&format!(
            "SELECT {JOB_COLUMNS} FROM jobs WHERE (?1 IS NULL OR status = ?1) AND (?2 IS NULL OR seq < ?2) \
             ORDER BY seq DESC LIMIT ?3"
        ))
        .bind(status.map(JobStatus::as_str))
        .bind(before_seq)
        .bind(limit as i64)
        .fetch_all(&self.reader)
        .await?;
        rows.iter().map(job_from_row).collect()
    }

    /// The scenario document as submitted.
    pub async fn scenario(&self, id: Uuid) -> Result<Option<String>> {
        Ok(sqlx::query_scalar("SELECT scenario FROM jobs WHERE id = ?")
            .bind(id.to_string())
            .fetch_optional(&self.reader)
            .await?)
    }

    /// Number of jobs per status (every status present, zero included).
    pub async fn count_by_status(&self) -> Result<Vec<(JobStatus, i64)>> {
        let rows: Vec<(String, i64)> =
            sqlx::query_as("SELECT status, COUNT(*) FROM jobs GROUP BY status")
                .fetch_all(&self.reader)
                .await?;
        Ok(JobStatus::ALL
            .into_iter()
            .map(|s| {
                let n = rows
                    .iter()
                    .find(|(name, _)| name == s.as_str())
                    .map_or(0, |r| r.1);
                (s, n)
            })
            .collect())
    }

    /// Cancel a job: a queued one at once, a running one by request (the worker stops it).
    /// Returns the event seqs written, with the outcome.
    pub async fn cancel(&self, id: Uuid) -> Result<(CancelOutcome, Vec<i64>)> {
        let now = now_ms();
        let mut tx = self.writer.begin().await?;
        let status: Option<String> = sqlx::query_scalar("SELECT status FROM jobs WHERE id = ?")
            .bind(id.to_string())
            .fetch_optional(&mut *tx)
            .await?;
        let Some(status) = status else {
            return Ok((CancelOutcome::NotFound, vec![]));
        };
        let status = JobStatus::parse(&status)
            .ok_or_else(|| StoreError::corrupt("jobs", format!("status {status:?}")))?;
        let mut events = vec![];
        match status {
            JobStatus::Queued => {
                sqlx::query(
                    "UPDATE jobs SET status = 'cancelled', cancel_requested = 1, finished_ms = ?, \
                     updated_ms = ? WHERE id = ?",
                )
                .bind(now)
                .bind(now)
                .bind(id.to_string())
                .execute(&mut *tx)
                .await?;
                events.push(
                    push_event(&mut tx, id, "status", &json!({ "status": "cancelled" })).await?,
                );
                events.push(
                    push_event(
                        &mut tx,
                        id,
                        "done",
                        &done_payload(JobStatus::Cancelled, None, None),
                    )
                    .await?,
                );
            }
            JobStatus::Running => {
                sqlx::query("UPDATE jobs SET cancel_requested = 1, updated_ms = ? WHERE id = ?")
                    .bind(now)
                    .bind(id.to_string())
                    .execute(&mut *tx)
                    .await?;
            }
            finished => return Ok((CancelOutcome::Finished(finished), vec![])),
        }
        let row = sqlx::query(&format!("SELECT {JOB_COLUMNS} FROM jobs WHERE id = ?"))
            .bind(id.to_string())
            .fetch_one(&mut *tx)
            .await?;
        let job = job_from_row(&row)?;
        tx.commit().await?;
        Ok(if status == JobStatus::Queued {
            (CancelOutcome::Cancelled(job), events)
        } else {
            (CancelOutcome::Requested(job), events)
        })
    }

    /// Claim the oldest queued job for `owner`. The earlier attempt's results are deleted in the
    /// same transaction, so the new attempt starts from nothing.
    pub async fn claim(&self, owner: &str, lease: Duration) -> Result<Option<Claim>> {
        let now = now_ms();
        let mut tx = self.writer.begin().await?;
        let row = sqlx::query(
            "UPDATE jobs SET status = 'running', attempts = attempts + 1, lease_owner = ?1, \
             lease_token = lease_token + 1, lease_expires_ms = ?2, heartbeat_ms = ?3, \
             started_ms = COALESCE(started_ms, ?3), progress = NULL, updated_ms = ?3 \
             WHERE id = (SELECT id FROM jobs WHERE status = 'queued' ORDER BY seq LIMIT 1) \
             RETURNING id, scenario, lease_token, attempts",
        )
        .bind(owner)
        .bind(now + lease.as_millis() as i64)
        .bind(now)
        .fetch_optional(&mut *tx)
        .await?;
        let Some(row) = row else {
            return Ok(None);
        };
        let id: String = row.try_get("id")?;
        let job_id = Uuid::parse_str(&id).map_err(|e| StoreError::corrupt("jobs", e))?;
        let attempt = row.try_get::<i64, _>("attempts")? as u32;
        for table in ["gauge_samples", "extents"] {
            sqlx::query(&format!("DELETE FROM {table} WHERE job_id = ?"))
                .bind(&id)
                .execute(&mut *tx)
                .await?;
        }
        // A client following the events learns from `attempt` that the gauge series restarts.
        let seq = push_event(
            &mut tx,
            job_id,
            "status",
            &json!({ "status": "running", "attempt": attempt }),
        )
        .await?;
        let claim = Claim {
            lease: Lease {
                job_id,
                token: row.try_get("lease_token")?,
                owner: owner.to_string(),
                duration: lease,
            },
            scenario: row.try_get("scenario")?,
            attempt,
            events: vec![seq],
        };
        tx.commit().await?;
        Ok(Some(claim))
    }

    /// Extend the lease; returns whether a cancel was requested.
    pub async fn heartbeat(&self, lease: &Lease) -> Result<bool> {
        let mut conn = self.writer.acquire().await?;
        fence(&mut conn, lease).await
    }

    /// Finish a run: its status, summary or error, and the `status` and `done` events. For a
    /// success, `results` replace whatever gauge samples were streamed (the solver's complete
    /// output is the reference) and store the rasters, in the same transaction.
    pub async fn finish(
        &self,
        lease: &Lease,
        outcome: &Outcome,
        results: Option<&crate::RunResults>,
    ) -> Result<Vec<i64>> {
        let now = now_ms();
        let mut tx = self.writer.begin().await?;
        fence(&mut tx, lease).await?;
        if let Some(results) = results {
            crate::results::replace_results(&mut tx, lease.job_id, results).await?;
        }
        let (status, summary, error) = match outcome {
            Outcome::Succeeded { summary } => (JobStatus::Succeeded, Some(summary), None),
            Outcome::Cancelled { summary } => (JobStatus::Cancelled, summary.as_ref(), None),
            Outcome::Failed { error } => (JobStatus::Failed, None, Some(error.as_str())),
        };
        sqlx::query(
            "UPDATE jobs SET status = ?, summary = ?, error = ?, finished_ms = ?, updated_ms = ?, \
             lease_owner = NULL, lease_expires_ms = NULL WHERE id = ?",
        )
        .bind(status.as_str())
        .bind(summary.map(|s| s.to_string()))
        .bind(error)
        .bind(now)
        .bind(now)
        .bind(lease.job_id.to_string())
        .execute(&mut *tx)
        .await?;
        let mut events = vec![];
        let mut status_event = json!({ "status": status.as_str() });
        if let Some(error) = error {
            status_event["error"] = json!(error);
        }
        events.push(push_event(&mut tx, lease.job_id, "status", &status_event).await?);
        events.push(
            push_event(
                &mut tx,
                lease.job_id,
                "done",
                &done_payload(status, summary, error),
            )
            .await?,
        );
        tx.commit().await?;
        Ok(events)
    }

    /// Give a running job back to the queue (graceful shutdown). The attempt is not counted:
    /// the run was stopped by us, not lost.
    pub async fn release(&self, lease: &Lease) -> Result<Vec<i64>> {
        let now = now_ms();
        let mut tx = self.writer.begin().await?;
        fence(&mut tx, lease).await?;
        sqlx::query(
            "UPDATE jobs SET status = 'queued', attempts = MAX(attempts - 1, 0), lease_owner = NULL, \
             lease_expires_ms = NULL, progress = NULL, updated_ms = ? WHERE id = ?",
        )
        .bind(now)
        .bind(lease.job_id.to_string())
        .execute(&mut *tx)
        .await?;
        let seq = push_event(
            &mut tx,
            lease.job_id,
            "status",
            &json!({ "status": "queued", "reason": "the server shut down; the job runs again" }),
        )
        .await?;
        tx.commit().await?;
        Ok(vec![seq])
    }

    /// Put running jobs whose worker is gone back in the queue, or fail them after their last
    /// attempt (a job whose cancel was requested is cancelled instead). With `all_running`, every
    /// running job counts as orphaned (at start-up: one server per database file), otherwise only
    /// those whose lease expired. Returns the jobs touched and the event seqs written per job.
    pub async fn recover(&self, all_running: bool) -> Result<(Recovered, Vec<(Uuid, i64)>)> {
        let now = now_ms();
        let mut tx = self.writer.begin().await?;
        let rows: Vec<(String, i64, i64, i64)> = sqlx::query_as(
            "SELECT id, attempts, max_attempts, cancel_requested FROM jobs \
             WHERE status = 'running' AND (?1 OR lease_expires_ms IS NULL OR lease_expires_ms < ?2)",
        )
        .bind(all_running)
        .bind(now)
        .fetch_all(&mut *tx)
        .await?;
        let mut recovered = Recovered::default();
        let mut events = vec![];
        for (id, attempts, max_attempts, cancel_requested) in rows {
            let job = Uuid::parse_str(&id).map_err(|e| StoreError::corrupt("jobs", e))?;
            let (status, error) = if cancel_requested != 0 {
                (JobStatus::Cancelled, None)
            } else if attempts >= max_attempts {
                (
                    JobStatus::Failed,
                    Some(format!(
                        "the worker running this job was lost (server crash or stall) on each of \
                         {attempts} attempts; giving up"
                    )),
                )
            } else {
                (JobStatus::Queued, None)
            };
            sqlx::query(
                "UPDATE jobs SET status = ?, error = ?, lease_owner = NULL, lease_expires_ms = NULL, \
                 progress = CASE WHEN ?3 = 'queued' THEN NULL ELSE progress END, \
                 finished_ms = CASE WHEN ?3 = 'queued' THEN NULL ELSE ?4 END, updated_ms = ?4 \
                 WHERE id = ?5",
            )
            .bind(status.as_str())
            .bind(&error)
            .bind(status.as_str())
            .bind(now)
            .bind(&id)
            .execute(&mut *tx)
            .await?;
            let mut payload = json!({ "status": status.as_str() });
            if status == JobStatus::Queued {
                payload["reason"] = json!("the worker was lost; the job runs again");
            }
            if let Some(e) = &error {
                payload["error"] = json!(e);
            }
            events.push((job, push_event(&mut tx, job, "status", &payload).await?));
            match status {
                JobStatus::Queued => recovered.requeued.push(job),
                JobStatus::Failed => recovered.failed.push(job),
                _ => recovered.cancelled.push(job),
            }
            if status.is_finished() {
                let done = done_payload(status, None, error.as_deref());
                events.push((job, push_event(&mut tx, job, "done", &done).await?));
            }
        }
        tx.commit().await?;
        Ok((recovered, events))
    }

    /// The events of a job after `after_seq`, oldest first, at most `limit`.
    pub async fn events_after(&self, id: Uuid, after_seq: i64, limit: u32) -> Result<Vec<Event>> {
        let rows: Vec<(i64, String, String)> = sqlx::query_as(
            "SELECT seq, kind, payload FROM job_events WHERE job_id = ? AND seq > ? ORDER BY seq LIMIT ?",
        )
        .bind(id.to_string())
        .bind(after_seq)
        .bind(limit as i64)
        .fetch_all(&self.reader)
        .await?;
        Ok(rows
            .into_iter()
            .map(|(seq, kind, payload)| Event { seq, kind, payload })
            .collect())
    }
}
