//! A perfectly matched layer's fields as a scene gives them (`boundary.<side>.kind
//! = "pml"`): their defaults, their bounds and their validation. What a layer
//! does to the fields, its profile and damping, is the numerics' (`crate::pml`).

use super::{Boundary, BoundaryKind, SceneError};

/// Rows of particles a 2D layer adds when `thickness` is not given: 16 sends
/// back 2.6e-4 of the pulse and 2.2e-4 to 3.8e-4 of plane waves at 0 to 45
/// degrees at dx 0.1 for 17 % more run time on pulse2d; 8 rows 1.5e-2 to
/// 3.1e-2 (docs/validation/pml.md).
pub const DEFAULT_THICKNESS: u32 = 16;
/// A 1D end's rows when `thickness` is not given: the `absorbing` case's
/// pulse (a 6.3 m wavelength at dx 0.04) comes back at 2.0e-3 Pa from 16 rows,
/// 1.2e-4 from 32 and 1.4e-5 from 64 (Mur's end: 1.1e-4), and a 1D row costs
/// little (docs/validation/pml.md).
pub const DEFAULT_THICKNESS_1D: u32 = 64;
/// The profile's m when `profile_order` is not given.
pub const DEFAULT_PROFILE_ORDER: f64 = 3.0;
/// The design reflection R0 when `reflection` is not given.
pub const DEFAULT_REFLECTION: f64 = 1e-6;
/// The thickest layer a scene may ask for: past it the layer outweighs any
/// domain the limits allow, and a thinner layer with a smoother profile serves.
pub const MAX_THICKNESS: u32 = 256;
/// The steepest profile: past a few the damping all sits in the last rows and
/// the grading reflects.
pub const MAX_PROFILE_ORDER: f64 = 8.0;

/// One side's layer, its fields resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layer {
    /// Rows of particles beyond the side.
    pub thickness: usize,
    /// The profile's exponent m.
    pub order: f64,
    /// The design reflection R0.
    pub reflection: f64,
}

impl Layer {
    /// The layer of a `pml` side in 2D, `None` for any other kind.
    pub fn of(b: &Boundary) -> Option<Self> {
        Self::with_default(b, DEFAULT_THICKNESS)
    }

    /// The layer of a `pml` end in 1D.
    pub fn of_end(b: &Boundary) -> Option<Self> {
        Self::with_default(b, DEFAULT_THICKNESS_1D)
    }

    fn with_default(b: &Boundary, thickness: u32) -> Option<Self> {
        (b.kind == BoundaryKind::Pml).then(|| Self {
            thickness: b.thickness.unwrap_or(thickness) as usize,
            order: b.profile_order.unwrap_or(DEFAULT_PROFILE_ORDER),
            reflection: b.reflection.unwrap_or(DEFAULT_REFLECTION),
        })
    }

    /// Rows a 2D side adds: its layer's thickness, 0 for a side that is no
    /// layer.
    pub fn rows(b: &Boundary) -> usize {
        Self::of(b).map_or(0, |l| l.thickness)
    }

    /// Rows a 1D end adds.
    pub fn end_rows(b: &Boundary) -> usize {
        Self::of_end(b).map_or(0, |l| l.thickness)
    }
}

/// Refuses a layer's fields on a side that is no layer, and a layer's values
/// out of range, naming the field (`field`: `boundary.<side>`).
pub fn validate(field: &str, b: &Boundary) -> Result<(), SceneError> {
    if b.kind != BoundaryKind::Pml {
        for (name, given) in [
            ("thickness", b.thickness.is_some()),
            ("profile_order", b.profile_order.is_some()),
            ("reflection", b.reflection.is_some()),
        ] {
            if given {
                return Err(SceneError::new(
                    format!("{field}.{name}"),
                    "applies to a perfectly matched layer (kind = \"pml\") only",
                ));
            }
        }
        return Ok(());
    }
    if let Some(t) = b.thickness {
        if !(1..=MAX_THICKNESS).contains(&t) {
            return Err(SceneError::new(
                format!("{field}.thickness"),
                format!("must be 1 to {MAX_THICKNESS} rows of particles, got {t}"),
            ));
        }
    }
    if let Some(m) = b.profile_order {
        if !(m.is_finite() && (0.0..=MAX_PROFILE_ORDER).contains(&m)) {
            return Err(SceneError::new(
                format!("{field}.profile_order"),
                format!("must be in [0, {MAX_PROFILE_ORDER}] (sigma ~ depth^m), got {m}"),
            ));
        }
    }
    if let Some(r) = b.reflection {
        if !(r.is_finite() && r > 0.0 && r < 1.0) {
            return Err(SceneError::new(
                format!("{field}.reflection"),
                format!("must be in (0, 1) (the design reflection R0), got {r}"),
            ));
        }
    }
    Ok(())
}
