//! cspm-solver: the numerics core. The corrective smoothed particle method
//! (CSPM) and plain SPH for linear acoustics in 1D, 2D and 3D, after Zhang, Li
//! & Zhang (2017): scenes, particles, kernels, operators, the hybrid
//! meshfree-FDTD boundaries, exact solutions, the run engine, error metrics and
//! dispersion. One run at a time: sweeps, searches and jobs are cspm-study's.
//!
//! Pure computation: no async, no I/O, no environment, no global thread pool.
//! A caller builds a [`scene::ValidScene`], calls [`run::run`] and gets values back.
//!
//! ```
//! use cspm_solver::scene::{case, Limits, ValidScene};
//! let mut s = case("pulse").unwrap();
//! s.numerics.dx = 0.5;
//! s.numerics.t_end = 0.01;
//! s.output.times = vec![];
//! let scene = ValidScene::new(s, &Limits::default()).unwrap();
//! let out = cspm_solver::run::run(&scene, &Default::default());
//! assert_eq!(out.status, cspm_solver::run::Status::Ok);
//! ```

pub mod dispersion;
mod engine;
pub mod exact;
pub mod kernel;
mod line;
pub mod metrics;
pub mod operators;
pub mod plane;
pub mod pml;
pub mod report;
pub mod run;
pub mod scene;
pub mod space;

/// Identifies the numerical algorithm for result reuse: bump the revision whenever
/// a change can alter any result bit.
pub const SOLVER_VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "+r8");
