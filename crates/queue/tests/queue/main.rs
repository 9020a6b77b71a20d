//! Integration tests for cspm-queue, in one test binary: the same modules on SQLite
//! ([`sqlite`]: real files in temp dirs) and on PostgreSQL ([`postgres`]: a fresh schema
//! per test of the database `CSPM_TEST_POSTGRES_URL` names; `.ci/run` starts a server
//! and sets it). Without the variable every PostgreSQL test prints a notice and passes
//! without running. The PostgreSQL half is built with the crate's `postgres` feature
//! only (`cargo test --profile quick --workspace --all-features`, as `.ci/run` runs);
//! without it [`postgres_tests_need_the_postgres_feature`] says so.

#[cfg(feature = "postgres")]
use tokio::sync::RwLock;

// Each includes the same test modules (`#[path]`), for its backend.
#[cfg(feature = "postgres")]
#[allow(clippy::duplicate_mod)]
mod postgres;
#[allow(clippy::duplicate_mod)]
mod sqlite;

/// The one PostgreSQL database all the PostgreSQL tests use. A test on a schema of its
/// own holds it shared for as long as it runs (`support::fresh_postgres_schema`); the
/// tests that change the whole database for every connection to it (`postgres::database`:
/// read-only, a connection limit) hold it alone, so nothing else runs on it meanwhile.
#[cfg(feature = "postgres")]
static POSTGRES_DATABASE: RwLock<()> = RwLock::const_new(());

/// Built without the `postgres` feature, the PostgreSQL tests do not exist: a notice,
/// and a failure where they were meant to run (CI, or `CSPM_TEST_POSTGRES_URL` set),
/// rather than a green run that tested one backend.
#[cfg(not(feature = "postgres"))]
#[test]
fn postgres_tests_need_the_postgres_feature() {
    assert!(
        std::env::var_os("CI").is_none() && std::env::var_os("CSPM_TEST_POSTGRES_URL").is_none(),
        "the PostgreSQL queue tests are built with the `postgres` feature only: \
         cargo test --profile quick --workspace --all-features"
    );
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "skipped: the PostgreSQL queue tests need the `postgres` feature \
         (cargo test --profile quick --workspace --all-features)"
    );
}
