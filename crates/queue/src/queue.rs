//! The [`Queue`] handle: opening the SQLite database (WAL, busy timeout, foreign keys,
//! one writer connection plus a pool of read-only readers), applying the embedded
//! migrations, and the helpers every operation shares (clock, IMMEDIATE write
//! transactions, backoff).

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use sqlx::sqlite::{
    SqliteConnectOptions, SqliteJournalMode, SqlitePool, SqlitePoolOptions, SqliteSynchronous,
};
use sqlx::{Sqlite, Transaction};
use tokio::sync::Notify;

use crate::error::{QueueError, Result};

/// The migrations in the workspace's `migrations/` folder, embedded at build time.
///
/// (`sqlx::migrate!` lives behind sqlx's `macros` feature, which this workspace leaves
/// off; the proc macro itself is the same one, re-exported by sqlx for its derives.)
static MIGRATOR: sqlx::migrate::Migrator = sqlx::sqlx_macros::migrate!("../../migrations");

/// How the queue opens its database and schedules retries.
#[derive(Debug, Clone, PartialEq)]
pub struct QueueOptions {
    /// How long a connection waits for a lock before `SQLITE_BUSY`. Default 5 s.
    pub busy_timeout: Duration,
    /// Number of read-only connections for queries. Default 4.
    pub readers: u32,
    /// Failed attempts (errors and expired leases) a new job may have before it is
    /// `failed`. Default 3.
    pub max_attempts: i64,
    /// Backoff before the first retry; it doubles with every further failure. Default 1 s.
    pub retry_backoff: Duration,
    /// Upper bound of the retry backoff. Default 5 min.
    pub retry_backoff_max: Duration,
}

impl Default for QueueOptions {
    fn default() -> Self {
        QueueOptions {
            busy_timeout: Duration::from_secs(5),
            readers: 4,
            max_attempts: 3,
            retry_backoff: Duration::from_secs(1),
            retry_backoff_max: Duration::from_secs(300),
        }
    }
}

/// A durable job queue in one SQLite file. Cheap to clone: clones share the pools.
///
/// All writes go through a single writer connection in `BEGIN IMMEDIATE` transactions,
/// so they never deadlock on lock upgrades and concurrent callers are serialized; reads
/// use a separate pool of read-only connections and never wait for the writer (WAL).
#[derive(Debug, Clone)]
pub struct Queue {
    pub(crate) writer: SqlitePool,
    pub(crate) reader: SqlitePool,
    pub(crate) options: Arc<QueueOptions>,
    notify: Arc<Notify>,
    path: Arc<PathBuf>,
}

impl Queue {
    /// Opens (creating it if missing) the database file at `path` and applies the
    /// migrations. Re-opening an existing database is fine.
    ///
    /// `path` is a file path, not a URL (see [`open_url`](Queue::open_url)); an in-memory
    /// database is not supported, as the writer and the readers must share one file.
    pub async fn open(path: impl AsRef<Path>, options: QueueOptions) -> Result<Queue> {
        let base = SqliteConnectOptions::new().filename(path.as_ref());
        Queue::open_with(base, options).await
    }

    /// Like [`open`](Queue::open), from a `sqlite:` URL (e.g. `sqlite://data/cspm.sqlite`
    /// or `sqlite:cspm.sqlite`). The queue's own settings (WAL, busy timeout, foreign
    /// keys, synchronous NORMAL, create if missing) override those of the URL.
    pub async fn open_url(url: &str, options: QueueOptions) -> Result<Queue> {
        let base = SqliteConnectOptions::from_str(url)?;
        Queue::open_with(base, options).await
    }

