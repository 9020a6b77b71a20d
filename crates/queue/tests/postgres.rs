//! The queue's integration tests (`tests/queue/`) again, on PostgreSQL: the same test
//! functions, each on a fresh schema of the database `CSPM_TEST_POSTGRES_URL` names
//! (`.ci/run` starts a server and sets it). Without the variable every test prints a
//! notice and passes without running. `tests/queue/open.rs` stays SQLite-only: it is
//! about files and WAL; `tests/queue/unavailable.rs` is PostgreSQL-only: the server
//! states that are "unavailable, try again" (the whole-database ones are in
//! `tests/postgres_database.rs`).

/// This binary's backend, for `support::open_queue`.
const POSTGRES: bool = true;

#[path = "queue/chains.rs"]
mod chains;
#[path = "queue/lifecycle.rs"]
mod lifecycle;
#[path = "queue/migrations.rs"]
mod migrations;
#[path = "queue/reads.rs"]
mod reads;
#[path = "queue/support.rs"]
mod support;
#[path = "queue/unavailable.rs"]
mod unavailable;
#[path = "queue/workers.rs"]
mod workers;
