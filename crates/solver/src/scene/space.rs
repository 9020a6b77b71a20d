//! 3D scenes (`domain.dims = 3`): the fields only they take, and their
//! validation into what `ValidScene` keeps (the lattice, dx, dt, the snapshot
//! steps). A 3D scene is a 2D one with a third extent, `back` and `front` sides
//! and `wave.z0`; what the 3D run does not take is refused naming the field.

use super::error::SceneError;
use super::limits::{
    extent, finite, lattice_counts, numerics_bounds, positive, snapshot_steps, time_steps, Budget,
    Limits,
};
use super::schema::{
    space_sides, BoundaryKind, BoundaryVariant, Integrator, Kinematics, LatticeKind, Method, Scene,
    WaveKind,
};

/// A 3D scene's lattice of fluid particles (walls included), x fastest, then y,
/// then z, from `(x_min, y_min, z_min)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SpaceGrid {
    /// Particles along x, y and z.
    pub n: [usize; 3],
}

/// What validation derives from a 3D scene.
pub(crate) struct Derived {
    pub(crate) grid: SpaceGrid,
    pub(crate) dx: f64,
    pub(crate) steps: u64,
    pub(crate) dt: f64,
    pub(crate) snapshot_steps: Vec<u64>,
}

/// A scene of fewer dimensions must not carry the fields of the third.
pub(crate) fn refuse_below_3d(s: &Scene) -> Result<(), SceneError> {
    let only = |field: &str, given: bool| {
        if given {
            Err(SceneError::new(
                field,
                "applies to 3D scenes only (domain.dims = 3)",
            ))
        } else {
            Ok(())
        }
    };
    only("domain.z_min", s.domain.z_min.is_some())?;
    only("domain.z_max", s.domain.z_max.is_some())?;
    only("boundary.back", s.boundary.back.is_some())?;
    only("boundary.front", s.boundary.front.is_some())?;
    only("wave.z0", s.wave.z0.is_some())
}

fn refuse(field: &str, given: bool, why: &str) -> Result<(), SceneError> {
    if given {
        Err(SceneError::new(field, format!("not in 3D scenes: {why}")))
    } else {
        Ok(())
    }
}

/// Validates a 3D scene under `limits`.
pub(crate) fn validate(s: &Scene, limits: &Limits) -> Result<Derived, SceneError> {
    let m = &s.medium;
    positive("medium.c0", m.c0)?;
    positive("medium.rho0", m.rho0)?;
    refuse(
        "medium.layers",
        !m.layers.is_empty(),
        "layered media are 1D only",
    )?;
    let d = &s.domain;
    let extents = [
        extent("domain.x_min", "domain.x_max", d.x_min, d.x_max, "box")?,
        extent("domain.y_min", "domain.y_max", d.y_min(), d.y_max(), "box")?,
        extent("domain.z_min", "domain.z_max", d.z_min(), d.z_max(), "box")?,
    ];
    let w = &s.wave;
    if w.kind != WaveKind::Gaussian {
        return Err(SceneError::new(
            "wave.kind",
            "a 3D scene takes the gaussian pulse (at rest, spreading spherically), whose \
             exact solution is closed-form",
        ));
    }
    finite("wave.x0", w.x0)?;
    for (field, v) in [("wave.y0", w.y0), ("wave.z0", w.z0)] {
        if let Some(v) = v {
            finite(field, v)?;
        }
    }
    refuse(
        "wave.direction_deg",
        w.direction_deg.is_some(),
        "the gaussian pulse is radial",
    )?;
    refuse(
        "wave.direction",
        w.direction != super::schema::Direction::Right,
        "the gaussian pulse starts at rest and spreads radially",
    )?;
    w.validate()?;
    for (field, b) in space_sides(s) {
        super::layer::validate(field, &b)?;
        let wall = matches!(b.kind, BoundaryKind::Rigid | BoundaryKind::Soft);
        if !wall {
            return Err(SceneError::new(
                format!("{field}.kind"),
                "in 3D the sides are walls, rigid or soft (images about the wall); make them \
                 far enough that the pulse does not reach them for a free field",
            ));
        }
        if b.variant.is_some_and(|v| v != BoundaryVariant::Image) {
            return Err(SceneError::new(
                format!("{field}.variant"),
                "in 3D a wall is its images (variant image)",
            ));
        }
        if b.signal.is_some() {
            return Err(SceneError::new(
                format!("{field}.signal"),
                "there are no source sides in 3D",
            ));
        }
    }
    let n = &s.numerics;
    if !matches!(
        n.method,
        Method::Cspm | Method::CspmFull | Method::CspmStable | Method::Sph
    ) {
        return Err(SceneError::new(
            "numerics.method",
            "in 3D the methods are cspm, cspm-full, cspm-stable (cspm-full on the lattice) and sph",
        ));
    }
    refuse(
        "numerics.integrator",
        n.integrator != Integrator::Leapfrog,
        "the 3D run takes the staggered leapfrog only",
    )?;
    refuse(
        "numerics.kinematics",
        n.kinematics != Kinematics::Fixed,
        "particles are fixed in 3D (the linear equations' own frame)",
    )?;
    refuse(
        "numerics.jitter",
        n.jitter != 0.0,
        "the 3D run is on the lattice (disordered clouds run in 1D and 2D)",
    )?;
    refuse(
        "numerics.cloud",
        !n.cloud.is_lattice(),
        "the 3D run is on the lattice (relaxed clouds run in 2D)",
    )?;
    refuse(
        "numerics.lattice",
        n.lattice.is_some_and(|l| l != LatticeKind::Square),
        "the 3D lattice is cubic",
    )?;
    refuse(
        "output.samples",
        s.output.samples != 0,
        "field samples lie on a 1D line",
    )?;
    let (dx, cfl, t_end) = numerics_bounds(n)?;
    // One spacing along every axis, boundary layers on the walls: every extent
    // must be a whole multiple of it (as in 2D).
    let rule = "in 3D every extent must be a whole multiple of dx";
    let counts = lattice_counts(&extents, dx, rule, n.h_ratio, limits)?;
    let grid = SpaceGrid {
        n: [counts[0], counts[1], counts[2]],
    };
    let dx_run = extents[0] / (grid.n[0] - 1) as f64;
    let (steps, dt) = time_steps(t_end, cfl * dx_run / m.c0, limits)?;
    let bounds = [
        (d.x_min, d.x_max),
        (d.y_min(), d.y_max()),
        (d.z_min(), d.z_max()),
    ];
    let receiver_samples = super::limits::points(&s.output, 3, bounds, steps, t_end, limits)?;
    let snapshot_steps = snapshot_steps(&s.output.times, t_end, steps, dt, limits)?;
    // The work: a 3D step costs about ten 1D particle-steps (four fields over
    // three times the plane's neighbours), and the exact solution (closed form)
    // at each snapshot and receiver sample; the fields: x, y, z, p and exact p.
    Budget {
        fields: s.output.fields.then_some(5.0),
        fluid: grid.n.iter().product(),
        snapshots: snapshot_steps.len(),
        steps,
        images: crate::space::exact::image_count(s, if s.output.exact { t_end } else { 0.0 }),
        max_images: crate::exact::MAX_IMAGES,
        exact: s.output.exact,
        step_cost: 10.0,
        exact_cost: 4.0,
        receiver_samples,
    }
    .check(limits)?;
    Ok(Derived {
        grid,
        dx: dx_run,
        steps,
        dt,
        snapshot_steps,
    })
}
