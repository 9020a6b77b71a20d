-- cspm-queue schema: sweeps, their jobs, every attempt at a job, and results.
-- Times are unix milliseconds. JSON columns hold JSON text.

-- A submitted sweep. Per-status counts are derived from `jobs`.
CREATE TABLE sweeps (
    id          INTEGER PRIMARY KEY,
    name        TEXT    NOT NULL,
    -- The submitted sweep body, as JSON text.
    spec        TEXT    NOT NULL CHECK (json_valid(spec)),
    priority    INTEGER NOT NULL DEFAULT 0,
    created_at  INTEGER NOT NULL
);

-- One point of a sweep: a fully resolved scene to run once.
CREATE TABLE jobs (
    id                INTEGER PRIMARY KEY,
    sweep_id          INTEGER NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    -- Position of the point in its sweep (0-based).
    ordinal           INTEGER NOT NULL,
    -- The grid values of this point (JSON object).
    params            TEXT    NOT NULL CHECK (json_valid(params)),
    -- The fully resolved scene (JSON).
    scene             TEXT    NOT NULL CHECK (json_valid(scene)),
    -- Content hash of scene + solver version (computed by the caller); the identity for reuse.
    hash              TEXT    NOT NULL,
    status            TEXT    NOT NULL DEFAULT 'queued'
                      CHECK (status IN ('queued', 'running', 'succeeded', 'diverged', 'failed', 'cancelled')),
    -- Copied from the sweep; higher is claimed first.
    priority          INTEGER NOT NULL DEFAULT 0,
    -- Number of the current (or last) attempt; the fencing token. 0 = never claimed.
    attempt           INTEGER NOT NULL DEFAULT 0,
    -- Failed attempts (errors, expired leases) allowed before the job is `failed`.
    max_attempts      INTEGER NOT NULL DEFAULT 3 CHECK (max_attempts >= 1),
    -- Failed attempts since the job was last (re)queued by a user.
    failures          INTEGER NOT NULL DEFAULT 0,
    lease_owner       TEXT,
    lease_expires_at  INTEGER,
    -- Length of the lease granted at claim, extended by every heartbeat.
    lease_ms          INTEGER,
    heartbeat_at      INTEGER,
    -- Progress of the running attempt, 0..1.
    progress          REAL    NOT NULL DEFAULT 0,
    -- Not claimable before this time (retry backoff).
    not_before        INTEGER NOT NULL DEFAULT 0,
    -- Job whose result was copied as this job's current result, if any.
    reused_from       INTEGER REFERENCES jobs (id) ON DELETE SET NULL,
    last_error        TEXT,
    cancel_requested  INTEGER NOT NULL DEFAULT 0 CHECK (cancel_requested IN (0, 1)),
    created_at        INTEGER NOT NULL,
    updated_at        INTEGER NOT NULL,
    UNIQUE (sweep_id, ordinal)
);

-- claim: next queued job by priority, then sweep and ordinal, read in index order;
-- also counts_by_status, queue_depth and rescue_expired (status prefix).
CREATE INDEX jobs_claim ON jobs (status, priority DESC, sweep_id, ordinal);
-- claim within one sweep, per-sweep counts, cancel and rerun.
CREATE INDEX jobs_sweep_status ON jobs (sweep_id, status, ordinal);
-- reuse by content hash.
CREATE INDEX jobs_hash ON jobs (hash);

-- Every claim of a job. `outcome` is NULL while the attempt runs, then one of
-- succeeded | diverged | failed | cancelled | error (failed, will retry) |
-- lease-expired | shutdown (handed back when the worker stopped).
CREATE TABLE attempts (
    job_id       INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    attempt      INTEGER NOT NULL,
    worker       TEXT    NOT NULL,
    started_at   INTEGER NOT NULL,
    finished_at  INTEGER,
    outcome      TEXT,
    error        TEXT,
    PRIMARY KEY (job_id, attempt)
);

-- Solver results. A job has at most one current result; older ones stay as history.
CREATE TABLE results (
    id          INTEGER PRIMARY KEY,
    job_id      INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    -- Attempt that produced it (0 for a result reused from another job).
    attempt     INTEGER NOT NULL,
    status      TEXT    NOT NULL CHECK (status IN ('succeeded', 'diverged')),
    -- eq. 40, relative RMS; NULL when diverged.
    l_error     REAL,
    -- eq. 41, Pa; NULL when diverged.
    m_error     REAL,
    wall_s      REAL    NOT NULL,
    steps       INTEGER NOT NULL,
    particles   INTEGER NOT NULL,
    -- The full solver report (JSON).
    report      TEXT    NOT NULL CHECK (json_valid(report)),
    created_at  INTEGER NOT NULL,
    current     INTEGER NOT NULL DEFAULT 1 CHECK (current IN (0, 1))
);

CREATE UNIQUE INDEX results_one_current ON results (job_id) WHERE current = 1;
CREATE INDEX results_job ON results (job_id, id);
