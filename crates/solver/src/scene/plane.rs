//! 2D scenes (`domain.dims = 2`): the built-in cases, the fields only they take,
//! and their validation into what `ValidScene` keeps (the lattice, dx, dt, the
//! snapshot steps). The scene schema itself is `crate::scene`'s: a 2D scene is a
//! scene with a second extent, two more sides and a direction.

use super::error::SceneError;
use super::limits::{
    extent, finite, lattice_counts, numerics_bounds, positive, snapshot_steps, time_steps, Budget,
    Limits,
};
use super::schema::{
    plane_sides as sides, Boundary, BoundaryKind, BoundaryVariant, Direction, Integrator,
    Kinematics, Method, Scene, WaveKind,
};

/// A 2D scene's lattice of fluid particles (walls included), row by row from
/// `(x_min, y_min)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlaneGrid {
    /// Particles along x.
    pub nx: usize,
    /// Particles along y.
    pub ny: usize,
}

/// What validation derives from a 2D scene.
pub(crate) struct Derived {
    pub(crate) grid: PlaneGrid,
    pub(crate) dx: f64,
    pub(crate) steps: u64,
    pub(crate) dt: f64,
    pub(crate) snapshot_steps: Vec<u64>,
}

fn only_2d(field: &str, given: bool) -> Result<(), SceneError> {
    if given {
        Err(SceneError::new(
            field,
            "applies to 2D scenes only (domain.dims = 2)",
        ))
    } else {
        Ok(())
    }
}

/// A 1D scene must not carry the fields of the plane.
pub(crate) fn refuse_in_1d(s: &Scene) -> Result<(), SceneError> {
    only_2d("domain.y_min", s.domain.y_min.is_some())?;
    only_2d("domain.y_max", s.domain.y_max.is_some())?;
    only_2d("boundary.bottom", s.boundary.bottom.is_some())?;
    only_2d("boundary.top", s.boundary.top.is_some())?;
    only_2d("wave.y0", s.wave.y0.is_some())?;
    only_2d("wave.direction_deg", s.wave.direction_deg.is_some())?;
    only_2d("numerics.lattice", s.numerics.lattice.is_some())?;
    // An evenly spaced line is the lattice: a relaxed cloud is a 2D cloud.
    only_2d("numerics.cloud", !s.numerics.cloud.is_lattice())?;
    if s.numerics.method == Method::CspmFull {
        return Err(SceneError::new(
            "numerics.method",
            "cspm-full (the full 2x2 corrective matrix) is a 2D method; in 1D it is cspm",
        ));
    }
    if s.numerics.method == Method::CspmStable {
        return Err(SceneError::new(
            "numerics.method",
            "cspm-stable is built in 2D; in 1D take cspm-adjoint (skew, energy-conserving)",
        ));
    }
    Ok(())
}

/// What is not built in 2D yet, or has no meaning there.
fn refuse_in_2d(field: &str, given: bool, why: &str) -> Result<(), SceneError> {
    if given {
        Err(SceneError::new(field, format!("not in 2D scenes: {why}")))
    } else {
        Ok(())
    }
}

/// Validates a 2D scene under `limits`.
pub(crate) fn validate(s: &Scene, limits: &Limits) -> Result<Derived, SceneError> {
    let m = &s.medium;
    positive("medium.c0", m.c0)?;
    positive("medium.rho0", m.rho0)?;
    refuse_in_2d(
        "medium.layers",
        !m.layers.is_empty(),
        "layered media are 1D only",
    )?;
    let d = &s.domain;
    let width = extent(
        "domain.x_min",
        "domain.x_max",
        d.x_min,
        d.x_max,
        "rectangle",
    )?;
    let height = extent(
        "domain.y_min",
        "domain.y_max",
        d.y_min(),
        d.y_max(),
        "rectangle",
    )?;
    validate_wave(s)?;
    for (field, b) in sides(s) {
        validate_side(s, field, &b)?;
    }
    let n = &s.numerics;
    match n.method {
        Method::Cspm | Method::CspmFull | Method::CspmStable | Method::Sph => {}
        Method::SphPrinted | Method::CspmAdjoint => {
            return Err(SceneError::new(
                "numerics.method",
                "in 2D the methods are cspm, cspm-full, cspm-stable and sph",
            ))
        }
    }
    refuse_in_2d(
        "numerics.integrator",
        n.integrator != Integrator::Leapfrog,
        "the 2D run takes the staggered leapfrog only",
    )?;
    refuse_in_2d(
        "numerics.kinematics",
        n.kinematics != Kinematics::Fixed,
        "particles are fixed in 2D (the linear equations' own frame)",
    )?;
    refuse_in_2d(
        "output.samples",
        s.output.samples != 0,
        "field samples lie on a 1D line",
    )?;
    let (dx, cfl, t_end) = numerics_bounds(n)?;
    // One spacing in both directions, with the boundary rows on the walls: both
    // extents must be whole multiples of it (in 1D dx shrinks to fit; in 2D one
    // dx cannot fit two extents in general, so the scene must).
    let rule = "in 2D both extents must be whole multiples of dx";
    let n = lattice_counts(&[width, height], dx, rule, n.h_ratio, limits)?;
    let (nx, ny) = (n[0], n[1]);
    // The layers' particles are stepped as the fluid's: the budget counts them.
    let [left, right, bottom, top] = sides(s).map(|(_, b)| super::layer::Layer::rows(&b));
    let stepped = (nx + left + right) * (ny + bottom + top);
    if stepped > limits.max_particles {
        let field = sides(s)
            .into_iter()
            .find(|(_, b)| b.kind == BoundaryKind::Pml)
            .map_or("numerics.dx".to_string(), |(f, _)| format!("{f}.thickness"));
        return Err(SceneError::over_limit(
            super::error::Limit::MaxParticles,
            field,
            format!(
                "the layers make {stepped} particles ({nx} x {ny} fluid), over the limit of {}",
                limits.max_particles
            ),
        ));
    }
    let dx_run = width / (nx - 1) as f64;
    let (steps, dt) = time_steps(t_end, cfl * dx_run / m.c0, limits)?;
    let extents = [(d.x_min, d.x_max), (d.y_min(), d.y_max()), (0.0, 0.0)];
    let receiver_samples = super::limits::points(&s.output, 2, extents, steps, t_end, limits)?;
    let snapshot_steps = snapshot_steps(&s.output.times, t_end, steps, dt, limits)?;
    // The work: the steps (a 2D step costs about five 1D particle-steps: three
    // fields over twice the neighbours), and the exact solution at each snapshot
    // and receiver sample; the fields: x, y, p and exact p.
    Budget {
        fields: s.output.fields.then_some(4.0),
        fluid: stepped,
        snapshots: snapshot_steps.len(),
        steps,
        images: if s.output.exact {
            crate::plane::exact::image_count(s, t_end)
        } else {
            crate::plane::exact::initial_image_count(s)
        },
        max_images: crate::exact::MAX_IMAGES,
        exact: s.output.exact,
        step_cost: 5.0,
        exact_cost: 16.0,
        receiver_samples,
    }
    .check(limits)?;
    Ok(Derived {
        grid: PlaneGrid { nx, ny },
        dx: dx_run,
        steps,
        dt,
        snapshot_steps,
    })
}

