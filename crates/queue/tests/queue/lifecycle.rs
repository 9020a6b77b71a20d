//! The job lifecycle driven by hand: claim, heartbeat, complete, fail, rescue, cancel,
//! rerun and reuse, with fencing.

use std::time::Duration;

use cspm_queue::{
    AttemptOutcome, JobStatus, NewSweep, Outcome, QueueError, QueueOptions, ResultStatus, Select,
};
use serde_json::json;

use super::support::{
    claim_eventually, expected_outcome, open_queue, open_queue_with, plain_sweep, point, sweep_of,
    test_options,
};

const LEASE: Duration = Duration::from_secs(30);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn complete_writes_the_result_and_finishes_the_attempt() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 1, "c", 0))
        .await
        .unwrap();
    assert_eq!((created.jobs, created.reused), (1, 0));

    let claimed = queue.claim("w1", LEASE).await.unwrap().unwrap();
    assert_eq!(claimed.attempt, 1);
    assert_eq!(claimed.params["dx"], json!(0.01));
    assert_eq!(claimed.scene["numerics"]["dx"], json!(0.01));
    assert!(
        queue.claim("w2", LEASE).await.unwrap().is_none(),
        "only one job"
    );

    let outcome = expected_outcome(&claimed.params);
    queue
        .complete(claimed.job_id, claimed.attempt, outcome.clone())
        .await
        .unwrap();

    let job = queue.job(claimed.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Succeeded);
    assert_eq!(job.progress, 1.0);
    assert_eq!(job.lease_owner, None);
    assert_eq!(job.attempts.len(), 1);
    assert_eq!(job.attempts[0].worker, "w1");
    assert_eq!(job.attempts[0].outcome, Some(AttemptOutcome::Succeeded));
    assert!(job.attempts[0].finished_at.is_some());
    let result = job.result.expect("current result");
    assert_eq!(result.status, ResultStatus::Succeeded);
    assert_eq!(result.l_error, outcome.l_error);
    assert_eq!(result.steps, outcome.steps);
    assert_eq!(result.report, outcome.report);
    assert!(result.current);

    // A second complete of the same attempt is refused: the job is no longer running.
    let again = queue
        .complete(claimed.job_id, claimed.attempt, outcome)
        .await;
    assert!(matches!(again, Err(QueueError::Stale { .. })), "{again:?}");
    assert_eq!(queue.result_history(claimed.job_id).await.unwrap().len(), 1);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn expired_lease_is_rescued_then_finished_once_and_the_old_attempt_is_stale() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    queue
        .create_sweep(plain_sweep("s", 1, "lease", 0))
        .await
        .unwrap();

    // A worker claims with a tiny lease and never completes.
    let lost = queue
        .claim("dead-worker", Duration::from_millis(5))
        .await
        .unwrap()
        .unwrap();
    tokio::time::sleep(Duration::from_millis(30)).await;
    assert_eq!(queue.rescue_expired().await.unwrap(), 1);
    assert_eq!(
        queue.rescue_expired().await.unwrap(),
        0,
        "rescued only once"
    );

    let job = queue.job(lost.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Queued);
    assert_eq!(job.attempts[0].outcome, Some(AttemptOutcome::LeaseExpired));
    assert!(job.last_error.as_deref().unwrap().contains("lease expired"));

    // The dead attempt wakes up: every fenced write is refused and writes nothing.
    let hb = queue
        .heartbeat(lost.job_id, lost.attempt, 0.5)
        .await
        .unwrap();
    assert!(!hb.held);
    let stale = queue
        .complete(lost.job_id, lost.attempt, expected_outcome(&lost.params))
        .await;
    assert!(
        matches!(stale, Err(QueueError::Stale { job_id, attempt }) if job_id == lost.job_id && attempt == 1)
    );
    assert!(queue.result_history(lost.job_id).await.unwrap().is_empty());

    // After the backoff another worker claims it as attempt 2 and finishes it.
    let second = claim_eventually(&queue, "live-worker").await;
    assert_eq!((second.job_id, second.attempt), (lost.job_id, 2));
    let late = queue
        .complete(lost.job_id, lost.attempt, expected_outcome(&lost.params))
        .await;
    assert!(
        matches!(late, Err(QueueError::Stale { .. })),
        "attempt 1 stays fenced out"
    );
    queue
        .complete(
            second.job_id,
            second.attempt,
            expected_outcome(&second.params),
        )
        .await
        .unwrap();

    let history = queue.result_history(lost.job_id).await.unwrap();
    assert_eq!(history.len(), 1, "finished exactly once");
    assert_eq!(history[0].attempt, 2);
    let job = queue.job(lost.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Succeeded);
    let outcomes: Vec<_> = job.attempts.iter().map(|a| a.outcome).collect();
    assert_eq!(
        outcomes,
        [
            Some(AttemptOutcome::LeaseExpired),
            Some(AttemptOutcome::Succeeded)
        ]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn expired_lease_on_the_last_attempt_fails_the_job() {
    let options = QueueOptions {
        max_attempts: 1,
        ..test_options()
    };
    let Some((_db, queue)) = open_queue_with(options).await else {
        return;
    };
    queue
        .create_sweep(plain_sweep("s", 1, "last", 0))
        .await
        .unwrap();
    let lost = queue
        .claim("w", Duration::from_millis(1))
        .await
        .unwrap()
        .unwrap();
    tokio::time::sleep(Duration::from_millis(20)).await;
    assert_eq!(queue.rescue_expired().await.unwrap(), 1);
    let job = queue.job(lost.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Failed);
    assert!(job.last_error.unwrap().contains("lease expired"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn heartbeat_extends_the_lease_records_progress_and_reports_cancel() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    queue
        .create_sweep(plain_sweep("s", 1, "hb", 0))
        .await
        .unwrap();
    let claimed = queue
        .claim("w", Duration::from_millis(300))
        .await
        .unwrap()
        .unwrap();
    let before = queue.job(claimed.job_id).await.unwrap().unwrap();

    tokio::time::sleep(Duration::from_millis(20)).await;
    let hb = queue
        .heartbeat(claimed.job_id, claimed.attempt, 0.25)
        .await
        .unwrap();
    assert!(hb.held && !hb.cancel_requested && !hb.should_stop());
    let after = queue.job(claimed.job_id).await.unwrap().unwrap();
    assert!(after.lease_expires_at.unwrap() > before.lease_expires_at.unwrap());
    assert_eq!(after.progress, 0.25);

    // Progress is clamped to 0..1.
    queue
        .heartbeat(claimed.job_id, claimed.attempt, 7.0)
        .await
        .unwrap();
    assert_eq!(
        queue.job(claimed.job_id).await.unwrap().unwrap().progress,
        1.0
    );

    // A wrong attempt number does not hold the lease.
    let wrong = queue
        .heartbeat(claimed.job_id, claimed.attempt + 1, 0.5)
        .await
        .unwrap();
    assert!(!wrong.held && wrong.should_stop());

    assert!(queue.cancel_job(claimed.job_id).await.unwrap());
    let hb = queue
        .heartbeat(claimed.job_id, claimed.attempt, 0.5)
        .await
        .unwrap();
    assert!(hb.held && hb.cancel_requested);
    queue
        .mark_cancelled(claimed.job_id, claimed.attempt)
        .await
        .unwrap();
    let job = queue.job(claimed.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Cancelled);
    assert_eq!(job.attempts[0].outcome, Some(AttemptOutcome::Cancelled));
    assert!(
        !queue.cancel_job(claimed.job_id).await.unwrap(),
        "already finished"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn retryable_failures_back_off_exponentially_then_fail_keeping_the_error() {
    let options = QueueOptions {
        max_attempts: 3,
        retry_backoff: Duration::from_millis(150),
        ..test_options()
    };
    let Some((_db, queue)) = open_queue_with(options).await else {
        return;
    };
    queue
        .create_sweep(plain_sweep("s", 1, "retry", 0))
        .await
        .unwrap();

    let mut backoffs = Vec::new();
    for attempt in 1..=3 {
        let claimed = claim_eventually(&queue, "w").await;
        assert_eq!(claimed.attempt, attempt);
        let error = format!("boom {attempt}");
        let status = queue
            .fail(claimed.job_id, claimed.attempt, &error, true)
            .await
            .unwrap();
        let job = queue.job(claimed.job_id).await.unwrap().unwrap();
        assert_eq!(job.last_error.as_deref(), Some(error.as_str()));
        if attempt < 3 {
            assert_eq!(status, JobStatus::Queued);
            backoffs.push(job.not_before - job.updated_at);
            assert!(
                queue.claim("w", LEASE).await.unwrap().is_none(),
                "not claimable during the backoff"
            );
        } else {
            assert_eq!(status, JobStatus::Failed, "out of attempts");
            assert_eq!(job.status, JobStatus::Failed);
            let outcomes: Vec<_> = job.attempts.iter().map(|a| a.outcome.unwrap()).collect();
            assert_eq!(
                outcomes,
                [
                    AttemptOutcome::Error,
                    AttemptOutcome::Error,
                    AttemptOutcome::Failed
                ]
            );
            assert_eq!(job.attempts[2].error.as_deref(), Some("boom 3"));
        }
    }
    assert_eq!(
        backoffs,
        [150, 300],
        "exponential backoff from the configured base"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_non_retryable_failure_fails_at_once() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    queue
        .create_sweep(plain_sweep("s", 1, "fatal", 0))
        .await
        .unwrap();
    let claimed = queue.claim("w", LEASE).await.unwrap().unwrap();
    let status = queue
        .fail(claimed.job_id, claimed.attempt, "bad scene", false)
        .await
        .unwrap();
    assert_eq!(status, JobStatus::Failed);
    assert_eq!(
        queue
            .job(claimed.job_id)
            .await
            .unwrap()
            .unwrap()
            .last_error
            .as_deref(),
        Some("bad scene")
    );
    let again = queue.fail(claimed.job_id, claimed.attempt, "x", true).await;
    assert!(matches!(again, Err(QueueError::Stale { .. })));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_diverged_outcome_is_a_result_and_is_not_retried() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 1, "div", 0))
        .await
        .unwrap();
    let claimed = queue.claim("w", LEASE).await.unwrap().unwrap();
    let outcome = Outcome {
        status: ResultStatus::Diverged,
        l_error: Some(f64::NAN),
        m_error: None,
        ..expected_outcome(&claimed.params)
    };
    queue
        .complete(claimed.job_id, claimed.attempt, outcome)
        .await
        .unwrap();
    assert!(queue.claim("w", LEASE).await.unwrap().is_none(), "no retry");

    let rows = queue.results(created.id).await.unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].status, JobStatus::Diverged);
    assert_eq!(rows[0].l_error, None, "NaN is stored as null");
    assert_eq!(rows[0].attempt, 1);
    let sweep = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!(sweep.counts.diverged, 1);
    assert_eq!(sweep.progress, 1.0);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_are_reused_by_hash_across_sweeps_but_failures_are_not() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let first = NewSweep {
        plan: None,
        max_jobs: None,
        name: "first".into(),
        spec: json!({ "n": 1 }),
        priority: 0,
        jobs: vec![
            point(0.01, None, "h-ok"),
            point(0.02, Some("diverge"), "h-div"),
            point(0.03, Some("fatal"), "h-fail"),
        ],
    };
    let first = queue.create_sweep(first).await.unwrap();
    assert_eq!(first.reused, 0);
    let mut first_jobs = Vec::new();
    while let Some(c) = queue.claim("w", LEASE).await.unwrap() {
        first_jobs.push(c.job_id);
        match c.params["behaviour"].as_str() {
            Some("fatal") => {
                queue.fail(c.job_id, c.attempt, "bad", false).await.unwrap();
            }
            Some("diverge") => {
                let outcome = Outcome {
                    status: ResultStatus::Diverged,
                    l_error: None,
                    m_error: None,
                    ..expected_outcome(&c.params)
                };
                queue.complete(c.job_id, c.attempt, outcome).await.unwrap();
            }
            _ => queue
                .complete(c.job_id, c.attempt, expected_outcome(&c.params))
                .await
                .unwrap(),
        }
    }
    assert_eq!(first_jobs.len(), 3);

    let second = NewSweep {
        plan: None,
        max_jobs: None,
        name: "second".into(),
        spec: json!({ "n": 2 }),
        priority: 0,
        jobs: vec![
            point(0.03, Some("fatal"), "h-fail"),
            point(0.01, None, "h-ok"),
            point(0.02, Some("diverge"), "h-div"),
            point(0.04, None, "h-new"),
        ],
    };
    let second = queue.create_sweep(second).await.unwrap();
    assert_eq!((second.jobs, second.reused), (4, 2));
    assert_eq!(
        queue.queue_depth().await.unwrap(),
        2,
        "the failed and the new point"
    );

    let rows = queue.results(second.id).await.unwrap();
    let statuses: Vec<_> = rows.iter().map(|r| r.status).collect();
    assert_eq!(
        statuses,
        [
            JobStatus::Queued,
            JobStatus::Succeeded,
            JobStatus::Diverged,
            JobStatus::Queued
        ]
    );
    let reused: Vec<_> = rows.iter().map(|r| r.reused).collect();
    assert_eq!(reused, [false, true, true, false]);
    assert_eq!(rows[1].l_error, Some(0.01 * 0.01));
    assert_eq!(
        rows[1].probes,
        Some(json!([{ "x": 0.01, "t": 0.1, "p": 0.01 * 3.0 }])),
        "a reused result keeps the run's probes"
    );
    assert_eq!(
        (rows[1].shift, rows[1].samples.clone()),
        (
            Some(-0.01 * 0.01),
            Some(json!({"t": [0.1], "x": [0.0, 1.0], "p": [[0.01, 0.02]]}))
        ),
        "and its shift and samples"
    );
    // A reused row names the attempt that computed it, of the job it came from (it
    // said `attempt: 0` before, which read as a result no attempt produced).
    assert_eq!(rows[1].attempt, 1, "attempt 1 of the job it came from");
    assert_eq!(rows[1].reused_from, Some(first_jobs[0]));
    assert_eq!(
        (rows[0].attempt, rows[0].reused_from),
        (0, None),
        "not yet claimed"
    );

    let copy = queue.job(rows[1].job_id).await.unwrap().unwrap();
    assert_eq!(copy.reused_from, Some(first_jobs[0]));
    assert!(copy.attempts.is_empty(), "the copy's own job never ran");
    assert_eq!(copy.attempt, 0);
    let original = queue.job(first_jobs[0]).await.unwrap().unwrap();
    let (copied, from) = (copy.result.unwrap(), original.result.unwrap());
    assert_ne!(copied.id, from.id, "a new result row");
    assert_eq!(copied.report, from.report);
    assert_eq!(copied.steps, from.steps);
    assert!(copied.current);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancel_cancels_queued_jobs_at_once_and_flags_running_ones() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 3, "cancel", 0))
        .await
        .unwrap();
    let running = queue.claim("w", LEASE).await.unwrap().unwrap();

    assert_eq!(queue.cancel_sweep(created.id).await.unwrap(), 3);
    let sweep = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!((sweep.counts.cancelled, sweep.counts.running), (2, 1));
    assert!(queue.claim("w2", LEASE).await.unwrap().is_none());
    assert!(
        queue
            .job(running.job_id)
            .await
            .unwrap()
            .unwrap()
            .cancel_requested
    );
    assert_eq!(
        queue.cancel_sweep(created.id).await.unwrap(),
        0,
        "nothing left to cancel"
    );

    let hb = queue
        .heartbeat(running.job_id, running.attempt, 0.1)
        .await
        .unwrap();
    assert!(hb.cancel_requested);
    queue
        .mark_cancelled(running.job_id, running.attempt)
        .await
        .unwrap();
    let sweep = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!(sweep.counts.cancelled, 3);
    assert!(sweep.counts.is_idle());

    assert!(matches!(
        queue.cancel_sweep(9999).await,
        Err(QueueError::NotFound {
            kind: "sweep",
            id: 9999
        })
    ));
    assert!(matches!(
        queue.cancel_job(9999).await,
        Err(QueueError::NotFound { kind: "job", .. })
    ));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rerun_queues_selected_jobs_again_and_keeps_history() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let sweep = sweep_of(vec![
        point(0.01, None, "r-ok"),
        point(0.02, Some("fatal"), "r-fail"),
        point(0.03, None, "r-running"),
    ]);
    let created = queue.create_sweep(sweep).await.unwrap();
    let ok = queue.claim("w", LEASE).await.unwrap().unwrap();
    queue
        .complete(ok.job_id, ok.attempt, expected_outcome(&ok.params))
        .await
        .unwrap();
    let bad = queue.claim("w", LEASE).await.unwrap().unwrap();
    queue
        .fail(bad.job_id, bad.attempt, "bad", false)
        .await
        .unwrap();
    let still_running = queue.claim("w", LEASE).await.unwrap().unwrap();

    // Failed only: the succeeded and the running job are left alone.
    assert_eq!(queue.rerun(created.id, Select::Failed).await.unwrap(), 1);
    assert_eq!(queue.rerun(created.id, Select::Diverged).await.unwrap(), 0);
    let bad_job = queue.job(bad.job_id).await.unwrap().unwrap();
    assert_eq!(bad_job.status, JobStatus::Queued);
    assert_eq!(bad_job.last_error, None);
    assert_eq!(
        queue
            .job(still_running.job_id)
            .await
            .unwrap()
            .unwrap()
            .status,
        JobStatus::Running
    );

    // All: the succeeded job runs again; its old result stays current until the new lands.
    assert_eq!(queue.rerun(created.id, Select::All).await.unwrap(), 1);
    let rows = queue.results(created.id).await.unwrap();
    assert_eq!(rows[0].status, JobStatus::Queued);
    assert_eq!(
        rows[0].l_error,
        Some(0.01 * 0.01),
        "previous result still shown"
    );

    let again = queue.claim("w", LEASE).await.unwrap().unwrap();
    assert_eq!((again.job_id, again.attempt), (ok.job_id, 2));
    let new_outcome = Outcome {
        l_error: Some(0.5),
        ..expected_outcome(&again.params)
    };
    queue
        .complete(again.job_id, again.attempt, new_outcome)
        .await
        .unwrap();

    let history = queue.result_history(ok.job_id).await.unwrap();
    assert_eq!(history.len(), 2);
    assert_eq!((history[0].attempt, history[0].current), (1, false));
    assert_eq!((history[1].attempt, history[1].current), (2, true));
    let job = queue.job(ok.job_id).await.unwrap().unwrap();
    assert_eq!(job.attempts.len(), 2);
    assert_eq!(job.result.unwrap().l_error, Some(0.5));

    assert!(matches!(
        queue.rerun(424242, Select::All).await,
        Err(QueueError::NotFound { .. })
    ));
}

