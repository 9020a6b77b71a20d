//! Chains: a job's executor state handed to follow-up jobs that are queued in the
//! transaction completing it (the mechanism a stability search runs on).

use std::sync::Arc;
use std::time::Duration;

use cspm_queue::{
    run_sweep_to_completion, Claimed, ExecOutcome, Executor, JobContext, JobStatus, NewJob,
    NewSweep, QueueError,
};
use serde_json::{json, Value};
use tokio_util::sync::CancellationToken;

use super::support::{expected_outcome, fast_workers, open_queue, plain_sweep, point};

const LEASE: Duration = Duration::from_secs(30);

fn chained(dx: f64, hash: &str, chain: Value) -> NewJob {
    NewJob {
        chain: Some(chain),
        ..point(dx, None, hash)
    }
}

fn one_job_sweep(job: NewJob, priority: i64) -> NewSweep {
    NewSweep {
        plan: None,
        max_jobs: None,
        name: "chain".into(),
        spec: json!({ "chain": job.hash }),
        priority,
        jobs: vec![job],
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn follow_ups_are_queued_with_the_result_and_carry_their_chain() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(one_job_sweep(chained(0.01, "c0", json!({ "step": 0 })), 7))
        .await
        .unwrap();
    let first = queue.claim("w", LEASE).await.unwrap().unwrap();
    assert_eq!(first.chain, Some(json!({ "step": 0 })));

    let next = vec![
        chained(0.02, "c1", json!({ "step": 1 })),
        // Already a job of the sweep (a rerun walks the same steps): not queued twice.
        chained(0.01, "c0", json!({ "step": 0 })),
    ];
    let queued = queue
        .complete_with_follow_ups(
            first.job_id,
            first.attempt,
            expected_outcome(&first.params),
            next,
        )
        .await
        .unwrap();
    assert_eq!(queued, 1);
    let status = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!((status.counts.succeeded, status.counts.queued), (1, 1));

    let second = queue.claim("w", LEASE).await.unwrap().unwrap();
    assert_eq!(second.sweep_id, created.id);
    assert_eq!(second.chain, Some(json!({ "step": 1 })));
    assert_eq!(second.params["dx"], json!(0.02));
    let detail = queue.job(second.job_id).await.unwrap().unwrap();
    assert_eq!(detail.ordinal, 1);
    assert_eq!(detail.chain, Some(json!({ "step": 1 })));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_stale_or_cancelled_completion_queues_no_follow_ups() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(one_job_sweep(chained(0.01, "s0", json!(0)), 0))
        .await
        .unwrap();
    let job = queue.claim("w", LEASE).await.unwrap().unwrap();
    let follow = || vec![chained(0.02, "s1", json!(1))];

    let stale = queue
        .complete_with_follow_ups(
            job.job_id,
            job.attempt + 1,
            expected_outcome(&job.params),
            follow(),
        )
        .await;
    assert!(matches!(stale, Err(QueueError::Stale { .. })), "{stale:?}");
    assert_eq!(queue.results(created.id).await.unwrap().len(), 1);

    // Cancelled while running: the result that lands is kept, the chain stops.
    assert!(queue.cancel_job(job.job_id).await.unwrap());
    let queued = queue
        .complete_with_follow_ups(
            job.job_id,
            job.attempt,
            expected_outcome(&job.params),
            follow(),
        )
        .await
        .unwrap();
    assert_eq!(queued, 0);
    let rows = queue.results(created.id).await.unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].status, JobStatus::Succeeded);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_with_a_chain_is_run_even_when_its_hash_has_a_result() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    queue
        .create_sweep(plain_sweep("plain", 1, "h", 0))
        .await
        .unwrap();
    let plain = queue.claim("w", LEASE).await.unwrap().unwrap();
    queue
        .complete(plain.job_id, plain.attempt, expected_outcome(&plain.params))
        .await
        .unwrap();

    // Same hash, but only running it decides what follows it.
    let created = queue
        .create_sweep(one_job_sweep(chained(0.01, "h-0", json!(0)), 0))
        .await
        .unwrap();
    assert_eq!((created.jobs, created.reused), (1, 0));
    let status = queue.sweep(created.id).await.unwrap().unwrap();
    assert_eq!(status.counts.queued, 1);
}

/// Counts a chain down: a job with chain `n > 0` is followed by one with `n - 1`.
struct CountDown;

impl Executor for CountDown {
    fn execute(&self, job: &Claimed, _ctx: &JobContext) -> ExecOutcome {
        let n = job.chain.as_ref().and_then(Value::as_u64).unwrap_or(0);
        let outcome = expected_outcome(&job.params);
        if n == 0 {
            return ExecOutcome::Done(outcome);
        }
        let dx = job.params["dx"].as_f64().unwrap() + 0.01;
        ExecOutcome::Chained {
            outcome,
            follow_ups: vec![chained(dx, &format!("dx {dx:.2}"), json!(n - 1))],
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_worker_loop_runs_a_chain_to_its_end_before_the_sweep_is_done() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let sweep = NewSweep {
        plan: None,
        max_jobs: None,
        name: "two chains".into(),
        spec: json!({}),
        priority: 0,
        jobs: vec![
            chained(0.01, "a", json!(3)),
            chained(0.05, "b", json!(2)),
            point(0.09, None, "plain"),
        ],
    };
    let created = queue.create_sweep(sweep).await.unwrap();
    let status = run_sweep_to_completion(
        queue.clone(),
        Arc::new(CountDown) as Arc<dyn Executor>,
        fast_workers(2),
        created.id,
        CancellationToken::new(),
    )
    .await
    .unwrap();
    // 1 + 3 follow-ups, 1 + 2, and the plain job.
    assert_eq!(status.counts.succeeded, 8, "{status:?}");
    assert_eq!(status.counts.total(), 8);
    let rows = queue.results(created.id).await.unwrap();
    let ordinals: Vec<i64> = rows.iter().map(|r| r.ordinal).collect();
    assert_eq!(ordinals, (0..8).collect::<Vec<_>>());
}
