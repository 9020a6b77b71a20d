//! Space: the lattice run written once over the dimension `D` (a const
//! generic): particle clouds, cell lists and the CSPM and SPH operators
//! (`operators`), the lattice with its virtual layers and the walls' image rules
//! (`grid`), the pulse's exact solution with its images (`exact`), and the run
//! (`run`): the staggered leap-frog on (p, v) over the lattice's constant
//! stencil in opposite pairs, driven by the engine's loop. `domain.dims = 3`
//! runs here; the plane's run (`crate::plane`) keeps its specialised kernels
//! and side rules, and its operators are this module's at D = 2 to the bit.
//! `stable` builds `cspm-stable`, the skew and consistent operator for
//! disordered clouds.

pub mod exact;
pub mod grid;
pub mod images;
pub mod operators;
pub mod run;
pub mod stable;
