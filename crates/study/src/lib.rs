//! cspm-study: studies as jobs. What a study asks for (a sweep of scenes, a
//! stability search, a target search) planned into the queue's jobs and chains
//! of jobs, the solver as the queue's executor, and the stored runs read back as
//! convergence, stability and the cheapest configuration, so the HTTP API and
//! the binary share one data path. It knows scenes and results, never
//! particles: the numerics are cspm-solver's.
//!
//! - [`sweep`]: a sweep body ([`SweepSpec`](sweep::SweepSpec)) validated and
//!   expanded into planned points, and the plan stored beside them.
//! - [`chain`]: the chain vocabulary: a planned [`Point`](chain::Point) and its
//!   identity hash, the [`Chain`](chain::Chain) state a job carries, the
//!   [`follow_up`](chain::follow_up) of a finished job, the stored
//!   [`StabilityPlan`](chain::StabilityPlan).
//! - [`search`]: the stability search (`search` in a sweep) and its
//!   [`Bisection`](search::Bisection) state.
//! - [`target`] and [`cheapest`]: the target search (`target` in a sweep) and
//!   its [`TargetChain`](target::TargetChain) state; the search itself, which
//!   `cspm bench --target` also runs.
//! - [`convergence`] and [`verify`]: convergence groups and space and time
//!   orders of stored results; the verification maths they use.
//! - [`stability`] and [`target_map`]: the stability map and the target answer
//!   read from a sweep's plan and stored runs.
//! - [`plan`], [`executor`], [`reads`]: the edges with the queue. A submitted
//!   body becomes a [`NewSweep`](cspm_queue::NewSweep) ([`job_of`](plan::job_of)
//!   is the one place a planned point becomes a queue job), a claimed job is
//!   decoded once into a typed point and run, stored rows become the reads'
//!   inputs.
//!
//! JSON stays at the edges: the queue stores JSON, the study and the solver work
//! on types.

pub mod chain;
pub mod cheapest;
pub mod convergence;
pub mod executor;
pub mod plan;
pub mod reads;
pub mod search;
pub mod stability;
pub mod sweep;
pub mod target;
pub mod target_map;
pub mod verify;

pub use executor::SolverExecutor;
pub use plan::{job_of, plan_sweep};
pub use reads::{cheapest_of, convergence_of, orders_of, stability_of};
