//! `GET /v1/jobs/{id}/events`: the job's event log as Server-Sent Events.
//!
//! The log in `job_events` is the only source: the stream reads what comes after the last seq it
//! sent, then waits for a wake-up from the hub (or a one-second poll) and reads again. So a
//! client resuming with `Last-Event-ID: N` gets exactly the events after N, live or not, and the
//! stream ends after `done`.

use crate::api::SSE_POLL;
use crate::error::ApiError;
use crate::state::AppState;
use axum::extract::{Path, State};
use axum::http::HeaderMap;
use axum::response::sse::{Event, KeepAlive, Sse};
use futures_util::Stream;
use std::collections::VecDeque;
use std::convert::Infallible;
use tokio::sync::broadcast::{error::RecvError, Receiver};
use tokio::sync::watch;
use uuid::Uuid;

struct Cursor {
    state: AppState,
    job: Uuid,
    after: i64,
    buffered: VecDeque<floodsph_store::Event>,
    done: bool,
    wake: Receiver<Uuid>,
    shutdown: watch::Receiver<bool>,
}

/// Wait until `job` has news (a lagging receiver just re-reads the log).
async fn news_for(wake: &mut Receiver<Uuid>, job: Uuid) {
    loop {
        match wake.recv().await {
            Ok(j) if j == job => return,
            Ok(_) => continue,
            Err(RecvError::Lagged(_)) => return,
            Err(RecvError::Closed) => return std::future::pending().await,
        }
    }
}

pub(crate) async fn events(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Sse<impl Stream<Item = Result<Event, Infallible>>>, ApiError> {
    let job = Uuid::parse_str(&id).map_err(|_| ApiError::job_not_found(&id))?;
    // Subscribe before reading, so no wake-up between the read and the wait is missed.
    let wake = state.inner.events.subscribe();
    if state.store().job(job).await?.is_none() {
        return Err(ApiError::job_not_found(&id));
    }
    let after = match headers.get("last-event-id") {
        None => 0,
        Some(v) => v
            .to_str()
            .ok()
            .and_then(|s| s.trim().parse::<i64>().ok())
            .filter(|n| *n >= 0)
            .ok_or_else(|| ApiError::bad_request("Last-Event-ID: expected an event id"))?,
    };
    let keep_alive = state.settings().sse_keep_alive;
    let cursor = Cursor {
        shutdown: state.inner.shutdown.clone(),
        state,
        job,
        after,
        buffered: VecDeque::new(),
        done: false,
        wake,
    };
    let stream = futures_util::stream::unfold(cursor, |mut c| async move {
        loop {
            if let Some(ev) = c.buffered.pop_front() {
                c.after = ev.seq;
                c.done = ev.kind == "done";
                let event = Event::default()
                    .id(ev.seq.to_string())
                    .event(ev.kind)
                    .data(ev.payload);
                return Some((Ok(event), c));
            }
            if c.done || *c.shutdown.borrow() {
                return None;
            }
            // The status first, the events second: a finished job's `done` is written with its
            // final status, so if the job was finished before the read and the read found
            // nothing after `after`, the client has seen everything. (The other order could end
            // the stream between a finish and its events.)
            let finished = match c.state.store().job(c.job).await {
                Ok(job) => job.is_none_or(|j| j.status.is_finished()),
                Err(e) => {
                    tracing::error!(job = %c.job, error = %e, "reading the job");
                    return None;
                }
            };
            match c.state.store().events_after(c.job, c.after, 500).await {
                Ok(evs) if !evs.is_empty() => {
                    c.buffered.extend(evs);
                    continue;
                }
                Ok(_) if finished => return None,
                Ok(_) => {}
                Err(e) => {
                    // The client reconnects with Last-Event-ID and loses nothing.
                    tracing::error!(job = %c.job, error = %e, "reading events");
                    return None;
                }
            }
            tokio::select! {
                _ = news_for(&mut c.wake, c.job) => {}
                _ = tokio::time::sleep(SSE_POLL) => {}
                _ = c.shutdown.changed() => {}
            }
        }
    });
    Ok(Sse::new(stream).keep_alive(KeepAlive::new().interval(keep_alive)))
}
