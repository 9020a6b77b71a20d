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

/// Result alias for queue operations.
pub type Result<T, E = QueueError> = std::result::Result<T, E>;
