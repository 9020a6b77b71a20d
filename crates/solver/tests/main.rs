//! The solver's integration tests, one binary (one link, one run): the paper's
//! results, the walls, the scenes beyond the paper, the plane, three
//! dimensions, probes (and receivers in 2D and 3D), reports, runs without an
//! exact solution, every shortcut against its switched-off path,
//! stress and random scenes, and the contract with callers. Each module says
//! what it checks; `common` holds the helpers they share. Proptest keeps its
//! regressions for a module here in `proptest-regressions/<module>.txt` (its
//! default beside a `main.rs`).

mod common;

mod boundaries;
mod control;
mod no_exact;
mod paper;
mod plane;
mod pml;
mod points;
mod probes;
mod reported;
mod scenes;
mod skips;
mod space;
mod sph_printed;
mod stability;
