//! The [`Queue`] handle: opening the database named by a URL, applying the embedded
//! migrations of its backend, and the helpers every operation shares (clock, write
//! transactions, backoff).
//!
//! Two backends share one set of SQL through sqlx's `Any` driver: SQLite (one file,
//! WAL, one writer connection plus read-only readers, `BEGIN IMMEDIATE`) and
//! PostgreSQL (a pool of connections; claims take `FOR UPDATE SKIP LOCKED` row locks
//! so many processes on many hosts can claim at once). Placeholders are `$N`, which
//! both accept; the few statements whose dialects differ ask [`Backend`] for theirs.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use sqlx::any::{AnyConnectOptions, AnyPoolOptions};
use sqlx::migrate::{Migration, MigrationType, Migrator};
use sqlx::{Any, AnyPool, Executor, SqlSafeStr, Transaction};
use tokio::sync::Notify;

use crate::error::{QueueError, Result};

/// The SQL of a file in the workspace's `migrations/` folder, compiled in.
macro_rules! sql {
    ($file:literal) => {
        include_str!(concat!("../../../migrations/", $file))
    };
}

/// The SQLite migrations, `migrations/*.sql`: version and description as sqlx names
/// them after the file (`0003_run_numerics.sql`: 3, "run numerics"), and the SQL. A
/// new file there is listed here too: a test checks that these are what sqlx resolves
/// from the folder.
const SQLITE_MIGRATIONS: &[(i64, &str, &str)] = &[
    (1, "init", sql!("0001_init.sql")),
    (2, "chains", sql!("0002_chains.sql")),
    (3, "run numerics", sql!("0003_run_numerics.sql")),
    (4, "plan and probes", sql!("0004_plan_and_probes.sql")),
    (5, "shift and samples", sql!("0005_shift_and_samples.sql")),
    (6, "counts", sql!("0006_counts.sql")),
];

/// The PostgreSQL migrations, `migrations/postgres/*.sql`: the same tables, columns and
/// indexes in PostgreSQL's dialect (BIGINT ids and times, DOUBLE PRECISION reals).
const POSTGRES_MIGRATIONS: &[(i64, &str, &str)] = &[
    (1, "init", sql!("postgres/0001_init.sql")),
    (2, "chains", sql!("postgres/0002_chains.sql")),
    (3, "run numerics", sql!("postgres/0003_run_numerics.sql")),
    (
        4,
        "plan and probes",
        sql!("postgres/0004_plan_and_probes.sql"),
    ),
    (
        5,
        "shift and samples",
        sql!("postgres/0005_shift_and_samples.sql"),
    ),
    (6, "counts", sql!("postgres/0006_counts.sql")),
];

/// The migrator of one backend's migrations, built at run time rather than by
/// `sqlx::migrate!`, whose proc macro compiles SQLite and PostgreSQL drivers a second
/// time for the build host. [`Migration::new`] checksums the SQL (SHA-384 of the
/// text) as the macro does, so databases migrated by either open with the other.
fn migrator(backend: Backend) -> Migrator {
    let files = match backend {
        Backend::Sqlite => SQLITE_MIGRATIONS,
        Backend::Postgres => POSTGRES_MIGRATIONS,
    };
    Migrator::with_migrations(
        files
            .iter()
            .map(|&(version, description, sql)| {
                let no_tx = sql.starts_with("-- no-transaction");
                Migration::new(
                    version,
                    description.into(),
                    MigrationType::Simple,
                    sql.into_sql_str(),
                    no_tx,
                )
            })
            .collect(),
    )
}

/// `sqlx::FromRow` for a struct of columns, each field read from the column of its
/// name: what `#[derive(sqlx::FromRow)]` writes, without sqlx's proc macro (see
/// [`migrator`]). The call names the fields again, and the compiler checks that they
/// are the struct's.
macro_rules! from_row {
    ($name:ident: $($field:ident),* $(,)?) => {
        impl sqlx::FromRow<'_, sqlx::any::AnyRow> for $name {
            fn from_row(row: &sqlx::any::AnyRow) -> sqlx::Result<Self> {
                use sqlx::Row;
                Ok($name {
                    $($field: row.try_get(stringify!($field))?),*
                })
            }
        }
    };
}
pub(crate) use from_row;

