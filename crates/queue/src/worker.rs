//! The generic worker loop: N tasks that claim jobs, run them through an [`Executor`] on
//! blocking threads while heartbeating, and report the outcome to the queue.
//!
//! Cancellation is cooperative: the executor polls [`JobContext::cancel_flag`], which
//! the loop raises when a heartbeat says the job was cancelled or its lease was lost,
//! and when the worker is shutting down and the grace period has passed. On shutdown
//! workers stop claiming; a job that stops because of the shutdown is handed back to the
//! queue (`queued`, attempt outcome `shutdown`), so nothing is lost.

use std::future::Future;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Duration;

use tokio::task::JoinSet;
use tokio::time::{interval_at, sleep, sleep_until, Instant, MissedTickBehavior};
use tokio_util::sync::CancellationToken;
use tracing::Instrument;

use crate::error::{QueueError, Result};
use crate::queue::Queue;
use crate::types::{Claimed, JobStatus, NewJob, Outcome, ResultStatus, SweepStatus};

/// Runs one claimed job. Called on a blocking thread (inside the job's tracing span), so
/// it may compute for a long time; it should poll [`JobContext::cancel_flag`] now and
/// then and return [`ExecOutcome::Cancelled`] soon after it is raised.
pub trait Executor: Send + Sync + 'static {
    /// Runs `job` to the end, reporting progress through `ctx`.
    fn execute(&self, job: &Claimed, ctx: &JobContext) -> ExecOutcome;
}

/// What an [`Executor`] run ended with.
#[derive(Debug, Clone, PartialEq)]
pub enum ExecOutcome {
    /// The run produced a result (succeeded or diverged).
    Done(Outcome),
    /// The run produced a result, and these jobs follow it (queued in the same
    /// transaction, see [`Queue::complete_with_follow_ups`]).
    Chained {
        /// The result.
        outcome: Outcome,
        /// The next jobs of the chain.
        follow_ups: Vec<NewJob>,
    },
    /// The run stopped because the cancel flag was raised.
    Cancelled,
    /// The run failed without a result.
    Failed {
        /// What went wrong (kept as the job's `last_error`).
        error: String,
        /// Whether trying again may succeed (e.g. an I/O hiccup; not a bad scene).
        retryable: bool,
    },
}

/// What the running executor shares with the async side: a cancel flag it polls and a
/// progress value it sets.
#[derive(Debug, Default)]
pub struct JobContext {
    cancel: AtomicBool,
    /// Progress 0..1 as `f64` bits.
    progress: AtomicU64,
}

impl JobContext {
    /// A context with the flag down and progress 0.
    pub fn new() -> Self {
        Self::default()
    }

    /// The cancel flag: raised when the job should stop (cancelled, lease lost, shutdown).
    pub fn cancel_flag(&self) -> &AtomicBool {
        &self.cancel
    }

    /// Whether the cancel flag is raised.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Raises the cancel flag.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Records that `step` of `steps` are done; sent with the next heartbeat.
    pub fn set_progress(&self, step: u64, steps: u64) {
        let fraction = if steps == 0 {
            0.0
        } else {
            (step as f64 / steps as f64).clamp(0.0, 1.0)
        };
        self.progress.store(fraction.to_bits(), Ordering::Relaxed);
    }

    /// The last recorded progress, 0..1.
    pub fn progress(&self) -> f64 {
        f64::from_bits(self.progress.load(Ordering::Relaxed))
    }
}

/// How the worker loop runs.
#[derive(Debug, Clone, PartialEq)]
pub struct WorkerOptions {
    /// Number of concurrent workers (jobs running at once). Default: available cores.
    pub workers: usize,
    /// Lease granted at claim and renewed by each heartbeat. Default 30 s.
    pub lease: Duration,
    /// Heartbeat interval; must be shorter than `lease`. Default 2 s.
    pub heartbeat: Duration,
    /// How often an idle worker looks for work (it also wakes on
    /// [`Queue::notifier`]). Default 250 ms.
    pub poll: Duration,
    /// Worker ids are `{worker_id_prefix}-{n}`. Default `cspm-{pid}`.
    pub worker_id_prefix: String,
    /// After shutdown is requested, how long running jobs may keep going before their
    /// cancel flag is raised, and then how long the loop waits for the executor to stop
    /// before handing the job back anyway. Default 5 s.
    pub shutdown_grace: Duration,
    /// How often expired leases are rescued. Default 15 s.
    pub rescue_every: Duration,
    /// Claim only jobs of this sweep (`None`: any sweep). Default `None`.
    pub only_sweep: Option<i64>,
}

