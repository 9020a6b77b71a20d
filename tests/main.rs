//! The workspace's own tests, in one test binary (`cargo test -p cspm --test cspm`;
//! `-- load::` and the like pick a module): the end-to-end tests, which start the
//! real `cspm` binary, and the tidy tests, which read the tree. A module per file,
//! `common` what they share.

mod api;
mod auth;
mod cli;
mod common;
mod crash;
mod distributed;
mod faults;
mod imports;
mod load;
mod sweep;
mod tidy;
