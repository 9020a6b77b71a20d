//! Opening: migrations on an empty file, re-opening, connection settings. SQLite only
//! (file paths, WAL): the binary `postgres` leaves this module out.

use std::str::FromStr;

use cspm_queue::{JobStatus, Queue};
use sqlx::sqlite::SqliteConnectOptions;
use sqlx::{ConnectOptions, Connection};

use super::support::{plain_sweep, test_options};

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn migrations_apply_to_an_empty_file_and_reopening_keeps_the_data() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nested.sqlite");
    assert!(!path.exists());

    let queue = Queue::open(&path, test_options()).await.unwrap();
    assert!(path.exists(), "open creates the file");
    let created = queue
        .create_sweep(plain_sweep("s", 3, "reopen", 0))
        .await
        .unwrap();
    queue.close().await;

    let queue = Queue::open(&path, test_options()).await.unwrap();
    let sweep = queue
        .sweep(created.id)
        .await
        .unwrap()
        .expect("sweep survives re-open");
    assert_eq!(sweep.total, 3);
    assert_eq!(sweep.counts.get(JobStatus::Queued), 3);
    queue.close().await;

    // The schema is the migrated one, applied exactly once.
    let mut conn = SqliteConnectOptions::from_str(&format!("sqlite://{}", path.display()))
        .unwrap()
        .connect()
        .await
        .unwrap();
    let applied: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM _sqlx_migrations WHERE success")
        .fetch_one(&mut conn)
        .await
        .unwrap();
    let files = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../../migrations"))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().path().extension() == Some("sql".as_ref()))
        .count();
    assert_eq!(applied as usize, files);
    let tables: Vec<String> = sqlx::query_scalar(
        "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE '\\_%' ESCAPE '\\'
         ORDER BY name",
    )
    .fetch_all(&mut conn)
    .await
    .unwrap();
    assert_eq!(tables, ["attempts", "jobs", "results", "sweeps"]);
    let journal: String = sqlx::query_scalar("PRAGMA journal_mode")
        .fetch_one(&mut conn)
        .await
        .unwrap();
    assert_eq!(journal, "wal", "the database is left in WAL mode");
    conn.close().await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_handles_on_one_file_see_each_others_writes() {
    let dir = tempfile::tempdir().unwrap();
    let first = Queue::open(dir.path().join("queue.sqlite"), test_options())
        .await
        .unwrap();
    let second = Queue::open(dir.path().join("queue.sqlite"), test_options())
        .await
        .unwrap();
    let created = first
        .create_sweep(plain_sweep("s", 2, "two", 0))
        .await
        .unwrap();
    let claimed = second
        .claim("other-process", std::time::Duration::from_secs(5))
        .await
        .unwrap()
        .expect("the second handle sees the first one's jobs");
    assert_eq!(claimed.sweep_id, created.id);
    let job = first.job(claimed.job_id).await.unwrap().unwrap();
    assert_eq!(job.status, JobStatus::Running);
    assert_eq!(job.lease_owner.as_deref(), Some("other-process"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn invalid_options_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let options = cspm_queue::QueueOptions {
        readers: 0,
        ..test_options()
    };
    let err = Queue::open(dir.path().join("q.sqlite"), options)
        .await
        .unwrap_err();
    assert!(
        matches!(err, cspm_queue::QueueError::InvalidOptions(_)),
        "{err}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_sqlite_url_opens_the_same_file_as_its_path() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("by-url.sqlite");
    let by_url = Queue::open_url(&format!("sqlite://{}", path.display()), test_options())
        .await
        .unwrap();
    assert_eq!(by_url.path(), Some(path.as_path()));
    let created = by_url
        .create_sweep(plain_sweep("s", 1, "url", 0))
        .await
        .unwrap();
    let by_path = Queue::open(&path, test_options()).await.unwrap();
    assert_eq!(by_path.sweep(created.id).await.unwrap().unwrap().total, 1);
}
