//! Integration tests for cspm-queue, on real SQLite files in temp dirs.

mod chains;
mod lifecycle;
mod open;
mod reads;
mod support;
mod workers;
