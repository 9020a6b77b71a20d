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

    /// The database URL names a backend this build of the queue was compiled
    /// without: a `postgres://` URL needs the crate's `postgres` feature.
    #[error(
        "this build has no {backend} driver: it needs the `{feature}` cargo feature \
         (e.g. `cargo build --features {feature}`)"
    )]
    NotBuilt {
        /// `"PostgreSQL"`.
        backend: &'static str,
        /// The cargo feature that builds it in, `"postgres"`.
        feature: &'static str,
    },
}

impl QueueError {
    /// Whether the database cannot serve the operation now but may later, so callers
    /// answer "unavailable, try again" (503) rather than "internal error", and workers
    /// retry:
    ///
    /// - no connection came free in time, the pool is closed, or talking to the server
    ///   failed (I/O);
    /// - SQLite: read-only, full (disk or `max_page_count`), locked past the busy
    ///   timeout, out of memory, failing I/O, cannot be opened (see
    ///   [`sqlite_code_is_unavailable`]);
    /// - PostgreSQL: the SQLSTATEs of [`sqlstate_is_unavailable`] (lost connections,
    ///   deadlocks and serialization failures, a full disk, too many connections,
    ///   shutdowns, a read-only database, lock and statement timeouts).
    ///
    /// Every other error (a constraint, a bad statement, a corrupt row) is our bug or
    /// the data's, and retrying would give it again.
    pub fn is_unavailable(&self) -> bool {
        match self {
            QueueError::Database(sqlx::Error::Database(e)) => {
                #[cfg(feature = "postgres")]
                if let Some(pg) = e.try_downcast_ref::<sqlx::postgres::PgDatabaseError>() {
                    return sqlstate_is_unavailable(pg.code());
                }
                e.try_downcast_ref::<sqlx::sqlite::SqliteError>().is_some()
                    && e.code()
                        .and_then(|c| c.parse::<i32>().ok())
                        .is_some_and(sqlite_code_is_unavailable)
            }
            QueueError::Database(
                sqlx::Error::Io(_) | sqlx::Error::PoolTimedOut | sqlx::Error::PoolClosed,
            ) => true,
            _ => false,
        }
    }
}

/// Whether a SQLite (extended) result code means the database cannot serve the
/// operation now: its low byte, the primary code, is BUSY (5), LOCKED (6), NOMEM (7),
/// READONLY (8), IOERR (10), FULL (13), CANTOPEN (14) or PROTOCOL (15).
pub fn sqlite_code_is_unavailable(code: i32) -> bool {
    matches!(code & 0xff, 5 | 6 | 7 | 8 | 10 | 13 | 14 | 15)
}

