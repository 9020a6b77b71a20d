//! A perfectly matched layer's fields as a scene gives them (`boundary.<side>.kind
//! = "pml"`): their defaults, their bounds and their validation. What a layer
//! does to the fields, its profile and damping, is the numerics' (`crate::pml`).

use super::{Boundary, BoundaryKind, SceneError};

/// Rows of particles a 2D layer adds when `thickness` is not given: 16 sends
/// back 2.6e-4 of the pulse and 2.2e-4 to 3.8e-4 of plane waves at 0 to 45
/// degrees at dx 0.1 for 17 % more run time on pulse2d; 8 rows, at their own
/// defaults ([`THIN`]), 6.6e-3 to 9.3e-3 (docs/validation/pml.md).
pub const DEFAULT_THICKNESS: u32 = 16;
/// A 1D end's rows when `thickness` is not given: the `absorbing` case's
/// pulse (a 6.3 m wavelength at dx 0.04) comes back at 2.0e-3 Pa from 16 rows,
/// 1.2e-4 from 32 and 1.4e-5 from 64 (Mur's end: 1.1e-4), and a 1D row costs
/// little (docs/validation/pml.md).
pub const DEFAULT_THICKNESS_1D: u32 = 64;
/// The profile's m when `profile_order` is not given, for a layer of at least
/// [`THIN`] rows.
pub const DEFAULT_PROFILE_ORDER: f64 = 3.0;
/// The design reflection R0 when `reflection` is not given, for a layer of at
/// least [`THIN`] rows.
pub const DEFAULT_REFLECTION: f64 = 1e-6;
/// A layer thinner than this takes [`THIN_PROFILE_ORDER`] and
/// [`THIN_REFLECTION`] by default. R0 = 1e-6 over few rows makes sigma_max dx /
/// c0 = (m + 1) ln(1 / R0) / (2 N) large (3.5 at 8 rows, m 3): the field falls
/// faster than the kernel resolves and the grading reflects. Measured at 8 rows,
/// dx 0.1, plane waves at 0, 30 and 45 degrees (docs/validation/pml.md): m 3,
/// R0 1e-6 sends back 3.1e-2, 2.3e-2, 1.5e-2; m 2, R0 5e-4 9.2e-3, 6.6e-3,
/// 9.3e-3, the least of the (m, R0) tried that is under 1e-2 at all three.
pub const THIN: u32 = 16;
/// The profile's m of a layer thinner than [`THIN`] rows.
pub const THIN_PROFILE_ORDER: f64 = 2.0;
/// The design reflection of a layer thinner than [`THIN`] rows.
pub const THIN_REFLECTION: f64 = 5e-4;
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
        let rows = b.thickness.unwrap_or(thickness);
        let (order, reflection) = if rows < THIN {
            (THIN_PROFILE_ORDER, THIN_REFLECTION)
        } else {
            (DEFAULT_PROFILE_ORDER, DEFAULT_REFLECTION)
        };
        (b.kind == BoundaryKind::Pml).then(|| Self {
            thickness: rows as usize,
            order: b.profile_order.unwrap_or(order),
            reflection: b.reflection.unwrap_or(reflection),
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
