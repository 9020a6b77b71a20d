//! PostgreSQL only (a module of `postgres`, not of `sqlite`): the states of a live server that are "unavailable, try again" (503), provoked for real
//! against a queue operation, and errors that are our bug (500). Each test works on a
//! fresh schema, so they run in parallel with the rest; the states that take the whole
//! database (read-only, connection limit) are in `database.rs`.
//!
//! The queue operation provoked is `cancel_sweep`: one `UPDATE` over the sweep's queued
//! jobs, which waits for a row lock another connection (the "holder") takes first.

use std::time::Duration;

use cspm_queue::{Queue, QueueError};
use sqlx::{Connection, PgConnection};

use super::support::{self, plain_sweep, test_options, TestDb};

/// A queue on a fresh schema whose connections also take `settings` (`name=value`, as
/// `-c` options at connection start), and the URL that reaches the same schema (for the
/// holder's connections). `None` when the PostgreSQL URL is unset (after the notice).
async fn open_with(settings: &[&str]) -> Option<(TestDb, Queue, String)> {
    let Ok(base) = std::env::var("CSPM_TEST_POSTGRES_URL") else {
        assert!(support::open_queue().await.is_none(), "prints the notice");
        return None;
    };
    let (db, schema_url) = support::fresh_postgres_schema(&base).await;
    let mut queue_url = schema_url.clone();
    for s in settings {
        queue_url.push_str(&format!("%20-c%20{}", s.replace('=', "%3D")));
    }
    // Opening runs the migrations, which wait for an advisory lock every test's
    // migrations take: a short lock or statement timeout may end that wait. Try again.
    let deadline = tokio::time::Instant::now() + Duration::from_secs(20);
    let queue = loop {
        match Queue::open_url(&queue_url, test_options()).await {
            Ok(queue) => break queue,
            Err(e @ QueueError::Migrate(_)) if tokio::time::Instant::now() < deadline => {
                eprintln!("opening the queue again: {e}");
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            Err(e) => panic!("open queue: {e}"),
        }
    };
    Some((db, queue, schema_url))
}

/// The SQLSTATE of a database error.
fn sqlstate(e: &QueueError) -> Option<String> {
    match e {
        QueueError::Database(sqlx::Error::Database(db)) => db.code().map(|c| c.into_owned()),
        _ => None,
    }
}

/// A sweep of two queued jobs and their ids, in the order an `UPDATE` over the sweep
/// visits them (insertion order: a fresh table is scanned in physical order).
async fn two_jobs(queue: &Queue, holder: &mut PgConnection) -> (i64, [i64; 2]) {
    let sweep = queue
        .create_sweep(plain_sweep("unavailable", 2, "u", 0))
        .await
        .unwrap();
    let ids: Vec<i64> = sqlx::query_scalar("SELECT id FROM jobs WHERE sweep_id = $1 ORDER BY id")
        .bind(sweep.id)
        .fetch_all(&mut *holder)
        .await
        .unwrap();
    (sweep.id, [ids[0], ids[1]])
}

async fn backend_pid(conn: &mut PgConnection) -> i32 {
    sqlx::query_scalar("SELECT pg_backend_pid()")
        .fetch_one(conn)
        .await
        .unwrap()
}

/// Waits until some backend waits for a lock `holder_pid` holds, and returns its pid:
/// the queue's connection, blocked in its `UPDATE`.
async fn blocked_on(observer: &mut PgConnection, holder_pid: i32) -> i32 {
    let deadline = tokio::time::Instant::now() + Duration::from_secs(10);
    loop {
        let blocked: Option<i32> = sqlx::query_scalar(
            "SELECT pid FROM pg_stat_activity WHERE $1 = ANY(pg_blocking_pids(pid))",
        )
        .bind(holder_pid)
        .fetch_optional(&mut *observer)
        .await
        .unwrap();
        if let Some(pid) = blocked {
            return pid;
        }
        assert!(
            tokio::time::Instant::now() < deadline,
            "the queue never waited for the holder's lock"
        );
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// Asserts that `result` is the error `state` and that it counts as unavailable.
fn assert_unavailable<T: std::fmt::Debug>(result: Result<T, QueueError>, state: &str) {
    let e = result.expect_err("the queue operation should fail");
    assert_eq!(sqlstate(&e).as_deref(), Some(state), "{e}");
    assert!(
        e.is_unavailable(),
        "SQLSTATE {state} is not unavailable: {e}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_deadlock_is_unavailable() {
    let Some((_db, queue, url)) = open_with(&[]).await else {
        return;
    };
    let mut holder = PgConnection::connect(&url).await.unwrap();
    let mut observer = PgConnection::connect(&url).await.unwrap();
    let holder_pid = backend_pid(&mut holder).await;

    // The holder locks the second job; the queue locks the first and waits for the
    // second; the holder then waits for the first: a cycle. A backend looks for one
    // once, deadlock_timeout (1 s) after it began to wait, and rolls itself back if it
    // finds one. The queue began first, so it is the victim, unless the holder closed
    // the cycle more than 1 s later (a loaded machine): then the holder is, the queue's
    // call succeeds, and the test tries again on a new sweep.
    for _ in 0..5 {
        let (sweep, [first, second]) = two_jobs(&queue, &mut holder).await;
        let mut tx = holder.begin().await.unwrap();
        sqlx::query("UPDATE jobs SET updated_at = updated_at WHERE id = $1")
            .bind(second)
            .execute(&mut *tx)
            .await
            .unwrap();
        let cancel = tokio::spawn({
            let queue = queue.clone();
            async move { queue.cancel_sweep(sweep).await }
        });
        blocked_on(&mut observer, holder_pid).await;
        let closing = sqlx::query("UPDATE jobs SET updated_at = updated_at WHERE id = $1")
            .bind(first)
            .execute(&mut *tx)
            .await;
        tx.rollback().await.unwrap();
        match closing {
            Ok(_) => return assert_unavailable(cancel.await.unwrap(), "40P01"),
            Err(e) => {
                let e = QueueError::Database(e);
                assert_eq!(sqlstate(&e).as_deref(), Some("40P01"), "{e}");
                eprintln!("the holder was the deadlock's victim; again");
                cancel
                    .await
                    .unwrap()
                    .expect("the queue's call, once the holder gave way");
            }
        }
    }
    panic!("the queue's transaction was never the deadlock's victim");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_serialization_failure_is_unavailable() {
    // The queue's own transactions are READ COMMITTED, where PostgreSQL never reports a
    // serialization failure; a database or role whose default is SERIALIZABLE (or a hot
    // standby's recovery conflict) gives one.
    let Some((_db, queue, url)) = open_with(&["default_transaction_isolation=serializable"]).await
    else {
        return;
    };
    let mut holder = PgConnection::connect(&url).await.unwrap();
    let mut observer = PgConnection::connect(&url).await.unwrap();
    let (sweep, [first, _]) = two_jobs(&queue, &mut holder).await;
    let holder_pid = backend_pid(&mut holder).await;

    // Two SERIALIZABLE transactions update the same row: the holder first; the queue's
    // snapshot (taken before the holder commits) cannot see that update, so once the
    // holder commits, the queue's update of the row cannot be serialized after it.
    let mut tx = holder.begin().await.unwrap();
    sqlx::query("SET TRANSACTION ISOLATION LEVEL SERIALIZABLE")
        .execute(&mut *tx)
        .await
        .unwrap();
    sqlx::query("UPDATE jobs SET updated_at = updated_at + 1 WHERE id = $1")
        .bind(first)
        .execute(&mut *tx)
        .await
        .unwrap();
    let cancel = tokio::spawn({
        let queue = queue.clone();
        async move { queue.cancel_sweep(sweep).await }
    });
    blocked_on(&mut observer, holder_pid).await;
    tx.commit().await.unwrap();
    assert_unavailable(cancel.await.unwrap(), "40001");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_connection_terminated_by_an_administrator_is_unavailable() {
    let Some((_db, queue, url)) = open_with(&[]).await else {
        return;
    };
    let mut holder = PgConnection::connect(&url).await.unwrap();
    let mut observer = PgConnection::connect(&url).await.unwrap();
    let (sweep, [first, _]) = two_jobs(&queue, &mut holder).await;
    let holder_pid = backend_pid(&mut holder).await;

    // An idle pooled connection that was terminated is noticed by the pool's ping and
    // replaced; one terminated in the middle of a statement fails that statement.
    let mut tx = holder.begin().await.unwrap();
    sqlx::query("UPDATE jobs SET updated_at = updated_at WHERE id = $1")
        .bind(first)
        .execute(&mut *tx)
        .await
        .unwrap();
    let cancel = tokio::spawn({
        let queue = queue.clone();
        async move { queue.cancel_sweep(sweep).await }
    });
    let queue_pid = blocked_on(&mut observer, holder_pid).await;
    let terminated: bool = sqlx::query_scalar("SELECT pg_terminate_backend($1)")
        .bind(queue_pid)
        .fetch_one(&mut observer)
        .await
        .unwrap();
    assert!(terminated);
    let result = cancel.await.unwrap();
    tx.rollback().await.unwrap();
    assert_unavailable(result, "57P01");
    // The pool replaces the lost connection: the queue serves the next call.
    assert_eq!(queue.cancel_sweep(sweep).await.unwrap(), 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lock_timeout_and_a_statement_timeout_are_unavailable() {
    // PostgreSQL's counterparts of SQLite's busy timeout, when an operator sets them.
    for (setting, state) in [
        ("lock_timeout=100ms", "55P03"),
        ("statement_timeout=100ms", "57014"),
    ] {
        let Some((_db, queue, url)) = open_with(&[setting]).await else {
            return;
        };
        let mut holder = PgConnection::connect(&url).await.unwrap();
        let (sweep, [first, _]) = two_jobs(&queue, &mut holder).await;
        let mut tx = holder.begin().await.unwrap();
        sqlx::query("UPDATE jobs SET updated_at = updated_at WHERE id = $1")
            .bind(first)
            .execute(&mut *tx)
            .await
            .unwrap();
        let result = queue.cancel_sweep(sweep).await;
        tx.rollback().await.unwrap();
        assert_unavailable(result, state);
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn errors_that_are_our_bug_are_not_unavailable() {
    let Some((_db, queue, url)) = open_with(&[]).await else {
        return;
    };
    sqlx::any::install_default_drivers();
    // Through the Any driver, as the queue's own statements run.
    let mut conn = sqlx::AnyConnection::connect(&url).await.unwrap();
    let (_, [first, _]) = two_jobs(&queue, &mut PgConnection::connect(&url).await.unwrap()).await;
    for (sql, state) in [
        ("INSERT INTO jobs SELECT * FROM jobs WHERE id = $1", "23505"),
        ("SELECT * FROM no_such_table WHERE 1 = $1", "42P01"),
        ("SELECT 1 / (0 * $1)", "22012"),
    ] {
        let e = QueueError::Database(
            sqlx::query(sql)
                .bind(first)
                .execute(&mut conn)
                .await
                .unwrap_err(),
        );
        assert_eq!(sqlstate(&e).as_deref(), Some(state), "{e}");
        assert!(!e.is_unavailable(), "SQLSTATE {state} is unavailable: {e}");
    }
}
