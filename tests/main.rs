//! The workspace's own tests, in one test binary (`cargo test -p cspm --test cspm`;
//! `-- load::` and the like pick a module): the end-to-end tests, which start the
//! real `cspm` binary, and the tidy tests, which read the tree. A module per file,
//! `common` what they share.

mod api;
mod auth;
mod cli;
mod common;
mod crash;
// On PostgreSQL, so with cspm's `postgres` feature only (`.ci/run` builds with
// `--all-features`); without it `cli::postgres_url_needs_the_postgres_feature` checks
// the refusal instead.
#[cfg(feature = "postgres")]
mod distributed;
mod faults;
mod imports;
mod load;
mod sweep;
mod tidy;
mod usage;