fn validate_wave(s: &Scene) -> Result<(), SceneError> {
    let w = &s.wave;
    finite("wave.x0", w.x0)?;
    if let Some(y0) = w.y0 {
        finite("wave.y0", y0)?;
    }
    match w.kind {
        WaveKind::None => {
            return Err(SceneError::new(
                "wave.kind",
                "a 2D scene needs a wave (there are no source sides in 2D)",
            ))
        }
        WaveKind::Gaussian => {
            if w.direction_deg.is_some() {
                return Err(SceneError::new(
                    "wave.direction_deg",
                    "the gaussian pulse in 2D is radial (it starts at rest and spreads); a \
                     direction applies to plane waves (gaussian-modulated, packet, ricker)",
                ));
            }
            if w.direction != Direction::Right {
                return Err(SceneError::new(
                    "wave.direction",
                    "the gaussian pulse in 2D starts at rest and spreads radially",
                ));
            }
        }
        WaveKind::GaussianModulated | WaveKind::Packet | WaveKind::Ricker => {
            if let Some(a) = w.direction_deg {
                finite("wave.direction_deg", a)?;
                if !(-360.0..=360.0).contains(&a) {
                    return Err(SceneError::new(
                        "wave.direction_deg",
                        format!("must be in [-360, 360] degrees, got {a}"),
                    ));
                }
            }
        }
    }
    // The shape's own fields, as in 1D.
    w.validate()
}

fn validate_side(s: &Scene, field: &str, b: &Boundary) -> Result<(), SceneError> {
    super::layer::validate(field, b)?;
    if b.kind == BoundaryKind::Pml {
        // The layer's split of p takes the x part of the divergence on its own,
        // which the lattice's constant stencil gives row by row.
        let n = &s.numerics;
        if !n.on_lattice() {
            return Err(SceneError::new(
                format!("{field}.kind"),
                "a perfectly matched layer is built on the lattice (numerics.cloud = \
                 \"lattice\", no jitter)",
            ));
        }
        if !n.skip.resolve().uniform_stencil {
            return Err(SceneError::new(
                "numerics.skip.uniform_stencil",
                "a perfectly matched layer steps on the lattice's constant stencil; keep it on",
            ));
        }
    }
    if let Some(v) = b.variant {
        let ok = match b.kind {
            BoundaryKind::Incident => matches!(v, BoundaryVariant::Exact | BoundaryVariant::Mur),
            BoundaryKind::Soft | BoundaryKind::Rigid => v == BoundaryVariant::Image,
            BoundaryKind::Absorbing => v == BoundaryVariant::Mur,
            BoundaryKind::Source => false,
            BoundaryKind::Pml => v == BoundaryVariant::SplitField,
        };
        if !ok {
            return Err(SceneError::new(
                format!("{field}.variant"),
                "in 2D the variants are incident: mur (default) or exact, soft and rigid: \
                 image, absorbing: mur, pml: split-field",
            ));
        }
    }
    if b.signal.is_some() {
        return Err(SceneError::new(
            format!("{field}.signal"),
            "there are no source sides in 2D",
        ));
    }
    let pulse = s.wave.kind == WaveKind::Gaussian;
    match b.kind {
        BoundaryKind::Source => Err(SceneError::new(
            format!("{field}.kind"),
            "there are no source sides in 2D (kinds: incident, soft, rigid, absorbing, pml)",
        )),
        BoundaryKind::Incident if pulse => Err(SceneError::new(
            format!("{field}.kind"),
            "an incident side carries a plane wave's exact values; for the gaussian pulse \
             take absorbing (the free field leaves) or a wall",
        )),
        BoundaryKind::Soft | BoundaryKind::Rigid if !pulse => Err(SceneError::new(
            format!("{field}.kind"),
            "walls in 2D take the gaussian pulse, whose exact solution is its images; a plane \
             wave's sides are incident or absorbing",
        )),
        _ => Ok(()),
    }
}