/// How the queue opens its database and schedules retries.
#[derive(Debug, Clone, PartialEq)]
pub struct QueueOptions {
    /// How long a connection waits for a lock before `SQLITE_BUSY` (SQLite), and how
    /// long acquiring a pooled connection may take is twice this. Default 5 s.
    pub busy_timeout: Duration,
    /// Number of read-only connections for queries (SQLite); on PostgreSQL the one
    /// pool has this many connections plus [`QueueOptions::writers`]. Default 4.
    pub readers: u32,
    /// Connections for writes on PostgreSQL, where writes run concurrently (SQLite
    /// always has exactly one writer). Default 4.
    pub writers: u32,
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
            writers: 4,
            max_attempts: 3,
            retry_backoff: Duration::from_secs(1),
            retry_backoff_max: Duration::from_secs(300),
        }
    }
}

/// Which database engine a [`Queue`] runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// One SQLite file on this machine.
    Sqlite,
    /// A PostgreSQL server, shared by processes on any number of hosts.
    Postgres,
}

impl Backend {
    /// The backend a database URL names: `postgres://` or `postgresql://` is
    /// PostgreSQL; `sqlite:` URLs and anything else (a file path) are SQLite.
    pub fn of_url(url: &str) -> Backend {
        if url.starts_with("postgres://") || url.starts_with("postgresql://") {
            Backend::Postgres
        } else {
            Backend::Sqlite
        }
    }

    /// Whether this build can open the backend: SQLite always, PostgreSQL with the
    /// crate's `postgres` feature (else [`Queue::open_url`] refuses its URLs with
    /// [`QueueError::NotBuilt`]).
    pub const fn is_built(self) -> bool {
        match self {
            Backend::Sqlite => true,
            Backend::Postgres => cfg!(feature = "postgres"),
        }
    }

    /// `"sqlite"` or `"postgres"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Backend::Sqlite => "sqlite",
            Backend::Postgres => "postgres",
        }
    }

    /// Appended to a `SELECT` whose rows the transaction goes on to update. On
    /// PostgreSQL, where writers run concurrently, it locks them (waiting for a
    /// concurrent writer, then re-checking the `WHERE`); SQLite's IMMEDIATE transaction
    /// already holds the whole database.
    pub(crate) fn for_update(self) -> &'static str {
        match self {
            Backend::Sqlite => "",
            Backend::Postgres => " FOR UPDATE",
        }
    }

    /// Like [`for_update`](Backend::for_update), but rows another transaction holds
    /// are passed over instead of waited for: concurrent claims each get a different
    /// job without queueing behind one another.
    pub(crate) fn for_update_skip_locked(self) -> &'static str {
        match self {
            Backend::Sqlite => "",
            Backend::Postgres => " FOR UPDATE SKIP LOCKED",
        }
    }
}

/// A durable job queue in one SQLite file or one PostgreSQL database. Cheap to clone:
/// clones share the pools.
///
/// On SQLite all writes go through a single writer connection in `BEGIN IMMEDIATE`
/// transactions, so they never deadlock on lock upgrades and concurrent callers are
/// serialized; reads use a separate pool of read-only connections and never wait for
/// the writer (WAL). On PostgreSQL writes run concurrently in READ COMMITTED
/// transactions; the rows a write depends on are locked first
/// ([`Backend::for_update`]), and the fencing conditions (`status = 'running' AND
/// attempt = N`) are re-checked on the locked row.
#[derive(Debug, Clone)]
pub struct Queue {
    pub(crate) writer: AnyPool,
    pub(crate) reader: AnyPool,
    pub(crate) backend: Backend,
    pub(crate) options: Arc<QueueOptions>,
    notify: Arc<Notify>,
    path: Option<Arc<PathBuf>>,
}

impl Queue {
    /// Opens (creating it if missing) the SQLite database file at `path` and applies the
    /// migrations. Re-opening an existing database is fine.
    ///
    /// An in-memory database is not supported, as the writer and the readers must share
    /// one file.
    pub async fn open(path: impl AsRef<Path>, options: QueueOptions) -> Result<Queue> {
        Queue::open_sqlite(path.as_ref().to_path_buf(), options).await
    }

