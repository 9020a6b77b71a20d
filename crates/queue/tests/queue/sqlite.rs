//! The queue's tests on SQLite, each on a new file in a temp dir. All the modules but
//! `unavailable` and `database`, which are about a PostgreSQL server.

/// This module's backend, for `support::open_queue`.
const POSTGRES: bool = false;

#[path = "chains.rs"]
mod chains;
#[path = "lifecycle.rs"]
mod lifecycle;
#[path = "migrations.rs"]
mod migrations;
#[path = "open.rs"]
mod open;
#[path = "reads.rs"]
mod reads;
#[path = "support.rs"]
mod support;
#[path = "workers.rs"]
mod workers;