    async fn open_with(base: SqliteConnectOptions, options: QueueOptions) -> Result<Queue> {
        if options.readers == 0 {
            return Err(QueueError::InvalidOptions(
                "QueueOptions::readers must be at least 1".into(),
            ));
        }
        if options.max_attempts < 1 {
            return Err(QueueError::InvalidOptions(
                "QueueOptions::max_attempts must be at least 1".into(),
            ));
        }
        let path = base.get_filename().to_path_buf();
        let base = base
            .busy_timeout(options.busy_timeout)
            .foreign_keys(true)
            .synchronous(SqliteSynchronous::Normal);

        // The single writer. It stays open for the life of the queue, so the WAL and
        // shared-memory files persist for the readers.
        let writer = SqlitePoolOptions::new()
            .max_connections(1)
            .min_connections(1)
            .idle_timeout(None)
            .max_lifetime(None)
            .acquire_timeout(options.busy_timeout * 2)
            .connect_with(
                base.clone()
                    .create_if_missing(true)
                    .journal_mode(SqliteJournalMode::Wal),
            )
            .await?;
        MIGRATOR.run(&writer).await?;

        let reader = SqlitePoolOptions::new()
            .max_connections(options.readers)
            .acquire_timeout(options.busy_timeout * 2)
            .connect_with(base.pragma("query_only", "ON"))
            .await?;

        tracing::debug!(path = %path.display(), "queue opened");
        Ok(Queue {
            writer,
            reader,
            options: Arc::new(options),
            notify: Arc::new(Notify::new()),
            path: Arc::new(path),
        })
    }

    /// The database file this queue was opened on.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The options the queue was opened with.
    pub fn options(&self) -> &QueueOptions {
        &self.options
    }

    /// Woken (`notify_waiters`) whenever new work may be claimable: after
    /// [`create_sweep`](Queue::create_sweep), [`rerun`](Queue::rerun), a rescue or a
    /// hand-back. Idle workers wait on it besides polling.
    pub fn notifier(&self) -> Arc<Notify> {
        Arc::clone(&self.notify)
    }

    /// Closes both pools, waiting for connections to be returned.
    pub async fn close(&self) {
        self.reader.close().await;
        self.writer.close().await;
    }

    pub(crate) fn wake_workers(&self) {
        self.notify.notify_waiters();
    }

    /// Begins a write transaction on the writer connection with `BEGIN IMMEDIATE`, so the
    /// write lock is taken up front (waiting up to the busy timeout) instead of on the
    /// first write.
    pub(crate) async fn begin_write(&self) -> Result<Transaction<'static, Sqlite>> {
        Ok(self.writer.begin_with("BEGIN IMMEDIATE").await?)
    }

    /// Retry delay after the `failures`-th failure: `retry_backoff * 2^(failures-1)`,
    /// capped at `retry_backoff_max`.
    pub(crate) fn backoff(&self, failures: i64) -> Duration {
        backoff_delay(
            self.options.retry_backoff,
            self.options.retry_backoff_max,
            failures,
        )
    }
}

/// `base * 2^(failures-1)`, capped at `max`.
fn backoff_delay(base: Duration, max: Duration, failures: i64) -> Duration {
    let exponent = u32::try_from(failures.saturating_sub(1).clamp(0, 30)).unwrap_or(30);
    base.saturating_mul(1u32 << exponent).min(max)
}

/// Now, in unix milliseconds.
pub(crate) fn now_ms() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_millis()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

/// A duration in whole milliseconds (at least 1 for any non-zero duration).
pub(crate) fn duration_ms(d: Duration) -> i64 {
    let ms = i64::try_from(d.as_millis()).unwrap_or(i64::MAX);
    if ms == 0 && !d.is_zero() {
        1
    } else {
        ms
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backoff_doubles_per_failure_up_to_the_cap() {
        let (base, max) = (Duration::from_millis(100), Duration::from_secs(1));
        let delays: Vec<_> = (1..=6)
            .map(|f| backoff_delay(base, max, f).as_millis())
            .collect();
        assert_eq!(delays, [100, 200, 400, 800, 1000, 1000]);
        assert_eq!(backoff_delay(base, max, i64::MAX), max);
    }

    #[test]
    fn duration_ms_rounds_tiny_durations_up() {
        assert_eq!(duration_ms(Duration::from_micros(10)), 1);
        assert_eq!(duration_ms(Duration::ZERO), 0);
        assert_eq!(duration_ms(Duration::from_secs(2)), 2000);
    }
}
