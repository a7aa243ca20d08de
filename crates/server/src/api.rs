//! The HTTP API (api/openapi.yaml): routes, handlers, middleware.

use crate::error::ApiError;
use crate::state::AppState;
use axum::body::Bytes;
use axum::extract::rejection::BytesRejection;
use axum::extract::{DefaultBodyLimit, MatchedPath, Path, Query, Request, State};
use axum::http::{header, HeaderValue, Method, StatusCode};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post, MethodRouter};
use axum::{Json, Router};
use floodsph_results::{gauges_csv, rfc3339, GaugeKind, GaugeSeries};
use floodsph_scenario::FileAccess;
use floodsph_store::{CancelOutcome, GaugeMeta, Job, JobStatus, NewJob};
use serde::Deserialize;
use serde_json::{json, Value};
use std::sync::atomic::Ordering;
use std::time::Duration;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::trace::TraceLayer;
use uuid::Uuid;

/// Every route of the API: (path, method, handler). The router is built from this list and the
/// OpenAPI test compares it with api/openapi.yaml.
fn api_routes() -> Vec<(&'static str, Method, MethodRouter<AppState>)> {
    vec![
        ("/healthz", Method::GET, get(healthz)),
        ("/metrics", Method::GET, get(metrics)),
        ("/v1/jobs", Method::POST, post(submit)),
        ("/v1/jobs", Method::GET, get(list)),
        ("/v1/jobs/{id}", Method::GET, get(job)),
        ("/v1/jobs/{id}/scenario", Method::GET, get(scenario)),
        ("/v1/jobs/{id}/cancel", Method::POST, post(cancel)),
        ("/v1/jobs/{id}/gauges", Method::GET, get(gauges)),
        ("/v1/jobs/{id}/extent", Method::GET, get(extent)),
        ("/v1/jobs/{id}/max-depth", Method::GET, get(max_depth)),
        ("/v1/jobs/{id}/arrival-time", Method::GET, get(arrival_time)),
        ("/v1/jobs/{id}/max-velocity", Method::GET, get(max_velocity)),
        ("/v1/jobs/{id}/events", Method::GET, get(crate::sse::events)),
    ]
}

/// (path, method) of every route, for the contract test.
pub fn route_table() -> Vec<(String, String)> {
    api_routes()
        .into_iter()
        .map(|(p, m, _)| (p.to_string(), m.as_str().to_string()))
        .collect()
}

