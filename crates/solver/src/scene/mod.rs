//! Scenes: everything one solver run needs, as a plain serde schema (TOML on disk,
//! JSON over HTTP), the built-in cases, dotted-path overrides, and validation into
//! a [`ValidScene`] ("parse, don't validate": the solver only ever sees a
//! validated scene).
//!
//! Layers, lowest first (each imports only those before it): `error` (why a
//! scene was refused), `schema` (the types and their defaults), `limits` (the
//! configured bounds and the checks every dimension shares), `cases` (the
//! built-in scenes), `plane` and `space` (what a 2D and a 3D scene add and their
//! validation), `valid`
//! (`ValidScene`: the 1D validation and the door for every dimension),
//! `overrides` (dotted paths on a scene's JSON and their resolution). The exact
//! solutions (`crate::exact`) sit between `limits` and `valid`: validation
//! counts their terms.

mod cases;
pub mod error;
pub mod layer;
mod limits;
mod overrides;
mod plane;
pub mod schema;
mod space;
mod valid;

pub use cases::{case, CASES};
pub use error::{ErrorKind, Limit, SceneError};
pub use limits::Limits;
pub use overrides::{
    expand_key, explain_unknown_key, follow_t_end, merge, names_times, parse_value, resolve,
    resolve_scene, set_path, SHORT_KEYS,
};
pub use plane::PlaneGrid;
pub use schema::*;
pub use space::SpaceGrid;
pub use valid::ValidScene;

#[cfg(test)]
mod tests;
