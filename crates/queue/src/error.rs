//! The queue's typed error, [`QueueError`].

/// Everything that can go wrong in the queue.
#[derive(Debug, thiserror::Error)]
pub enum QueueError {
    /// The database (SQLite or PostgreSQL) reported an error (I/O, busy past the timeout, constraint, ...).
    #[error("database error: {0}")]
    Database(#[from] sqlx::Error),

    /// Applying the embedded migrations failed.
    #[error("migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),

    /// No sweep or job has this id.
    #[error("{kind} {id} not found")]
    NotFound {
        /// `"sweep"` or `"job"`.
        kind: &'static str,
        /// The id that was looked up.
        id: i64,
    },

    /// The attempt no longer holds the job's lease (it expired and was rescued, the job
    /// was claimed again, cancelled or finished): the write was refused and nothing was
    /// written.
    #[error("attempt {attempt} of job {job_id} no longer holds the lease")]
    Stale {
        /// The job the write was for.
        job_id: i64,
        /// The attempt (fencing token) that tried to write.
        attempt: i64,
    },

    /// A JSON value could not be serialized, or a stored JSON column could not be parsed.
    #[error("invalid JSON in {column}: {source}")]
    Json {
        /// Which value or column.
        column: &'static str,
        /// What serde_json said.
        source: serde_json::Error,
    },

    /// A stored value is not one this version of the queue knows (e.g. an unknown status).
    #[error("corrupt row: {0}")]
    Corrupt(String),

    /// A task of the worker loop panicked.
    #[error("worker task panicked: {0}")]
    WorkerPanicked(String),

    /// Options passed to the queue or the worker loop are unusable.
    #[error("invalid options: {0}")]
    InvalidOptions(String),
}

impl QueueError {
    /// Whether the database cannot serve the operation now but may later: it is
    /// read-only, full (disk or `max_page_count`), locked past the busy timeout, out
    /// of memory, failing I/O, cannot be opened, or no connection came free in time.
    /// Callers answer "unavailable, try again" rather than "internal error", and
    /// workers retry.
    pub fn is_unavailable(&self) -> bool {
        match self {
            QueueError::Database(sqlx::Error::Database(e)) => {
                // The extended result code; its low byte is the primary one.
                let primary = e
                    .code()
                    .and_then(|c| c.parse::<i32>().ok())
                    .map(|c| c & 0xff);
                // BUSY, LOCKED, NOMEM, READONLY, IOERR, FULL, CANTOPEN, PROTOCOL.
                matches!(primary, Some(5 | 6 | 7 | 8 | 10 | 13 | 14 | 15))
            }
            QueueError::Database(
                sqlx::Error::Io(_) | sqlx::Error::PoolTimedOut | sqlx::Error::PoolClosed,
            ) => true,
            _ => false,
        }
    }
}

/// Result alias for queue operations.
pub type Result<T, E = QueueError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::*;
    use sqlx::sqlite::SqliteConnectOptions;
    use sqlx::{ConnectOptions, Connection};

    /// Runs `sql` on a fresh in-memory connection with `pragmas`, expecting an error.
    async fn error_of(pragmas: &[(&str, &str)], sql: &'static str) -> QueueError {
        let mut options = SqliteConnectOptions::new().in_memory(true);
        for (k, v) in pragmas {
            options = options.pragma(k.to_string(), v.to_string());
        }
        let mut conn = options.connect().await.unwrap();
        sqlx::query("CREATE TABLE IF NOT EXISTS t (x BLOB)")
            .execute(&mut conn)
            .await
            .ok();
        let e = sqlx::query(sql).execute(&mut conn).await.unwrap_err();
        conn.close().await.ok();
        QueueError::Database(e)
    }

    #[tokio::test]
    async fn read_only_and_full_databases_are_unavailable_other_errors_are_not() {
        // SQLITE_READONLY, as a read-only file gives it.
        let e = error_of(&[("query_only", "ON")], "CREATE TABLE u (x)").await;
        assert!(e.is_unavailable(), "{e}");
        // SQLITE_FULL, as a full disk gives it: the file may not grow past 2 pages.
        let e = error_of(
            &[("max_page_count", "2")],
            "INSERT INTO t SELECT zeroblob(100000)",
        )
        .await;
        assert!(e.to_string().contains("full"), "{e}");
        assert!(e.is_unavailable(), "{e}");
        // A bad statement is our bug, not the database's state.
        let e = error_of(&[], "SELECT * FROM no_such_table").await;
        assert!(!e.is_unavailable(), "{e}");
        assert!(!QueueError::NotFound { kind: "job", id: 1 }.is_unavailable());
        assert!(QueueError::Database(sqlx::Error::PoolTimedOut).is_unavailable());
    }
}