/// The service's router, shared by `floodsph serve` and the tests.
pub fn router(state: AppState) -> Router {
    let mut by_path: Vec<(&'static str, MethodRouter<AppState>)> = vec![];
    for (path, _, handler) in api_routes() {
        match by_path.iter_mut().find(|(p, _)| *p == path) {
            Some((_, existing)) => {
                let merged = std::mem::take(existing).merge(handler);
                *existing = merged;
            }
            None => by_path.push((path, handler)),
        }
    }
    let mut router = Router::new();
    for (path, handler) in by_path {
        router = router.route(path, handler);
    }
    let limit = state.settings().body_limit_bytes;
    router
        .fallback(|| async { ApiError::new(StatusCode::NOT_FOUND, "not_found", "no such route") })
        .layer(axum::middleware::from_fn_with_state(
            state.clone(),
            count_requests,
        ))
        .layer(DefaultBodyLimit::max(limit))
        .layer(PropagateRequestIdLayer::x_request_id())
        .layer(TraceLayer::new_for_http().make_span_with(|req: &Request| {
            let id = req
                .headers()
                .get("x-request-id")
                .and_then(|v| v.to_str().ok())
                .unwrap_or("-");
            tracing::info_span!("http", method = %req.method(), uri = %req.uri(), request_id = %id)
        }))
        .layer(SetRequestIdLayer::x_request_id(MakeRequestUuid))
        .with_state(state)
}

async fn count_requests(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let method = req.method().to_string();
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map_or_else(|| "unmatched".to_string(), |p| p.as_str().to_string());
    let response = next.run(req).await;
    state
        .inner
        .metrics
        .count_request(&method, &route, response.status().as_u16());
    response
}

async fn healthz(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    state.store().ping().await?;
    Ok(Json(json!({ "status": "ok" })))
}

async fn metrics(State(state): State<AppState>) -> Result<Response, ApiError> {
    let text = state.inner.metrics.render(state.store()).await?;
    Ok((
        [(
            header::CONTENT_TYPE,
            "text/plain; version=0.0.4; charset=utf-8",
        )],
        text,
    )
        .into_response())
}

/// The JSON form of a job.
pub(crate) fn job_view(job: &Job) -> Value {
    let base = format!("/v1/jobs/{}", job.id);
    json!({
        "id": job.id,
        "name": job.name,
        "status": job.status,
        "attempts": job.attempts,
        "max_attempts": job.max_attempts,
        "cancel_requested": job.cancel_requested,
        "duration_s": job.duration_s,
        "progress": job.progress,
        "error": job.error,
        "summary": job.summary,
        // Results are complete only once the job succeeded.
        "results_complete": job.status == JobStatus::Succeeded,
        "created_at": rfc3339(job.created_ms),
        "started_at": job.started_ms.map(rfc3339),
        "finished_at": job.finished_ms.map(rfc3339),
        "links": {
            "self": base,
            "scenario": format!("{base}/scenario"),
            "events": format!("{base}/events"),
            "gauges": format!("{base}/gauges"),
            "extent": format!("{base}/extent"),
            "max_depth": format!("{base}/max-depth"),
            "arrival_time": format!("{base}/arrival-time"),
            "max_velocity": format!("{base}/max-velocity"),
            "cancel": format!("{base}/cancel"),
        },
    })
}

fn parse_id(id: &str) -> Result<Uuid, ApiError> {
    Uuid::parse_str(id).map_err(|_| ApiError::job_not_found(id))
}

async fn find_job(state: &AppState, id: &str) -> Result<Job, ApiError> {
    let uuid = parse_id(id)?;
    state
        .store()
        .job(uuid)
        .await?
        .ok_or_else(|| ApiError::job_not_found(id))
}

/// Validate a submission the way `floodsph run` does, except that files are refused.
fn check_submission(body: &[u8], max_attempts: u32) -> Result<NewJob, ApiError> {
    let text = std::str::from_utf8(body)
        .map_err(|e| ApiError::new(StatusCode::BAD_REQUEST, "malformed_json", e.to_string()))?;
    let scenario = floodsph_scenario::parse(text)?;
    let prepared = floodsph_scenario::prepare(&scenario, FileAccess::Denied)?;
    floodsph_sph::check_supported(&prepared)?;
    let gauges = prepared
        .scenario
        .gauges
        .iter()
        .map(|g| GaugeMeta {
            name: g.name.clone(),
            kind: if g.segment.is_some() {
                GaugeKind::Line
            } else {
                GaugeKind::Point
            },
        })
        .collect();
    Ok(NewJob {
        name: scenario.name.clone(),
        scenario: text.to_string(),
        gauges,
        duration_s: scenario.duration_s,
        max_attempts,
    })
}

async fn submit(
    State(state): State<AppState>,
    body: Result<Bytes, BytesRejection>,
) -> Result<Response, ApiError> {
    let body = body?;
    // Parsing and preparing a DEM of many megabytes takes a while: keep it off the async
    // threads so that other requests are not held up.
    let max_attempts = state.settings().max_attempts;
    let new_job = tokio::task::spawn_blocking(move || check_submission(&body, max_attempts))
        .await
        .map_err(|e| {
            ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string())
        })??;
    let job = state.store().insert_job(&new_job).await?;
    state.publish(job.id);
    state.inner.work_available.notify_one();
    tracing::info!(job = %job.id, "job queued");
    let location = HeaderValue::from_str(&format!("/v1/jobs/{}", job.id))
        .map_err(|e| ApiError::new(StatusCode::INTERNAL_SERVER_ERROR, "internal", e.to_string()))?;
    Ok((
        StatusCode::ACCEPTED,
        [(header::LOCATION, location)],
        Json(job_view(&job)),
    )
        .into_response())
}

#[derive(Deserialize)]
struct ListQuery {
    status: Option<String>,
    limit: Option<u32>,
    cursor: Option<String>,
}

async fn list(
    State(state): State<AppState>,
    query: Result<Query<ListQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let Query(q) = query.map_err(|e| ApiError::bad_request(e.body_text()))?;
    let status = q
        .status
        .as_deref()
        .map(|s| {
            JobStatus::parse(s).ok_or_else(|| {
                ApiError::bad_request(format!(
                    "status: expected one of queued, running, succeeded, failed, cancelled, not {s:?}"
                ))
            })
        })
        .transpose()?;
    let limit = q.limit.unwrap_or(50);
    if !(1..=1000).contains(&limit) {
        return Err(ApiError::bad_request("limit: must be between 1 and 1000"));
    }
    let before = q
        .cursor
        .as_deref()
        .map(|c| {
            c.parse::<i64>()
                .map_err(|_| ApiError::bad_request(format!("cursor: not a cursor: {c:?}")))
        })
        .transpose()?;
    let jobs = state.store().list_jobs(status, limit, before).await?;
    let next = (jobs.len() == limit as usize)
        .then(|| jobs.last().map(|j| j.seq.to_string()))
        .flatten();
    Ok(Json(json!({
        "jobs": jobs.iter().map(job_view).collect::<Vec<_>>(),
        "next_cursor": next,
    })))
}

