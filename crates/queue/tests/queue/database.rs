//! PostgreSQL only: states of the whole database that are "unavailable, try again"
//! (503) for the queue, provoked for real on the database of `CSPM_TEST_POSTGRES_URL`:
//! a read-only database and a connection limit. They change the database for every
//! connection to it, so each holds [`crate::POSTGRES_DATABASE`] alone (no other
//! PostgreSQL test runs meanwhile, and they run one at a time) and undoes the change
//! before it asserts. The states one schema can take are in `unavailable.rs`.
//! Without the variable every test prints a notice and passes without running.

use std::time::Duration;

use cspm_queue::{Queue, QueueError, QueueOptions};
use sqlx::{Connection, PgConnection};

use super::support;

/// The SQLSTATE of a database error.
fn sqlstate(e: &QueueError) -> Option<String> {
    match e {
        QueueError::Database(sqlx::Error::Database(db)) => db.code().map(|c| c.into_owned()),
        _ => None,
    }
}

/// `ALTER DATABASE` statements for the current database (whose name is not known
/// until run time).
const READ_ONLY: &str = "DO $$ BEGIN EXECUTE format(
    'ALTER DATABASE %I SET default_transaction_read_only = on', current_database()); END $$";
const READ_WRITE: &str = "DO $$ BEGIN EXECUTE format(
    'ALTER DATABASE %I RESET default_transaction_read_only', current_database()); END $$";
const NO_NEW_CONNECTIONS: &str = "DO $$ BEGIN EXECUTE format(
    'ALTER DATABASE %I CONNECTION LIMIT 0', current_database()); END $$";
const NO_CONNECTION_LIMIT: &str = "DO $$ BEGIN EXECUTE format(
    'ALTER DATABASE %I CONNECTION LIMIT -1', current_database()); END $$";

async fn alter_database(conn: &mut PgConnection, statement: &'static str) {
    sqlx::raw_sql(statement).execute(&mut *conn).await.unwrap();
}

/// Ends every other connection of this role to this database (the queue's pool), waiting
/// until they are gone, so the pool opens new ones.
async fn terminate_others(conn: &mut PgConnection) {
    sqlx::raw_sql(
        "SELECT pg_terminate_backend(pid, 10000) FROM pg_stat_activity
         WHERE datname = current_database() AND usename = current_user
           AND pid <> pg_backend_pid()",
    )
    .execute(&mut *conn)
    .await
    .unwrap();
}

/// A queue on a fresh schema, its URL and a connection to it opened beforehand (to
/// change the database and undo it, whatever the change). `None` without the URL. The
/// caller holds [`crate::POSTGRES_DATABASE`] alone.
async fn open(options: QueueOptions) -> Option<(Queue, String, PgConnection)> {
    let Ok(base) = std::env::var("CSPM_TEST_POSTGRES_URL") else {
        assert!(support::open_queue().await.is_none(), "prints the notice");
        return None;
    };
    let (_schema, url) = support::create_schema(&base).await;
    let mut admin = PgConnection::connect(&url).await.unwrap();
    // Undo what an earlier run that died half-way may have left.
    alter_database(&mut admin, READ_WRITE).await;
    alter_database(&mut admin, NO_CONNECTION_LIMIT).await;
    let queue = Queue::open_url(&url, options).await.expect("open queue");
    Some((queue, url, admin))
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_read_only_database_is_unavailable() {
    let _alone = crate::POSTGRES_DATABASE.write().await;
    let Some((queue, _url, mut admin)) = open(support::test_options()).await else {
        return;
    };
    let sweep = queue
        .create_sweep(support::plain_sweep("ro", 2, "ro", 0))
        .await
        .unwrap();

    // What a database set read-only (as some hosted services do when its disk is full)
    // or a hot standby after a fail-over gives every new connection. The pool's
    // connections are replaced, as after a fail-over.
    alter_database(&mut admin, READ_ONLY).await;
    terminate_others(&mut admin).await;
    let write = queue.cancel_sweep(sweep.id).await;
    let read = queue.sweep(sweep.id).await;
    alter_database(&mut admin, READ_WRITE).await;

    let e = write.expect_err("a write on a read-only database");
    assert_eq!(sqlstate(&e).as_deref(), Some("25006"), "{e}");
    assert!(e.is_unavailable(), "{e}");
    read.expect("reads still work");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn too_many_connections_is_unavailable() {
    let _alone = crate::POSTGRES_DATABASE.write().await;
    let options = QueueOptions {
        busy_timeout: Duration::from_millis(250),
        ..support::test_options()
    };
    let Some((queue, url, mut admin)) = open(options.clone()).await else {
        return;
    };
    sqlx::any::install_default_drivers();

    // No connection past the limit (0: none but the ones already open) is accepted.
    alter_database(&mut admin, NO_NEW_CONNECTIONS).await;
    terminate_others(&mut admin).await;
    // A connection of its own gets the server's refusal as it is...
    let direct = sqlx::AnyConnection::connect(&url).await.map(|_| ());
    // ...while the pool retries it (sqlx counts 53300 as transient while connecting)
    // until its acquire timeout.
    let pooled = queue.cancel_sweep(1).await;
    let opened = Queue::open_url(&url, options).await.map(|_| ());
    alter_database(&mut admin, NO_CONNECTION_LIMIT).await;

    let e = QueueError::Database(direct.expect_err("a connection past the limit"));
    assert_eq!(sqlstate(&e).as_deref(), Some("53300"), "{e}");
    assert!(e.is_unavailable(), "{e}");
    for result in [pooled.map(|_| ()), opened] {
        let e = result.expect_err("no connection past the limit");
        assert!(
            matches!(e, QueueError::Database(sqlx::Error::PoolTimedOut)),
            "{e}"
        );
        assert!(e.is_unavailable(), "{e}");
    }
    // And with the limit lifted the queue serves again.
    assert!(
        matches!(
            queue.cancel_sweep(1).await,
            Err(QueueError::NotFound { .. })
        ),
        "the queue answers again"
    );
}
