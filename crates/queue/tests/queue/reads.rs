//! The queries: listing, counts, progress, metrics, unknown ids.

use std::time::Duration;

use cspm_queue::{JobStatus, QueueError, StatusCounts};
use serde_json::json;

use super::support::{expected_outcome, open_queue, plain_sweep};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sweeps_are_listed_newest_first_with_counts_and_progress() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let first = queue
        .create_sweep(plain_sweep("first", 4, "a", 0))
        .await
        .unwrap();
    let second = queue
        .create_sweep(plain_sweep("second", 2, "b", 0))
        .await
        .unwrap();
    let empty = queue
        .create_sweep(plain_sweep("empty", 0, "c", 0))
        .await
        .unwrap();

    // first: one succeeded, one running at half way, two queued.
    let done = queue
        .claim_from_sweep("w", Duration::from_secs(30), first.id)
        .await
        .unwrap()
        .unwrap();
    queue
        .complete(done.job_id, done.attempt, expected_outcome(&done.params))
        .await
        .unwrap();
    let half = queue
        .claim_from_sweep("w", Duration::from_secs(30), first.id)
        .await
        .unwrap()
        .unwrap();
    queue
        .heartbeat(half.job_id, half.attempt, 0.5)
        .await
        .unwrap();

    let list = queue.list_sweeps(10, 0).await.unwrap();
    let ids: Vec<_> = list.iter().map(|s| s.id).collect();
    assert_eq!(ids, [empty.id, second.id, first.id]);
    assert_eq!(list[2].name, "first");
    assert_eq!(
        list[2].counts,
        StatusCounts {
            queued: 2,
            running: 1,
            succeeded: 1,
            ..StatusCounts::default()
        }
    );
    assert_eq!(list[2].total, 4);
    assert!((list[2].progress - 1.5 / 4.0).abs() < 1e-12);
    assert_eq!(list[0].total, 0);
    assert_eq!(
        list[0].progress, 1.0,
        "an empty sweep has nothing left to do"
    );

    let page: Vec<_> = queue
        .list_sweeps(1, 1)
        .await
        .unwrap()
        .iter()
        .map(|s| s.id)
        .collect();
    assert_eq!(page, [second.id]);

    let status = queue.sweep(first.id).await.unwrap().unwrap();
    assert_eq!(status.spec, json!({ "name": "first", "tag": "a", "n": 4 }));
    assert_eq!(status.counts.running, 1);
    assert!((status.progress - 0.375).abs() < 1e-12);

    assert_eq!(
        queue.queue_depth().await.unwrap(),
        4,
        "2 of first + 2 of second"
    );
    let all = queue.counts_by_status().await.unwrap();
    assert_eq!((all.queued, all.running, all.succeeded), (4, 1, 1));
    assert_eq!(all.total(), 6);
    assert_eq!(
        queue
            .find_sweep_by_spec(&json!({ "n": 2, "tag": "b", "name": "second" }))
            .await
            .unwrap(),
        Some(second.id),
        "spec lookup ignores key order"
    );
    assert_eq!(
        queue.find_sweep_by_spec(&json!({ "n": 3 })).await.unwrap(),
        None
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_ids_are_none_or_not_found() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    assert!(queue.sweep(5).await.unwrap().is_none());
    assert!(queue.job(5).await.unwrap().is_none());
    assert!(matches!(
        queue.results(5).await,
        Err(QueueError::NotFound {
            kind: "sweep",
            id: 5
        })
    ));
    assert!(matches!(
        queue.result_history(5).await,
        Err(QueueError::NotFound { kind: "job", id: 5 })
    ));
    assert!(queue.list_sweeps(10, 0).await.unwrap().is_empty());
    assert_eq!(
        queue.counts_by_status().await.unwrap(),
        StatusCounts::default()
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn job_detail_serializes_with_lowercase_statuses() {
    let Some((_db, queue)) = open_queue().await else {
        return;
    };
    let created = queue
        .create_sweep(plain_sweep("s", 1, "ser", 0))
        .await
        .unwrap();
    let c = queue
        .claim("w", Duration::from_secs(30))
        .await
        .unwrap()
        .unwrap();
    queue.fail(c.job_id, c.attempt, "oops", true).await.unwrap();
    let job = queue.job(c.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Queued);
    let value = serde_json::to_value(&job).unwrap();
    assert_eq!(value["status"], "queued");
    assert_eq!(value["attempts"][0]["outcome"], "error");
    assert_eq!(value["sweep_id"], created.id);
    let rows = serde_json::to_value(queue.results(created.id).await.unwrap()).unwrap();
    assert_eq!(rows[0]["status"], "queued");
    assert_eq!(rows[0]["l_error"], serde_json::Value::Null);
}