    /// Opens the database a URL names and applies its migrations:
    /// `postgres://user:password@host:port/db` (or `postgresql://`) is PostgreSQL; a
    /// `sqlite:` URL (`sqlite://data/cspm.sqlite`, `sqlite:cspm.sqlite`) or a plain
    /// file path is SQLite, opened like [`open`](Queue::open). For SQLite the queue's
    /// own settings (WAL, busy timeout, foreign keys, synchronous NORMAL, create if
    /// missing) override those of the URL.
    pub async fn open_url(url: &str, options: QueueOptions) -> Result<Queue> {
        match Backend::of_url(url) {
            Backend::Postgres => Queue::open_postgres(url, options).await,
            Backend::Sqlite => {
                let path = match url.strip_prefix("sqlite:") {
                    Some(rest) => {
                        let rest = rest.strip_prefix("//").unwrap_or(rest);
                        let rest = rest.split_once('?').map_or(rest, |(path, _)| path);
                        PathBuf::from(percent_decode(rest))
                    }
                    None => PathBuf::from(url),
                };
                Queue::open_sqlite(path, options).await
            }
        }
    }

    fn check_options(options: &QueueOptions) -> Result<()> {
        if options.readers == 0 {
            return Err(QueueError::InvalidOptions(
                "QueueOptions::readers must be at least 1".into(),
            ));
        }
        if options.writers == 0 {
            return Err(QueueError::InvalidOptions(
                "QueueOptions::writers must be at least 1".into(),
            ));
        }
        if options.max_attempts < 1 {
            return Err(QueueError::InvalidOptions(
                "QueueOptions::max_attempts must be at least 1".into(),
            ));
        }
        Ok(())
    }

    async fn open_sqlite(path: PathBuf, options: QueueOptions) -> Result<Queue> {
        Queue::check_options(&options)?;
        sqlx::any::install_default_drivers();
        let url = format!(
            "sqlite://{}?mode=rwc",
            percent_encode(&path.to_string_lossy())
        );
        let connect: AnyConnectOptions = url.parse()?;
        // The `Any` driver takes SQLite's settings from the URL only, so the ones a URL
        // cannot carry are set on every new connection.
        let pragmas = format!(
            "PRAGMA busy_timeout = {}; PRAGMA foreign_keys = ON; PRAGMA synchronous = NORMAL;",
            options.busy_timeout.as_millis()
        );

        // The single writer. It stays open for the life of the queue, so the WAL and
        // shared-memory files persist for the readers.
        let writer_pragmas = format!("{pragmas} PRAGMA journal_mode = WAL;");
        let writer = AnyPoolOptions::new()
            .max_connections(1)
            .min_connections(1)
            .idle_timeout(None)
            .max_lifetime(None)
            .acquire_timeout(options.busy_timeout * 2)
            .after_connect(move |conn, _| {
                let sql = writer_pragmas.clone();
                Box::pin(async move {
                    conn.execute(sqlx::AssertSqlSafe(sql)).await?;
                    Ok(())
                })
            })
            .connect_with(connect.clone())
            .await?;
        migrator(Backend::Sqlite).run(&writer).await?;

        let reader_pragmas = format!("{pragmas} PRAGMA query_only = ON;");
        let reader = AnyPoolOptions::new()
            .max_connections(options.readers)
            .acquire_timeout(options.busy_timeout * 2)
            .after_connect(move |conn, _| {
                let sql = reader_pragmas.clone();
                Box::pin(async move {
                    conn.execute(sqlx::AssertSqlSafe(sql)).await?;
                    Ok(())
                })
            })
            .connect_with(connect)
            .await?;

        tracing::debug!(path = %path.display(), "queue opened on SQLite");
        Ok(Queue {
            writer,
            reader,
            backend: Backend::Sqlite,
            options: Arc::new(options),
            notify: Arc::new(Notify::new()),
            path: Some(Arc::new(path)),
        })
    }

    /// Without the `postgres` feature there is no PostgreSQL driver to open `url` with.
    #[cfg(not(feature = "postgres"))]
    async fn open_postgres(_url: &str, options: QueueOptions) -> Result<Queue> {
        Queue::check_options(&options)?;
        Err(QueueError::NotBuilt {
            backend: "PostgreSQL",
            feature: "postgres",
        })
    }

    #[cfg(feature = "postgres")]
    async fn open_postgres(url: &str, options: QueueOptions) -> Result<Queue> {
        Queue::check_options(&options)?;
        sqlx::any::install_default_drivers();
        let connect: AnyConnectOptions = url.parse()?;
        // Reads and writes share one pool: PostgreSQL has no single-writer rule to
        // protect, and readers never block writers under MVCC.
        let pool = AnyPoolOptions::new()
            .max_connections(options.readers + options.writers)
            .acquire_timeout(options.busy_timeout * 2)
            .connect_with(connect)
            .await?;
        migrator(Backend::Postgres).run(&pool).await?;
        tracing::debug!("queue opened on PostgreSQL");
        Ok(Queue {
            writer: pool.clone(),
            reader: pool,
            backend: Backend::Postgres,
            options: Arc::new(options),
            notify: Arc::new(Notify::new()),
            path: None,
        })
    }

