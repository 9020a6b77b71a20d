//! Concurrency and the worker loop: exclusive claims, exactly-once completion, rescue,
//! cancellation seen by the executor, shutdown hand-back.

use std::collections::HashSet;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use cspm_queue::{
    run_sweep_to_completion, run_workers, AttemptOutcome, Executor, JobStatus, WorkerOptions,
};
use serde_json::json;
use tokio_util::sync::CancellationToken;

use super::support::{
    dx_of, expected_outcome, fast_workers, open_queue, plain_sweep, point, sweep_of, wait_until,
    FakeExecutor,
};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_claimers_never_hold_the_same_job_and_each_completes_once() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 40, "conc", 0))
        .await
        .unwrap();
    let held = Arc::new(Mutex::new(HashSet::new()));
    let completed = Arc::new(Mutex::new(Vec::new()));

    let mut tasks = Vec::new();
    for w in 0..4 {
        let (queue, held, completed) = (queue.clone(), held.clone(), completed.clone());
        tasks.push(tokio::spawn(async move {
            let worker = format!("claimer-{w}");
            while let Some(c) = queue.claim(&worker, Duration::from_secs(30)).await.unwrap() {
                assert!(
                    held.lock().unwrap().insert(c.job_id),
                    "job {} held twice",
                    c.job_id
                );
                tokio::time::sleep(Duration::from_millis(1)).await;
                held.lock().unwrap().remove(&c.job_id);
                queue
                    .complete(c.job_id, c.attempt, expected_outcome(&c.params))
                    .await
                    .unwrap();
                completed.lock().unwrap().push(c.job_id);
            }
        }));
    }
    for t in tasks {
        t.await.unwrap();
    }

    let completed = completed.lock().unwrap().clone();
    let unique: HashSet<_> = completed.iter().collect();
    assert_eq!(completed.len(), 40);
    assert_eq!(unique.len(), 40, "no job completed twice");
    let rows = queue.results(created.id).await.unwrap();
    assert!(rows
        .iter()
        .all(|r| r.status == JobStatus::Succeeded && r.attempt == 1));
    for row in &rows {
        assert_eq!(queue.result_history(row.job_id).await.unwrap().len(), 1);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn worker_pool_runs_every_job_exactly_once_with_results_from_the_executor() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 24, "pool", 0))
        .await
        .unwrap();
    let executor = FakeExecutor::with_work(Duration::from_millis(3));

    let status = run_sweep_to_completion(
        queue.clone(),
        executor.clone() as Arc<dyn Executor>,
        fast_workers(4),
        created.id,
        CancellationToken::new(),
    )
    .await
    .unwrap();

    assert_eq!(status.counts.succeeded, 24);
    assert_eq!(status.progress, 1.0);
    let runs = executor.runs_per_job();
    assert_eq!(runs.len(), 24);
    assert!(runs.values().all(|&n| n == 1), "{runs:?}");
    assert!(!*executor.overlap.lock().unwrap());
    let rows = queue.results(created.id).await.unwrap();
    for (i, row) in rows.iter().enumerate() {
        let dx = dx_of(i);
        assert_eq!(row.params["dx"], json!(dx));
        assert_eq!(row.l_error, Some(dx * dx));
        let expected = expected_outcome(&row.params);
        assert_eq!(row.probes, expected.probes);
        assert_eq!(
            (&row.shift, &row.samples),
            (&expected.shift, &expected.samples)
        );
        assert_eq!(row.particles, Some((1.0 / dx).round() as i64));
    }
    let workers: HashSet<String> = {
        let mut names = HashSet::new();
        for row in &rows {
            let job = queue.job(row.job_id).await.unwrap().unwrap();
            names.insert(job.attempts[0].worker.clone());
        }
        names
    };
    assert!(workers.iter().all(|w| w.starts_with("test-")));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_whose_worker_died_is_rescued_by_the_loop_and_finished_once() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 2, "died", 0))
        .await
        .unwrap();
    // A worker elsewhere claims with a short lease and is never heard of again.
    let dead = queue
        .claim("dead", Duration::from_millis(10))
        .await
        .unwrap()
        .unwrap();

    let executor = FakeExecutor::with_work(Duration::ZERO);
    let status = run_sweep_to_completion(
        queue.clone(),
        executor.clone() as Arc<dyn Executor>,
        fast_workers(2),
        created.id,
        CancellationToken::new(),
    )
    .await
    .unwrap();
    assert_eq!(status.counts.succeeded, 2);

    let job = queue.job(dead.job_id).await.unwrap().unwrap();
    let outcomes: Vec<_> = job.attempts.iter().map(|a| a.outcome).collect();
    assert_eq!(
        outcomes,
        [
            Some(AttemptOutcome::LeaseExpired),
            Some(AttemptOutcome::Succeeded)
        ]
    );
    assert_eq!(executor.runs_per_job()[&dead.job_id], 1);
    let history = queue.result_history(dead.job_id).await.unwrap();
    assert_eq!(history.len(), 1);
    assert_eq!(history[0].attempt, 2);
    let stale = queue
        .complete(dead.job_id, dead.attempt, expected_outcome(&dead.params))
        .await;
    assert!(matches!(stale, Err(cspm_queue::QueueError::Stale { .. })));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_running_job_raises_the_executors_flag() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let sweep = sweep_of(vec![
        point(0.01, Some("block"), "blocker"),
        point(0.02, None, "after"),
    ]);
    let created = queue.create_sweep(sweep).await.unwrap();
    let executor = FakeExecutor::with_work(Duration::ZERO);
    let shutdown = CancellationToken::new();
    let workers = tokio::spawn(run_workers(
        queue.clone(),
        executor.clone() as Arc<dyn Executor>,
        fast_workers(1),
        shutdown.clone(),
    ));

    let rows = queue.results(created.id).await.unwrap();
    let (blocker, after) = (rows[0].job_id, rows[1].job_id);
    wait_until("the blocking job runs", || async {
        queue.job(blocker).await.unwrap().unwrap().status == JobStatus::Running
    })
    .await;
    assert_eq!(
        queue.job(after).await.unwrap().unwrap().status,
        JobStatus::Queued,
        "one worker: the second job waits"
    );
    assert_eq!(queue.cancel_sweep(created.id).await.unwrap(), 2);
    assert_eq!(
        queue.job(after).await.unwrap().unwrap().status,
        JobStatus::Cancelled,
        "queued jobs are cancelled at once"
    );
    wait_until("the running job is cancelled", || async {
        queue.job(blocker).await.unwrap().unwrap().status == JobStatus::Cancelled
    })
    .await;
    assert!(executor.saw_cancel.lock().unwrap().contains(&blocker));
    let job = queue.job(blocker).await.unwrap().unwrap();
    assert_eq!(job.attempts[0].outcome, Some(AttemptOutcome::Cancelled));
    assert!(job.result.is_none());

    shutdown.cancel();
    let stats = workers.await.unwrap().unwrap();
    assert_eq!((stats.claimed, stats.cancelled), (1, 1));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn shutdown_hands_running_jobs_back_and_a_later_run_finishes_them() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let sweep = sweep_of(vec![point(0.01, Some("block"), "long")]);
    let created = queue.create_sweep(sweep).await.unwrap();
    let executor = FakeExecutor::with_work(Duration::ZERO);
    let shutdown = CancellationToken::new();
    let workers = tokio::spawn(run_workers(
        queue.clone(),
        executor.clone() as Arc<dyn Executor>,
        fast_workers(1),
        shutdown.clone(),
    ));
    let job_id = queue.results(created.id).await.unwrap()[0].job_id;
    wait_until("the job runs", || async {
        queue.job(job_id).await.unwrap().unwrap().status == JobStatus::Running
    })
    .await;

    shutdown.cancel();
    let stats = workers.await.unwrap().unwrap();
    assert_eq!(stats.handed_back, 1);
    assert!(executor.saw_cancel.lock().unwrap().contains(&job_id));
    let job = queue.job(job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Queued, "nothing is lost");
    assert_eq!(job.attempts[0].outcome, Some(AttemptOutcome::Shutdown));

    // The hand-back did not count as a failure: the job can still be claimed and run.
    let claimed = queue
        .claim("w", Duration::from_secs(5))
        .await
        .unwrap()
        .unwrap();
    assert_eq!((claimed.job_id, claimed.attempt), (job_id, 2));
    queue
        .complete(
            claimed.job_id,
            claimed.attempt,
            expected_outcome(&claimed.params),
        )
        .await
        .unwrap();
    let job = queue.job(job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Succeeded);
    assert_eq!(job.result.unwrap().attempt, 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_loop_retries_failures_keeps_divergence_and_stops_when_the_sweep_is_done() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let sweep = sweep_of(vec![
        point(0.01, None, "ok"),
        point(0.02, Some("retryable"), "flaky"),
        point(0.03, Some("diverge"), "div"),
        point(0.04, Some("fatal"), "fatal"),
    ]);
    let created = queue.create_sweep(sweep).await.unwrap();
    // Another sweep's job must not be touched by a run restricted to `created`.
    let other = queue
        .create_sweep(plain_sweep("other", 1, "other", 9))
        .await
        .unwrap();
    let executor = FakeExecutor::with_work(Duration::ZERO);
    let status = run_sweep_to_completion(
        queue.clone(),
        executor.clone() as Arc<dyn Executor>,
        fast_workers(2),
        created.id,
        CancellationToken::new(),
    )
    .await
    .unwrap();

    assert_eq!(status.counts.succeeded, 1);
    assert_eq!(status.counts.diverged, 1);
    assert_eq!(status.counts.failed, 2);
    let rows = queue.results(created.id).await.unwrap();
    let runs = executor.runs_per_job();
    assert_eq!(runs[&rows[1].job_id], 3, "retried up to max_attempts");
    assert_eq!(runs[&rows[2].job_id], 1, "divergence is not retried");
    assert_eq!(runs[&rows[3].job_id], 1, "non-retryable is not retried");
    let flaky = queue.job(rows[1].job_id).await.unwrap().unwrap();
    assert_eq!(
        flaky.last_error.as_deref(),
        Some("transient failure on attempt 3")
    );
    let other_sweep = queue.sweep(other.id).await.unwrap().unwrap();
    assert_eq!(other_sweep.counts.queued, 1, "other sweeps are left alone");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idle_workers_wake_when_a_sweep_is_created() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let executor = FakeExecutor::with_work(Duration::ZERO);
    let shutdown = CancellationToken::new();
    let opts = WorkerOptions {
        // Far longer than the test waits: only the notifier can wake the worker.
        poll: Duration::from_secs(60),
        ..fast_workers(1)
    };
    let workers = tokio::spawn(run_workers(
        queue.clone(),
        executor.clone() as Arc<dyn Executor>,
        opts,
        shutdown.clone(),
    ));
    tokio::time::sleep(Duration::from_millis(50)).await;
    let created = queue
        .create_sweep(plain_sweep("s", 1, "wake", 0))
        .await
        .unwrap();
    wait_until("the new job is done", || async {
        queue
            .sweep(created.id)
            .await
            .unwrap()
            .unwrap()
            .counts
            .succeeded
            == 1
    })
    .await;
    shutdown.cancel();
    assert_eq!(workers.await.unwrap().unwrap().succeeded, 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unusable_worker_options_are_refused() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let opts = WorkerOptions {
        heartbeat: Duration::from_secs(10),
        lease: Duration::from_secs(5),
        ..fast_workers(1)
    };
    let err = run_workers(
        queue,
        FakeExecutor::with_work(Duration::ZERO),
        opts,
        CancellationToken::new(),
    )
    .await
    .unwrap_err();
    assert!(matches!(err, cspm_queue::QueueError::InvalidOptions(_)));
}
