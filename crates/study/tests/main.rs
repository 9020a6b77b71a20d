//! cspm-study's integration tests, one binary: `stored` pins what the study
//! layer stores and serves (identity hashes, plans, chain states, reads) against
//! what it stored before, `identity` that scenes keep their identity across the
//! solver's revisions, `sweeps` the points a sweep body expands into.

mod identity;
mod stored;
mod sweeps;