async fn job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    Ok(Json(job_view(&find_job(&state, &id).await?)))
}

async fn scenario(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let text = state
        .store()
        .scenario(parse_id(&id)?)
        .await?
        .ok_or_else(|| ApiError::job_not_found(&id))?;
    Ok(([(header::CONTENT_TYPE, "application/json")], text).into_response())
}

async fn cancel(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let uuid = parse_id(&id)?;
    let (outcome, events) = state.store().cancel(uuid).await?;
    if !events.is_empty() {
        state.publish(uuid);
    }
    match outcome {
        CancelOutcome::NotFound => Err(ApiError::job_not_found(&id)),
        CancelOutcome::Finished(status) => Err(ApiError::new(
            StatusCode::CONFLICT,
            "job_finished",
            format!("the job has already {}", status.as_str()),
        )),
        CancelOutcome::Cancelled(job) => Ok((StatusCode::OK, Json(job_view(&job))).into_response()),
        CancelOutcome::Requested(job) => {
            // Stop the solver now rather than at the next heartbeat.
            if let Some(flags) = state.running().get(&uuid) {
                flags.cancel.store(true, Ordering::Relaxed);
            }
            Ok((StatusCode::ACCEPTED, Json(job_view(&job))).into_response())
        }
    }
}

#[derive(Deserialize)]
struct GaugesQuery {
    since: Option<f64>,
    format: Option<String>,
}

fn series_json(series: &[GaugeSeries]) -> Value {
    json!(series)
}

async fn gauges(
    State(state): State<AppState>,
    Path(id): Path<String>,
    query: Result<Query<GaugesQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, ApiError> {
    let Query(q) = query.map_err(|e| ApiError::bad_request(e.body_text()))?;
    let job = find_job(&state, &id).await?;
    let series = state
        .store()
        .gauges(job.id, q.since)
        .await?
        .ok_or_else(|| ApiError::job_not_found(&id))?;
    let complete = job.status == JobStatus::Succeeded;
    let complete_header = (
        "floodsph-results-complete",
        if complete { "true" } else { "false" },
    );
    match q.format.as_deref() {
        None | Some("json") => Ok((
            [complete_header],
            Json(json!({
                "status": job.status,
                "complete": complete,
                "gauges": series_json(&series),
            })),
        )
            .into_response()),
        Some("csv") => Ok((
            [
                (header::CONTENT_TYPE.as_str(), "text/csv; charset=utf-8"),
                complete_header,
            ],
            gauges_csv(&series),
        )
            .into_response()),
        Some(other) => Err(ApiError::bad_request(format!(
            "format: expected json or csv, not {other:?}"
        ))),
    }
}

/// The rasters exist once a job succeeded; before, say why not.
async fn finished_extent(
    state: &AppState,
    id: &str,
) -> Result<floodsph_store::StoredExtent, ApiError> {
    let job = find_job(state, id).await?;
    if job.status != JobStatus::Succeeded {
        return Err(ApiError::new(
            StatusCode::CONFLICT,
            "not_ready",
            format!(
                "the extent exists once the job has succeeded; it is {}",
                job.status.as_str()
            ),
        ));
    }
    state.store().extent(job.id).await?.ok_or_else(|| {
        ApiError::new(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "extent missing",
        )
    })
}

async fn extent(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let stored = finished_extent(&state, &id).await?;
    Ok((
        [(header::CONTENT_TYPE, "application/geo+json")],
        stored.geojson,
    )
        .into_response())
}

fn ascii_grid_response(asc: String) -> Response {
    ([(header::CONTENT_TYPE, "text/plain; charset=utf-8")], asc).into_response()
}

/// A grid that results stored by an older version do not have.
fn grid_not_stored(what: &str) -> ApiError {
    ApiError::new(
        StatusCode::NOT_FOUND,
        "not_stored",
        format!("this job's results were stored before the {what} grid existed"),
    )
}

async fn max_depth(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let stored = finished_extent(&state, &id).await?;
    Ok(ascii_grid_response(stored.max_depth_asc))
}

async fn arrival_time(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let stored = finished_extent(&state, &id).await?;
    let asc = stored
        .arrival_time_asc
        .ok_or_else(|| grid_not_stored("arrival-time"))?;
    Ok(ascii_grid_response(asc))
}

async fn max_velocity(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let stored = finished_extent(&state, &id).await?;
    let asc = stored
        .max_velocity_asc
        .ok_or_else(|| grid_not_stored("max-velocity"))?;
    Ok(ascii_grid_response(asc))
}

/// Poll interval of an SSE stream when no wake-up came (a safety net, not the mechanism).
pub(crate) const SSE_POLL: Duration = Duration::from_secs(1);
