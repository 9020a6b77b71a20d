//! Integration tests for cspm-queue, in one test binary: the same modules on SQLite
//! ([`sqlite`]: real files in temp dirs) and on PostgreSQL ([`postgres`]: a fresh schema
//! per test of the database `CSPM_TEST_POSTGRES_URL` names; `.ci/run` starts a server
//! and sets it). Without the variable every PostgreSQL test prints a notice and passes
//! without running.

use tokio::sync::RwLock;

// Each includes the same test modules (`#[path]`), for its backend.
#[allow(clippy::duplicate_mod)]
mod postgres;
#[allow(clippy::duplicate_mod)]
mod sqlite;

/// The one PostgreSQL database all the PostgreSQL tests use. A test on a schema of its
/// own holds it shared for as long as it runs (`support::fresh_postgres_schema`); the
/// tests that change the whole database for every connection to it (`postgres::database`:
/// read-only, a connection limit) hold it alone, so nothing else runs on it meanwhile.
static POSTGRES_DATABASE: RwLock<()> = RwLock::const_new(());
