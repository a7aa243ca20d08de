-- The job service's schema (DESIGN.md §3). Times are unix milliseconds (INTEGER).

CREATE TABLE jobs (
    -- Insertion order: "newest first" listings and their cursor.
    seq              INTEGER PRIMARY KEY AUTOINCREMENT,
    id               TEXT    NOT NULL UNIQUE,          -- uuid
    name             TEXT,
    scenario         TEXT    NOT NULL,                 -- the document as submitted
    -- [{"name", "kind"}] in scenario order: the gauge index of gauge_samples.
    gauges           TEXT    NOT NULL,
    duration_s       REAL    NOT NULL,
    status           TEXT    NOT NULL DEFAULT 'queued'
                     CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    attempts         INTEGER NOT NULL DEFAULT 0,
    max_attempts     INTEGER NOT NULL,
    lease_owner      TEXT,
    -- Fencing token: bumped by every claim; every write of a worker names the one it holds.
    lease_token      INTEGER NOT NULL DEFAULT 0,
    lease_expires_ms INTEGER,
    heartbeat_ms     INTEGER,
    cancel_requested INTEGER NOT NULL DEFAULT 0,
    progress         TEXT,                             -- JSON, the latest progress
    error            TEXT,
    summary          TEXT,                             -- JSON, when finished
    -- The last seq used in job_events for this job.
    event_seq        INTEGER NOT NULL DEFAULT 0,
    created_ms       INTEGER NOT NULL,
    started_ms       INTEGER,
    finished_ms      INTEGER,
    updated_ms       INTEGER NOT NULL
);

CREATE INDEX jobs_status_seq ON jobs (status, seq);

-- The SSE log: every event a client can (re)read with Last-Event-ID.
CREATE TABLE job_events (
    job_id  TEXT    NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    seq     INTEGER NOT NULL,
    kind    TEXT    NOT NULL,                          -- status | progress | gauge | done
    payload TEXT    NOT NULL,                          -- JSON
    PRIMARY KEY (job_id, seq)
) WITHOUT ROWID;

-- One row per gauge per output time of the current attempt. The key makes a duplicate
-- impossible; a new attempt deletes the earlier attempt's rows when it claims the job.
CREATE TABLE gauge_samples (
    job_id      TEXT    NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    output_idx  INTEGER NOT NULL,                      -- 0 at t = 0, then one per output time
    gauge_idx   INTEGER NOT NULL,                      -- scenario order
    t           REAL    NOT NULL,
    depth       REAL,
    level       REAL,
    vx          REAL,
    vy          REAL,
    discharge   REAL,
    PRIMARY KEY (job_id, output_idx, gauge_idx)
) WITHOUT ROWID;

-- Result rasters of a finished run, already in their file formats.
CREATE TABLE extents (
    job_id        TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    max_depth_asc TEXT NOT NULL,                       -- ESRI ASCII grid (the CLI's max_depth.asc)
    geojson       TEXT NOT NULL                        -- the CLI's extent.geojson
);
