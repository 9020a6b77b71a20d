//! cspm-queue: a durable job queue for parameter sweeps, in SQLite (one machine) or
//! PostgreSQL (workers on many hosts), chosen by the database URL ([`Queue::open_url`]).
//!
//! A sweep is a list of jobs; each job carries opaque JSON (its grid `params` and the
//! fully resolved `scene`) and a content `hash`. Workers claim jobs with a lease, renew
//! it by heartbeat, and finish them with [`Queue::complete`] (which writes the result in
//! the same transaction), [`Queue::fail`] (retry with exponential backoff, or give up)
//! or [`Queue::mark_cancelled`]. Every write after the claim carries the attempt number
//! as a fencing token, so an attempt whose lease expired can never overwrite the work of
//! the attempt that replaced it. A job whose hash already has a result is finished at
//! submission by copying that result.
//!
//! The crate knows nothing of the solver: [`worker`] runs any [`Executor`].
//!
//! Modules:
//! - [`queue`] — opening the database (either backend) and the [`Queue`] handle.
//! - [`lifecycle`] — the writes (submit, claim, heartbeat, complete, fail, cancel, rerun, rescue).
//! - [`read`] — the queries (sweeps, results, jobs, metrics), on the reader pool.
//! - [`worker`] — the generic worker loop around an [`Executor`].
//! - [`types`] — statuses, inputs and read models.
//! - [`error`] — the typed error, [`QueueError`].

pub mod error;
pub mod lifecycle;
pub mod queue;
pub mod read;
pub mod types;
pub mod worker;

pub use error::{QueueError, Result};
pub use queue::{Backend, Queue, QueueOptions};
pub use types::{
    AttemptOutcome, AttemptRecord, Cancelled, Claimed, Heartbeat, JobDetail, JobStatus, NewJob,
    NewSweep, Outcome, ResultRow, ResultStatus, Select, StatusCounts, StoredResult, SweepCreated,
    SweepStatus, SweepSummary,
};
pub use worker::{
    run_sweep_to_completion, run_workers, ExecOutcome, Executor, JobContext, WorkerOptions,
    WorkerStats,
};