/// `rerun` is one statement for every selection: `Select::Diverged` queues the
/// diverged jobs again, not the failed or succeeded ones.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn rerun_of_diverged_queues_only_the_diverged_jobs() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 3, "rd", 0))
        .await
        .unwrap();
    let diverged = queue.claim("w", LEASE).await.unwrap().unwrap();
    let outcome = Outcome {
        status: ResultStatus::Diverged,
        l_error: None,
        m_error: None,
        ..expected_outcome(&diverged.params)
    };
    queue
        .complete(diverged.job_id, diverged.attempt, outcome)
        .await
        .unwrap();
    let failed = queue.claim("w", LEASE).await.unwrap().unwrap();
    queue
        .fail(failed.job_id, failed.attempt, "bad", false)
        .await
        .unwrap();
    let ok = queue.claim("w", LEASE).await.unwrap().unwrap();
    queue
        .complete(ok.job_id, ok.attempt, expected_outcome(&ok.params))
        .await
        .unwrap();

    assert_eq!(queue.rerun(created.id, Select::Diverged).await.unwrap(), 1);
    let status = |id| {
        let queue = queue.clone();
        async move { queue.job(id).await.unwrap().unwrap().status }
    };
    assert_eq!(status(diverged.job_id).await, JobStatus::Queued);
    assert_eq!(status(failed.job_id).await, JobStatus::Failed);
    assert_eq!(status(ok.job_id).await, JobStatus::Succeeded);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn higher_priority_sweeps_are_claimed_first_then_older_sweeps_in_order() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let low = queue
        .create_sweep(plain_sweep("low", 2, "low", 0))
        .await
        .unwrap();
    let low_too = queue
        .create_sweep(plain_sweep("low2", 1, "low2", 0))
        .await
        .unwrap();
    let high = queue
        .create_sweep(plain_sweep("high", 2, "high", 5))
        .await
        .unwrap();

    let mut order = Vec::new();
    while let Some(c) = queue.claim("w", LEASE).await.unwrap() {
        let ordinal = queue.job(c.job_id).await.unwrap().unwrap().ordinal;
        order.push((c.sweep_id, ordinal));
    }
    assert_eq!(
        order,
        [
            (high.id, 0),
            (high.id, 1),
            (low.id, 0),
            (low.id, 1),
            (low_too.id, 0)
        ]
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fenced_writes_on_unknown_jobs_are_not_found() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let outcome = expected_outcome(&json!({ "dx": 0.1 }));
    assert!(matches!(
        queue.complete(77, 1, outcome).await,
        Err(QueueError::NotFound {
            kind: "job",
            id: 77
        })
    ));
    assert!(!queue.heartbeat(77, 1, 0.0).await.unwrap().held);
}

