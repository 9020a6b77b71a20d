//! The migrations the queue compiles in are the ones sqlx reads from the folder: a
//! database that sqlx migrated from `migrations/` (`migrations/postgres/` on
//! PostgreSQL), as the queue's `sqlx::migrate!` did before it built its migrator at run
//! time, opens without "migration was modified" and keeps its history; a new database
//! records the same versions, descriptions and checksums (SHA-384 of the SQL).

use std::path::Path;

use cspm_queue::Queue;
use sqlx::migrate::Migrator;
use sqlx::AnyPool;

use super::support::{fresh_database, plain_sweep, test_options};

/// This backend's migrations folder as sqlx resolves it at run time: the resolution
/// `sqlx::migrate!` runs at build time.
async fn folder_migrator() -> Migrator {
    let dir = if super::POSTGRES {
        "../../migrations/postgres"
    } else {
        "../../migrations"
    };
    Migrator::new(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir))
        .await
        .expect("the migrations folder")
}

/// Version, description and checksum of each migration.
type Record = (i64, String, Vec<u8>);

fn records(migrator: &Migrator) -> Vec<Record> {
    migrator
        .iter()
        .map(|m| (m.version, m.description.to_string(), m.checksum.to_vec()))
        .collect()
}

/// A pool on the database `url` names (as [`Queue::open_url`] takes it).
async fn connect(url: &str) -> AnyPool {
    sqlx::any::install_default_drivers();
    let url = if super::POSTGRES {
        url.to_owned()
    } else {
        format!("sqlite://{url}?mode=rwc")
    };
    AnyPool::connect(&url).await.expect("connect")
}

async fn applied(url: &str) -> Vec<Record> {
    let pool = connect(url).await;
    let rows = sqlx::query_as(
        "SELECT version, description, checksum FROM _sqlx_migrations WHERE success
         ORDER BY version",
    )
    .fetch_all(&pool)
    .await
    .unwrap();
    pool.close().await;
    rows
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_new_database_records_what_sqlx_resolves_from_the_folder() {
    let Some((_db, url)) = fresh_database().await else {
        return;
    };
    Queue::open_url(&url, test_options())
        .await
        .unwrap()
        .close()
        .await;
    let expected = records(&folder_migrator().await);
    assert!(expected.len() >= 3, "{expected:?}");
    assert_eq!(applied(&url).await, expected);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_database_sqlx_migrated_from_the_folder_opens_unchanged() {
    let Some((_db, url)) = fresh_database().await else {
        return;
    };
    let pool = connect(&url).await;
    folder_migrator().await.run(&pool).await.unwrap();
    pool.close().await;
    let before = applied(&url).await;

    let queue = Queue::open_url(&url, test_options())
        .await
        .expect("opens: no migration was modified or is missing");
    let created = queue
        .create_sweep(plain_sweep("old", 2, "old", 0))
        .await
        .unwrap();
    assert_eq!(queue.sweep(created.id).await.unwrap().unwrap().total, 2);
    queue.close().await;
    assert_eq!(applied(&url).await, before, "nothing applied again");
}
