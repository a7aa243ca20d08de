//! Results of a run: gauge samples written in batches while it goes, rasters when it ends.

use crate::jobs::{fence, push_event, GaugeMeta, Lease};
use crate::{Result, Store, StoreError};
use floodsph_results::{GaugeSample, GaugeSeries};
use serde_json::Value;
use sqlx::SqliteConnection;
use uuid::Uuid;

/// One gauge reading of the current attempt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleRow {
    /// 0 at t = 0, then one per output time.
    pub output_idx: u32,
    /// The gauge's index in scenario order.
    pub gauge_idx: u32,
    pub sample: GaugeSample,
}

/// What a worker writes in one transaction while a run goes.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    pub samples: Vec<SampleRow>,
    /// The `gauge` event announcing `samples`, if any.
    pub gauge_event: Option<Value>,
    /// The latest progress (stored on the job).
    pub progress: Option<Value>,
    /// Also log the progress as a `progress` event.
    pub progress_event: bool,
}

/// A finished run's complete results, replacing whatever the run streamed.
#[derive(Debug, Clone)]
pub struct RunResults {
    pub gauges: Vec<GaugeSeries>,
    pub max_depth_asc: String,
    /// The CLI's arrival_time.asc.
    pub arrival_time_asc: String,
    /// The CLI's max_velocity.asc.
    pub max_velocity_asc: String,
    pub extent_geojson: String,
}

/// The rasters and extent of a finished run, as stored.
#[derive(Debug, Clone, PartialEq, Eq, sqlx::FromRow)]
pub struct StoredExtent {
    pub max_depth_asc: String,
    /// `None` for results stored before the arrival-time grid existed.
    pub arrival_time_asc: Option<String>,
    /// `None` for results stored before the max-velocity grid existed.
    pub max_velocity_asc: Option<String>,
    pub geojson: String,
}

async fn insert_samples(conn: &mut SqliteConnection, job: &str, rows: &[SampleRow]) -> Result<()> {
    for r in rows {
        // Plain INSERT: the primary key turns a duplicate (a bug) into an error, not a silent
        // overwrite.
        sqlx::query(
            "INSERT INTO gauge_samples (job_id, output_idx, gauge_idx, t, depth, level, vx, vy, discharge) \
             VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
        )
        .bind(job)
        .bind(r.output_idx as i64)
        .bind(r.gauge_idx as i64)
        .bind(r.sample.t)
        .bind(r.sample.depth)
        .bind(r.sample.level)
        .bind(r.sample.vx)
        .bind(r.sample.vy)
        .bind(r.sample.discharge)
        .execute(&mut *conn)
        .await?;
    }
    Ok(())
}

pub(crate) async fn replace_results(
    conn: &mut SqliteConnection,
    job: Uuid,
    results: &RunResults,
) -> Result<()> {
    let id = job.to_string();
    sqlx::query("DELETE FROM gauge_samples WHERE job_id = ?")
        .bind(&id)
        .execute(&mut *conn)
        .await?;
    let mut rows = Vec::new();
    for (g, series) in results.gauges.iter().enumerate() {
        for (k, s) in series.samples.iter().enumerate() {
            rows.push(SampleRow {
                output_idx: k as u32,
                gauge_idx: g as u32,
                sample: *s,
            });
        }
    }
    insert_samples(conn, &id, &rows).await?;
    sqlx::query(
        "INSERT INTO extents (job_id, max_depth_asc, arrival_time_asc, max_velocity_asc, geojson) \
         VALUES (?, ?, ?, ?, ?) \
         ON CONFLICT (job_id) DO UPDATE SET max_depth_asc = excluded.max_depth_asc, \
         arrival_time_asc = excluded.arrival_time_asc, max_velocity_asc = excluded.max_velocity_asc, \
         geojson = excluded.geojson",
    )
    .bind(&id)
    .bind(&results.max_depth_asc)
    .bind(&results.arrival_time_asc)
    .bind(&results.max_velocity_asc)
    .bind(&results.extent_geojson)
    .execute(&mut *conn)
    .await?;
    Ok(())
}

impl Store {
    /// Write a batch of a running job (fenced by the lease, which it also extends). Returns
    /// whether a cancel was requested and the event seqs written.
    pub async fn record_batch(&self, lease: &Lease, batch: &Batch) -> Result<(bool, Vec<i64>)> {
        let mut tx = self.writer.begin().await?;
        let cancel = fence(&mut tx, lease).await?;
        let id = lease.job_id.to_string();
        insert_samples(&mut tx, &id, &batch.samples).await?;
        let mut events = vec![];
        if let Some(payload) = &batch.gauge_event {
            events.push(push_event(&mut tx, lease.job_id, "gauge", payload).await?);
        }
        if let Some(progress) = &batch.progress {
            sqlx::query("UPDATE jobs SET progress = ? WHERE id = ?")
                .bind(progress.to_string())
                .bind(&id)
                .execute(&mut *tx)
                .await?;
            if batch.progress_event {
                events.push(push_event(&mut tx, lease.job_id, "progress", progress).await?);
            }
        }
        tx.commit().await?;
        Ok((cancel, events))
    }

    /// The gauge series of a job's current attempt, in scenario order; with `since_t`, only the
    /// samples after that time. `None` for an unknown job.
    pub async fn gauges(&self, id: Uuid, since_t: Option<f64>) -> Result<Option<Vec<GaugeSeries>>> {
        let meta: Option<String> = sqlx::query_scalar("SELECT gauges FROM jobs WHERE id = ?")
            .bind(id.to_string())
            .fetch_optional(&self.reader)
            .await?;
        let Some(meta) = meta else {
            return Ok(None);
        };
        let meta: Vec<GaugeMeta> =
            serde_json::from_str(&meta).map_err(|e| StoreError::corrupt("jobs", e))?;
        type Row = (
            i64,
            f64,
            Option<f64>,
            Option<f64>,
            Option<f64>,
            Option<f64>,
            Option<f64>,
        );
        let rows: Vec<Row> = sqlx::query_as(
            "SELECT gauge_idx, t, depth, level, vx, vy, discharge FROM gauge_samples \
             WHERE job_id = ? AND (?2 IS NULL OR t > ?2) ORDER BY gauge_idx, output_idx",
        )
        .bind(id.to_string())
        .bind(since_t)
        .fetch_all(&self.reader)
        .await?;
        let mut series: Vec<GaugeSeries> = meta
            .into_iter()
            .map(|m| GaugeSeries {
                name: m.name,
                kind: m.kind,
                samples: vec![],
            })
            .collect();
        for (g, t, depth, level, vx, vy, discharge) in rows {
            let s = series
                .get_mut(g as usize)
                .ok_or_else(|| StoreError::corrupt("gauge_samples", format!("gauge {g}")))?;
            s.samples.push(GaugeSample {
                t,
                depth,
                level,
                vx,
                vy,
                discharge,
            });
        }
        Ok(Some(series))
    }

    /// The result grids (ESRI ASCII) and the extent GeoJSON of a finished run.
    pub async fn extent(&self, id: Uuid) -> Result<Option<StoredExtent>> {
        Ok(sqlx::query_as(
            "SELECT max_depth_asc, arrival_time_asc, max_velocity_asc, geojson FROM extents \
             WHERE job_id = ?",
        )
        .bind(id.to_string())
        .fetch_optional(&self.reader)
        .await?)
    }
}
