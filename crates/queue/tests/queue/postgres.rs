//! The queue's tests again, on PostgreSQL: the same test functions, each on a fresh
//! schema of the database `CSPM_TEST_POSTGRES_URL` names. `open.rs` stays SQLite-only:
//! it is about files and WAL; `unavailable.rs` and `database.rs` are PostgreSQL-only:
//! the server states that are "unavailable, try again", those one schema can take and
//! those of the whole database.

/// This module's backend, for `support::open_queue`.
const POSTGRES: bool = true;

#[path = "chains.rs"]
mod chains;
#[path = "database.rs"]
mod database;
#[path = "lifecycle.rs"]
mod lifecycle;
#[path = "migrations.rs"]
mod migrations;
#[path = "reads.rs"]
mod reads;
#[path = "support.rs"]
mod support;
#[path = "unavailable.rs"]
mod unavailable;
#[path = "workers.rs"]
mod workers;
