//! cspm-study: where the solver's sweeps meet the queue's jobs, so the HTTP API and
//! the binary share one data path.
//!
//! - [`plan`]: a submitted sweep body validated and expanded into a
//!   [`NewSweep`](cspm_queue::NewSweep) (one job per point, the stability plan
//!   stored beside it); [`job_of`](plan::job_of) is the one place a planned
//!   [`Point`](cspm_solver::sweep::Point) becomes a queue job, for sweep points and
//!   search follow-ups alike.
//! - [`executor`]: the solver as the queue's [`Executor`](cspm_queue::Executor): a
//!   claimed job is decoded once into a typed [`Point`](cspm_solver::sweep::Point).
//! - [`reads`]: a sweep's stored rows read back as convergence groups, the
//!   stability map and the target answer.
//!
//! JSON stays at the edges: the queue stores JSON, the solver works on types.

pub mod executor;
pub mod plan;
pub mod reads;

pub use executor::SolverExecutor;
pub use plan::{job_of, plan_sweep};
pub use reads::{cheapest_of, convergence_of, orders_of, stability_of};
