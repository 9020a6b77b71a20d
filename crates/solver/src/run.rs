//! One solver run: a validated scene in, a [`RunOutput`] out. The dimension is
//! chosen here, once: the 1D solver (`crate::line`), the plane's
//! (`crate::plane`), the lattice in space (`crate::space`), each a state and
//! steppers of the one engine (`crate::engine`).

pub use crate::engine::{Control, ProbeValue, ReceiverSeries, RunOutput, Snapshot, Status};
use crate::scene::ValidScene;

/// Runs a scene to t_end (or blow-up, or cancellation).
pub fn run(scene: &ValidScene, control: &Control) -> RunOutput {
    if let Some(g) = scene.space() {
        return crate::space::run::run::<3>(scene, g.n, control);
    }
    if scene.plane().is_some() {
        return crate::plane::run::run(scene, control);
    }
    crate::line::run(scene, control)
}