impl Default for WorkerOptions {
    fn default() -> Self {
        WorkerOptions {
            workers: std::thread::available_parallelism().map_or(1, |n| n.get()),
            // The same as config/default.toml's [workers], which the binary reads.
            lease: Duration::from_secs(30),
            heartbeat: Duration::from_secs(2),
            poll: Duration::from_millis(250),
            worker_id_prefix: format!("cspm-{}", std::process::id()),
            shutdown_grace: Duration::from_secs(5),
            rescue_every: Duration::from_secs(15),
            only_sweep: None,
        }
    }
}

impl WorkerOptions {
    fn validate(&self) -> Result<()> {
        let problem = if self.workers == 0 {
            Some("workers must be at least 1")
        } else if self.heartbeat.is_zero() || self.heartbeat >= self.lease {
            Some("heartbeat must be non-zero and shorter than lease")
        } else if self.poll.is_zero() || self.rescue_every.is_zero() {
            Some("poll and rescue_every must be non-zero")
        } else {
            None
        };
        match problem {
            Some(p) => Err(QueueError::InvalidOptions(p.into())),
            None => Ok(()),
        }
    }
}

/// What the workers did, summed over all of them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WorkerStats {
    /// Jobs claimed.
    pub claimed: u64,
    /// Completed with a succeeded result.
    pub succeeded: u64,
    /// Completed with a diverged result.
    pub diverged: u64,
    /// Failed and queued again for a retry.
    pub retried: u64,
    /// Failed for good.
    pub failed: u64,
    /// Stopped by a cancel request.
    pub cancelled: u64,
    /// Handed back to the queue at shutdown.
    pub handed_back: u64,
    /// Outcomes refused because the attempt had lost its lease.
    pub stale: u64,
}

impl WorkerStats {
    fn merge(&mut self, other: WorkerStats) {
        self.claimed += other.claimed;
        self.succeeded += other.succeeded;
        self.diverged += other.diverged;
        self.retried += other.retried;
        self.failed += other.failed;
        self.cancelled += other.cancelled;
        self.handed_back += other.handed_back;
        self.stale += other.stale;
    }
}

/// Runs `opts.workers` workers until `shutdown` is cancelled, plus a task that rescues
/// expired leases every `opts.rescue_every`. Returns when every worker has stopped (jobs
/// still running at shutdown are finished or handed back first).
pub async fn run_workers(
    queue: Queue,
    executor: Arc<dyn Executor>,
    opts: WorkerOptions,
    shutdown: CancellationToken,
) -> Result<WorkerStats> {
    opts.validate()?;
    let opts = Arc::new(opts);
    let rescuer = tokio::spawn(rescue_loop(
        queue.clone(),
        opts.rescue_every,
        shutdown.clone(),
    ));
    let mut set = JoinSet::new();
    for n in 0..opts.workers {
        let worker = format!("{}-{n}", opts.worker_id_prefix);
        let span = tracing::info_span!("worker", worker = %worker);
        set.spawn(
            worker_loop(
                queue.clone(),
                Arc::clone(&executor),
                Arc::clone(&opts),
                worker,
                shutdown.clone(),
            )
            .instrument(span),
        );
    }
    let mut stats = WorkerStats::default();
    while let Some(joined) = set.join_next().await {
        match joined {
            Ok(s) => stats.merge(s),
            Err(e) => tracing::error!(error = %e, "worker task ended abnormally"),
        }
    }
    // The workers only return once shutdown was requested, so the rescuer stops too.
    shutdown.cancel();
    if let Err(e) = rescuer.await {
        tracing::error!(error = %e, "rescue task ended abnormally");
    }
    Ok(stats)
}

/// Runs workers (as [`run_workers`], claiming only from `sweep_id`) until the sweep has
/// no job queued or running, or `shutdown` is cancelled; then stops them and returns the
/// sweep's final status. Used by `cspm sweep run` to process one sweep in-process.
pub async fn run_sweep_to_completion(
    queue: Queue,
    executor: Arc<dyn Executor>,
    opts: WorkerOptions,
    sweep_id: i64,
    shutdown: CancellationToken,
) -> Result<SweepStatus> {
    let opts = WorkerOptions {
        only_sweep: Some(sweep_id),
        ..opts
    };
    opts.validate()?;
    let not_found = || QueueError::NotFound {
        kind: "sweep",
        id: sweep_id,
    };
    queue.sweep(sweep_id).await?.ok_or_else(not_found)?;
    let poll = opts.poll;
    let stop_workers = shutdown.child_token();
    let workers = tokio::spawn(run_workers(
        queue.clone(),
        executor,
        opts,
        stop_workers.clone(),
    ));
    let watched = async {
        loop {
            let status = queue.sweep(sweep_id).await?.ok_or_else(not_found)?;
            if status.counts.is_idle() {
                return Ok::<_, QueueError>(());
            }
            tokio::select! {
                _ = shutdown.cancelled() => return Ok(()),
                _ = sleep(poll) => {}
            }
        }
    }
    .await;
    stop_workers.cancel();
    let stats = match workers.await {
        Ok(stats) => stats?,
        Err(e) => return Err(QueueError::WorkerPanicked(e.to_string())),
    };
    watched?;
    tracing::info!(sweep_id, ?stats, "sweep run stopped");
    queue.sweep(sweep_id).await?.ok_or_else(not_found)
}