    /// The SQLite database file this queue was opened on (`None` on PostgreSQL).
    pub fn path(&self) -> Option<&Path> {
        self.path.as_deref().map(PathBuf::as_path)
    }

    /// The backend this queue runs on.
    pub fn backend(&self) -> Backend {
        self.backend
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

    /// Begins a write transaction. On SQLite, on the writer connection with `BEGIN
    /// IMMEDIATE`, so the write lock is taken up front (waiting up to the busy timeout)
    /// instead of on the first write; on PostgreSQL a plain (READ COMMITTED) one.
    pub(crate) async fn begin_write(&self) -> Result<Transaction<'static, Any>> {
        Ok(match self.backend {
            Backend::Sqlite => self.writer.begin_with("BEGIN IMMEDIATE").await?,
            Backend::Postgres => self.writer.begin().await?,
        })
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

/// A sweep or a job, by id: what [`require`] looks for.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Record {
    Sweep(i64),
    Job(i64),
}

/// `Ok` if the sweep or job exists, else [`QueueError::NotFound`]: on the reader pool,
/// or inside a write transaction.
pub(crate) async fn require<'e>(
    executor: impl Executor<'e, Database = Any>,
    record: Record,
) -> Result<()> {
    let (kind, id, sql) = match record {
        Record::Sweep(id) => ("sweep", id, "SELECT id FROM sweeps WHERE id = $1"),
        Record::Job(id) => ("job", id, "SELECT id FROM jobs WHERE id = $1"),
    };
    let found: Option<i64> = sqlx::query_scalar(sql)
        .bind(id)
        .fetch_optional(executor)
        .await?;
    match found {
        Some(_) => Ok(()),
        None => Err(QueueError::NotFound { kind, id }),
    }
}

/// `%`, `?` and `#` escaped, so a file name survives inside a `sqlite://` URL.
fn percent_encode(path: &str) -> String {
    path.replace('%', "%25")
        .replace('?', "%3F")
        .replace('#', "%23")
}

/// The inverse of [`percent_encode`] for any `%XX` escape.
fn percent_decode(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        let hex = bytes
            .get(i + 1..i + 3)
            .and_then(|h| std::str::from_utf8(h).ok())
            .and_then(|h| u8::from_str_radix(h, 16).ok());
        match (bytes[i], hex) {
            (b'%', Some(byte)) => {
                out.push(byte);
                i += 3;
            }
            (byte, _) => {
                out.push(byte);
                i += 1;
            }
        }
    }
    String::from_utf8_lossy(&out).into_owned()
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
    fn file_names_survive_the_sqlite_url() {
        let name = "/tmp/a 100%?#b.db";
        assert_eq!(percent_decode(&percent_encode(name)), name);
        assert_eq!(percent_decode("/tmp/x%20y"), "/tmp/x y");
    }

    #[test]
    fn the_url_scheme_picks_the_backend() {
        assert_eq!(
            Backend::of_url("postgres://u@127.0.0.1/db"),
            Backend::Postgres
        );
        assert_eq!(Backend::of_url("postgresql://u@h/db"), Backend::Postgres);
        assert_eq!(Backend::of_url("sqlite://cspm.db"), Backend::Sqlite);
        assert_eq!(Backend::of_url("data/cspm.db"), Backend::Sqlite);
    }

    /// Without the `postgres` feature a PostgreSQL URL is refused before any
    /// connection, with the feature that builds it in.
    #[tokio::test]
    async fn a_postgres_url_needs_the_postgres_feature() {
        assert!(Backend::Sqlite.is_built());
        assert_eq!(Backend::Postgres.is_built(), cfg!(feature = "postgres"));
        if cfg!(feature = "postgres") {
            return;
        }
        let e = Queue::open_url("postgres://u@127.0.0.1:1/db", QueueOptions::default())
            .await
            .unwrap_err();
        assert!(
            matches!(
                e,
                QueueError::NotBuilt {
                    feature: "postgres",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("`postgres` cargo feature"), "{e}");
    }

    #[test]
    fn duration_ms_rounds_tiny_durations_up() {
        assert_eq!(duration_ms(Duration::from_micros(10)), 1);
        assert_eq!(duration_ms(Duration::ZERO), 0);
        assert_eq!(duration_ms(Duration::from_secs(2)), 2000);
    }
}