/// A rerun that is cancelled before its new attempt finishes leaves the job with
/// the status of the result it still shows (not `cancelled` beside succeeded
/// numbers), and `progress` counts cancelled jobs as not done: a sweep half
/// cancelled is finished at 0.5, not 1.0.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancelled_rerun_keeps_its_result_and_progress_counts_cancelled_as_not_done() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("cancel", 4, "cr", 0))
        .await
        .unwrap();
    assert_eq!(
        (created.points, created.jobs, created.max_jobs),
        (4, 4, 4),
        "a plain grid: one job per point"
    );
    // Two jobs run to a result; then the other two are cancelled before running.
    for _ in 0..2 {
        let c = queue.claim("w", LEASE).await.unwrap().unwrap();
        queue
            .complete(c.job_id, c.attempt, expected_outcome(&c.params))
            .await
            .unwrap();
    }
    queue.cancel_sweep(created.id).await.unwrap();
    let st = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!((st.counts.succeeded, st.counts.cancelled), (2, 2));
    assert!(st.finished);
    assert_eq!(st.progress, 0.5, "cancelled jobs are not done");
    assert_eq!((st.points, st.total, st.max_jobs), (4, 4, 4));

    // Rerun all: the two with results are queued again (their results still shown),
    // one of them starts; then cancel.
    assert_eq!(queue.rerun(created.id, Select::All).await.unwrap(), 4);
    let running = queue.claim("w", LEASE).await.unwrap().unwrap();
    queue.cancel_sweep(created.id).await.unwrap();
    let st = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!(
        (st.counts.succeeded, st.counts.cancelled, st.counts.running),
        (1, 2, 1),
        "the queued rerun went back to succeeded; the running one waits for its heartbeat"
    );
    // The running rerun sees the cancel and stops: back to its result too.
    assert!(
        queue
            .heartbeat(running.job_id, running.attempt, 0.3)
            .await
            .unwrap()
            .cancel_requested
    );
    queue
        .mark_cancelled(running.job_id, running.attempt)
        .await
        .unwrap();
    let st = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!((st.counts.succeeded, st.counts.cancelled), (2, 2));
    assert_eq!(st.progress, 0.5);
    let rows = queue.results(created.id).await.unwrap();
    for r in &rows {
        match r.status {
            JobStatus::Succeeded => assert!(r.l_error.is_some(), "{r:?}"),
            JobStatus::Cancelled => assert!(r.l_error.is_none(), "{r:?}"),
            other => panic!("{other:?}"),
        }
    }
    let job = queue.job(running.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Succeeded);
    assert_eq!(job.progress, 1.0);
    assert_eq!(
        job.attempts.last().unwrap().outcome,
        Some(AttemptOutcome::Cancelled),
        "the stopped attempt is in the history as cancelled"
    );
    let row = rows.iter().find(|r| r.job_id == running.job_id).unwrap();
    assert_eq!(row.attempt, 1, "the attempt whose result the row shows");
}