async fn rescue_loop(queue: Queue, every: Duration, shutdown: CancellationToken) {
    loop {
        match queue.rescue_expired().await {
            Ok(0) => {}
            Ok(n) => tracing::info!(rescued = n, "rescued jobs with expired leases"),
            Err(e) => tracing::warn!(error = %e, "rescue failed"),
        }
        tokio::select! {
            _ = shutdown.cancelled() => return,
            _ = sleep(every) => {}
        }
    }
}

async fn worker_loop(
    queue: Queue,
    executor: Arc<dyn Executor>,
    opts: Arc<WorkerOptions>,
    worker: String,
    shutdown: CancellationToken,
) -> WorkerStats {
    let mut stats = WorkerStats::default();
    let notify = queue.notifier();
    while !shutdown.is_cancelled() {
        // Register for wake-ups before looking, so a sweep created between an empty
        // claim and the wait is not missed.
        let notified = notify.notified();
        tokio::pin!(notified);
        notified.as_mut().enable();

        match queue.claim_next(&worker, opts.lease, opts.only_sweep).await {
            Ok(Some(job)) => {
                stats.claimed += 1;
                run_job(&queue, &executor, &opts, job, &shutdown, &mut stats).await;
                continue;
            }
            Ok(None) => {}
            Err(e) => tracing::warn!(error = %e, "claim failed"),
        }
        tokio::select! {
            _ = shutdown.cancelled() => break,
            _ = &mut notified => {}
            _ = sleep(opts.poll) => {}
        }
    }
    stats
}

/// Why the loop raised the cancel flag.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StopReason {
    CancelRequested,
    LeaseLost,
    Shutdown,
}