/// Whether a PostgreSQL SQLSTATE means the server cannot serve the operation now but
/// may later: the transaction was rolled back or never ran for a reason outside the
/// statement, and the same statement, retried on a (new) connection, can succeed.
/// Every queue write is one transaction, so retrying one is safe: a rolled-back write
/// left nothing behind.
///
/// | SQLSTATE | name | why it is transient |
/// |---|---|---|
/// | `08xxx` | connection exception | the connection broke or could not be made; a new one may work |
/// | `25006` | read_only_sql_transaction | a hot standby (writes wait for the fail-over) or a database set read-only, as some hosts do when its disk fills |
/// | `25P03` | idle_in_transaction_session_timeout | the server ended a session whose transaction stalled; the transaction was rolled back |
/// | `40001` | serialization_failure | a concurrent transaction won (SERIALIZABLE or REPEATABLE READ as the database's default), or a standby's recovery conflict; PostgreSQL's documented remedy is to retry |
/// | `40P01` | deadlock_detected | this transaction was chosen to break a lock cycle and rolled back; retry |
/// | `53xxx` | insufficient resources | disk full (`53100`), out of memory (`53200`), too many connections (`53300`), a configured limit such as `temp_file_limit` (`53400`): the server's state, which its operator fixes |
/// | `55P03` | lock_not_available | `lock_timeout` expired waiting for a row another transaction holds: SQLite's busy timeout |
/// | `57014` | query_canceled | `statement_timeout` expired (the queue's statements are small and indexed, so this is contention or an overloaded server) or an operator cancelled it |
/// | `57P01` | admin_shutdown | the server is shutting down or an operator terminated the connection |
/// | `57P02` | crash_shutdown | another server process crashed and the server is resetting |
/// | `57P03` | cannot_connect_now | the server is starting up, shutting down or in recovery |
/// | `57P05` | idle_session_timeout | the server closed an idle connection |
/// | `58030` | io_error | the server's I/O failed: SQLite's IOERR |
///
/// Not transient, though near: `40002` (a deferred constraint failed at commit: the
/// data's fault), `40003` (statement completion unknown: never sent by the server),
/// `57P04` (the database was dropped), `58P01`/`58P02` (files missing or duplicated in
/// the data directory), `XX` (internal error, corrupt data or index), and every
/// constraint (`23xxx`), syntax or permission (`42xxx`) or data (`22xxx`) error.
pub fn sqlstate_is_unavailable(sqlstate: &str) -> bool {
    matches!(sqlstate.get(..2), Some("08" | "53"))
        || matches!(
            sqlstate,
            "25006"
                | "25P03"
                | "40001"
                | "40P01"
                | "55P03"
                | "57014"
                | "57P01"
                | "57P02"
                | "57P03"
                | "57P05"
                | "58030"
        )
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

    #[test]
    fn the_sqlstate_table() {
        let transient = [
            ("08000", "connection_exception"),
            ("08003", "connection_does_not_exist"),
            ("08006", "connection_failure"),
            ("08001", "sqlclient_unable_to_establish_sqlconnection"),
            ("08P01", "protocol_violation"),
            ("25006", "read_only_sql_transaction"),
            ("25P03", "idle_in_transaction_session_timeout"),
            ("40001", "serialization_failure"),
            ("40P01", "deadlock_detected"),
            ("53000", "insufficient_resources"),
            ("53100", "disk_full"),
            ("53200", "out_of_memory"),
            ("53300", "too_many_connections"),
            ("53400", "configuration_limit_exceeded"),
            ("55P03", "lock_not_available"),
            ("57014", "query_canceled"),
            ("57P01", "admin_shutdown"),
            ("57P02", "crash_shutdown"),
            ("57P03", "cannot_connect_now"),
            ("57P05", "idle_session_timeout"),
            ("58030", "io_error"),
        ];
        for (code, name) in transient {
            assert!(sqlstate_is_unavailable(code), "{code} {name}");
        }
        let ours = [
            ("00000", "successful_completion"),
            ("22012", "division_by_zero"),
            ("22P02", "invalid_text_representation"),
            ("23505", "unique_violation"),
            ("23503", "foreign_key_violation"),
            ("25001", "active_sql_transaction"),
            ("25P02", "in_failed_sql_transaction"),
            ("28P01", "invalid_password"),
            ("3D000", "invalid_catalog_name"),
            ("40000", "transaction_rollback"),
            ("40002", "transaction_integrity_constraint_violation"),
            ("40003", "statement_completion_unknown"),
            ("42501", "insufficient_privilege"),
            ("42601", "syntax_error"),
            ("42P01", "undefined_table"),
            ("54000", "program_limit_exceeded"),
            ("55000", "object_not_in_prerequisite_state"),
            ("57000", "operator_intervention"),
            ("57P04", "database_dropped"),
            ("58000", "system_error"),
            ("58P01", "undefined_file"),
            ("XX000", "internal_error"),
            ("XX001", "data_corrupted"),
            ("XX002", "index_corrupted"),
            ("", "empty"),
            ("5", "truncated"),
        ];
        for (code, name) in ours {
            assert!(!sqlstate_is_unavailable(code), "{code} {name}");
        }
        // SQLite's table, primary and extended codes.
        for code in [5, 6, 7, 8, 10, 13, 14, 15, 261, 264, 266, 522, 1032, 3850] {
            assert!(sqlite_code_is_unavailable(code), "{code}");
        }
        for code in [1, 11, 19, 2067, 1555, 787, 20, 21, 23, 26] {
            assert!(!sqlite_code_is_unavailable(code), "{code}");
        }
    }
}
