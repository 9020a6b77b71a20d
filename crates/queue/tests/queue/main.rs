//! Integration tests for cspm-queue, on real SQLite files in temp dirs. The same
//! modules, but `open`, run on PostgreSQL as the test binary `postgres`
//! (`tests/postgres.rs`).

/// This binary's backend, for `support::open_queue`.
const POSTGRES: bool = false;

mod chains;
mod lifecycle;
mod migrations;
mod open;
mod reads;
mod support;
mod workers;