async fn run_job(
    queue: &Queue,
    executor: &Arc<dyn Executor>,
    opts: &WorkerOptions,
    job: Claimed,
    shutdown: &CancellationToken,
    stats: &mut WorkerStats,
) {
    let (job_id, attempt) = (job.job_id, job.attempt);
    let span = tracing::info_span!("job", job_id, sweep_id = job.sweep_id, attempt);
    let ctx = Arc::new(JobContext::new());
    let mut handle = {
        let span = span.clone();
        let executor = Arc::clone(executor);
        let ctx = Arc::clone(&ctx);
        tokio::task::spawn_blocking(move || span.in_scope(|| executor.execute(&job, &ctx)))
    };

    async {
        tracing::info!("job started");
        let mut ticker = interval_at(Instant::now() + opts.heartbeat, opts.heartbeat);
        ticker.set_missed_tick_behavior(MissedTickBehavior::Delay);
        let far = Instant::now() + Duration::from_secs(86_400 * 365);
        let mut reason: Option<StopReason> = None;
        let mut raise_flag_at: Option<Instant> = None;
        let mut abandon_at: Option<Instant> = None;

        let finished = loop {
            tokio::select! {
                joined = &mut handle => break Some(joined),
                _ = ticker.tick() => {
                    match queue.heartbeat(job_id, attempt, ctx.progress()).await {
                        Ok(hb) if !hb.held => {
                            tracing::warn!("lease lost; stopping the run");
                            reason.get_or_insert(StopReason::LeaseLost);
                            ctx.cancel();
                        }
                        Ok(hb) if hb.cancel_requested => {
                            if !ctx.is_cancelled() {
                                tracing::info!("cancel requested; stopping the run");
                            }
                            reason.get_or_insert(StopReason::CancelRequested);
                            ctx.cancel();
                        }
                        Ok(_) => {}
                        Err(e) => tracing::warn!(error = %e, "heartbeat failed"),
                    }
                }
                _ = shutdown.cancelled(), if raise_flag_at.is_none() => {
                    raise_flag_at = Some(Instant::now() + opts.shutdown_grace);
                }
                _ = sleep_until(raise_flag_at.unwrap_or(far)), if raise_flag_at.is_some() && abandon_at.is_none() => {
                    tracing::info!("shutting down; stopping the run");
                    reason.get_or_insert(StopReason::Shutdown);
                    ctx.cancel();
                    abandon_at = Some(Instant::now() + opts.shutdown_grace);
                }
                _ = sleep_until(abandon_at.unwrap_or(far)), if abandon_at.is_some() => {
                    break None;
                }
            }
        };

        match finished {
            None => {
                tracing::warn!("executor ignored the cancel flag; handing the job back");
                record_release(queue, job_id, attempt, stats).await;
            }
            Some(Err(join_error)) => {
                let error = format!("executor panicked: {join_error}");
                tracing::error!(%error);
                record_fail(queue, job_id, attempt, &error, false, stats).await;
            }
            Some(Ok(done @ (ExecOutcome::Done(_) | ExecOutcome::Chained { .. }))) => {
                let (outcome, follow_ups) = match done {
                    ExecOutcome::Chained {
                        outcome,
                        follow_ups,
                    } => (outcome, follow_ups),
                    ExecOutcome::Done(outcome) => (outcome, Vec::new()),
                    _ => unreachable!("matched above"),
                };
                let status = outcome.status;
                match write_with_retry(|| {
                    queue.complete_with_follow_ups(
                        job_id,
                        attempt,
                        outcome.clone(),
                        follow_ups.clone(),
                    )
                })
                .await
                {
                    Ok(queued) => {
                        tracing::info!(status = status.as_str(), follow_ups = queued, "job finished");
                        match status {
                            ResultStatus::Succeeded => stats.succeeded += 1,
                            ResultStatus::Diverged => stats.diverged += 1,
                        }
                    }
                    Err(e) => note_write_error(e, "complete", stats),
                }
            }
            Some(Ok(ExecOutcome::Failed { error, retryable })) => {
                record_fail(queue, job_id, attempt, &error, retryable, stats).await;
            }
            Some(Ok(ExecOutcome::Cancelled)) => match reason {
                Some(StopReason::CancelRequested) => {
                    match write_with_retry(|| queue.mark_cancelled(job_id, attempt)).await {
                        Ok(()) => {
                            tracing::info!("job cancelled");
                            stats.cancelled += 1;
                        }
                        Err(e) => note_write_error(e, "mark_cancelled", stats),
                    }
                }
                Some(StopReason::Shutdown) => record_release(queue, job_id, attempt, stats).await,
                Some(StopReason::LeaseLost) => stats.stale += 1,
                None => {
                    let error = "executor returned Cancelled without a cancel request";
                    record_fail(queue, job_id, attempt, error, true, stats).await;
                }
            },
        }
    }
    .instrument(span)
    .await;
}

async fn record_fail(
    queue: &Queue,
    job_id: i64,
    attempt: i64,
    error: &str,
    retryable: bool,
    stats: &mut WorkerStats,
) {
    match write_with_retry(|| queue.fail(job_id, attempt, error, retryable)).await {
        Ok(JobStatus::Queued) => {
            tracing::warn!(error, "job failed; will retry");
            stats.retried += 1;
        }
        Ok(JobStatus::Cancelled) => stats.cancelled += 1,
        Ok(_) => {
            tracing::warn!(error, "job failed");
            stats.failed += 1;
        }
        Err(e) => note_write_error(e, "fail", stats),
    }
}

async fn record_release(queue: &Queue, job_id: i64, attempt: i64, stats: &mut WorkerStats) {
    match write_with_retry(|| queue.release(job_id, attempt)).await {
        Ok(JobStatus::Cancelled) => stats.cancelled += 1,
        Ok(_) => {
            tracing::info!("job handed back to the queue");
            stats.handed_back += 1;
        }
        Err(e) => note_write_error(e, "release", stats),
    }
}

fn note_write_error(error: QueueError, what: &str, stats: &mut WorkerStats) {
    match error {
        QueueError::Stale { .. } => {
            tracing::warn!(what, "attempt lost its lease; outcome dropped");
            stats.stale += 1;
        }
        other => tracing::error!(what, error = %other, "could not record the outcome"),
    }
}

/// Retries a write a few times on database errors (e.g. busy past the timeout); fencing
/// errors are returned at once.
async fn write_with_retry<T, F, Fut>(mut write: F) -> Result<T>
where
    F: FnMut() -> Fut,
    Fut: Future<Output = Result<T>>,
{
    const TRIES: u32 = 5;
    let mut delay = Duration::from_millis(100);
    for _ in 1..TRIES {
        match write().await {
            Err(QueueError::Database(e)) => {
                tracing::warn!(error = %e, "write failed; retrying");
                sleep(delay).await;
                delay *= 2;
            }
            other => return other,
        }
    }
    write().await
}
