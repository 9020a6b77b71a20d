//! The bounds every scene is checked against (`Limits`, configurable) and the
//! checks every dimension's validation shares: finite and positive numbers, the
//! numerics' ranges, the steps to t_end and the snapshot steps.

pub(crate) use super::error::{finite, positive};
use super::error::{Limit, SceneError};
use super::schema::Numerics;

/// Limits that keep one scene from exhausting memory or time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most fluid particles a scene may have. Default 2,000,000.
    pub max_particles: usize,
    /// Most time steps a scene may take. Default 50,000,000.
    pub max_steps: u64,
    /// Most snapshot times. Default 1,000.
    pub max_snapshots: usize,
    /// Most values the snapshot fields of one run may hold (`output.fields`: x, p
    /// and exact p per fluid particle and snapshot), so one stored report stays a
    /// bounded size. Default 3,000,000 (about 60 MB of JSON).
    pub max_field_values: usize,
    /// Most particle-steps (fluid particles times steps) one scene may take, so no
    /// valid scene asks for unbounded work. Default 2e11 (a few minutes on one core).
    pub max_particle_steps: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_particles: 2_000_000,
            max_steps: 50_000_000,
            max_snapshots: 1_000,
            max_field_values: 3_000_000,
            max_particle_steps: 200_000_000_000,
        }
    }
}

/// The extent `hi - lo` of one axis of a 2D or 3D domain, both ends finite and
/// `lo` below `hi` (`shape`: what is empty otherwise, "rectangle" or "box").
pub(crate) fn extent(
    lo_field: &str,
    hi_field: &str,
    lo: f64,
    hi: f64,
    shape: &str,
) -> Result<f64, SceneError> {
    finite(lo_field, lo)?;
    finite(hi_field, hi)?;
    if lo >= hi {
        return Err(SceneError::new(
            hi_field,
            format!("must exceed {lo_field} ({hi} <= {lo}): the {shape} is empty"),
        ));
    }
    Ok(hi - lo)
}

/// Fluid particles per axis at least on a 2D or 3D lattice (walls included).
const MIN_PER_AXIS: usize = 5;

/// The fluid particles along each axis of a 2D or 3D lattice of spacing `dx`
/// over `extents` (walls included): every extent a whole number of spacings
/// (`rule`: the sentence that says so), the product within
/// `limits.max_particles`, and at least as many along each axis as the image
/// rules read inside the walls at `h_ratio`.
pub(crate) fn lattice_counts(
    extents: &[f64],
    dx: f64,
    rule: &str,
    h_ratio: f64,
    limits: &Limits,
) -> Result<Vec<usize>, SceneError> {
    let mut cells = Vec::with_capacity(extents.len());
    for (&extent, axis) in extents.iter().zip(["x", "y", "z"]) {
        let c = extent / dx;
        let r = c.round();
        if (c - r).abs() > 1e-9 * c.max(1.0) {
            return Err(SceneError::new(
                "numerics.dx",
                format!(
                    "{dx} does not divide the {axis} extent {extent} m ({c:.6} spacings): {rule}"
                ),
            ));
        }
        cells.push(r);
    }
    let particles: f64 = cells.iter().map(|c| c + 1.0).product();
    let by_axis = |n: &[String]| n.join(" x ");
    if !(particles <= limits.max_particles as f64) {
        let n: Vec<String> = cells.iter().map(|c| format!("{:.0}", c + 1.0)).collect();
        return Err(SceneError::over_limit(
            Limit::MaxParticles,
            "numerics.dx",
            format!(
                "gives {particles:.0} particles ({}), over the limit of {}",
                by_axis(&n),
                limits.max_particles
            ),
        ));
    }
    let n: Vec<usize> = cells.iter().map(|&c| c as usize + 1).collect();
    // The image rules read as many rows inside the walls as the support reaches
    // beyond them.
    let least = MIN_PER_AXIS.max((2.0 * h_ratio).ceil() as usize + 1);
    if n.iter().any(|&k| k < least) {
        let each: Vec<String> = n.iter().map(|k| k.to_string()).collect();
        return Err(SceneError::new(
            "numerics.dx",
            format!(
                "leaves {} particles; at least {least} are needed along each axis at h/dx \
                 {h_ratio}",
                by_axis(&each)
            ),
        ));
    }
    Ok(n)
}

/// What a 2D or 3D lattice run will store and compute, against the limits.
pub(crate) struct Budget {
    /// Values stored per fluid particle and snapshot with `output.fields`
    /// (coordinates, p and exact p), `None` without fields.
    pub(crate) fields: Option<f64>,
    pub(crate) fluid: usize,
    pub(crate) snapshots: usize,
    pub(crate) steps: u64,
    /// Terms of the exact solution (the pulse and its images), and the most
    /// the solver sums; without an exact solution (`exact` false, the scene's
    /// `output.exact`), the terms of the initial field, evaluated at t = 0 only.
    pub(crate) images: usize,
    pub(crate) max_images: usize,
    pub(crate) exact: bool,
    /// A step's cost per fluid particle, and one exact-solution term's, in 1D
    /// particle-steps.
    pub(crate) step_cost: f64,
    pub(crate) exact_cost: f64,
    /// Receiver samples over the run (each an exact-solution evaluation).
    pub(crate) receiver_samples: f64,
}

impl Budget {
    /// The stored fields, the exact solution's terms and the work within the
    /// limits, each refusal naming its field.
    pub(crate) fn check(&self, limits: &Limits) -> Result<(), SceneError> {
        let (fluid, snaps) = (self.fluid, self.snapshots);
        if let Some(per) = self.fields {
            let values = per * fluid as f64 * snaps as f64;
            if !(values <= limits.max_field_values as f64) {
                return Err(SceneError::over_limit(
                    Limit::MaxFieldValues,
                    "output.fields",
                    format!(
                        "would store {values:.0} values ({fluid} particles at {snaps} snapshots), \
                         over the limit of {}",
                        limits.max_field_values
                    ),
                ));
            }
        }
        let images = self.images;
        if images > self.max_images {
            let message = if self.exact {
                format!(
                    "its exact solution between these walls needs {images} image pulses by \
                     t_end, more than the {} the solver sums (narrow the pulse, shorten t_end \
                     or widen the domain; or set output.exact = false for no exact solution)",
                    self.max_images
                )
            } else {
                format!(
                    "its initial field between these walls needs {images} image pulses, more \
                     than the {} the solver sums (narrow the pulse or widen the domain)",
                    self.max_images
                )
            };
            return Err(SceneError::new("wave.half_width", message));
        }
        // The exact solution at t = 0 (the initial field) and at each snapshot and
        // receiver sample; without one, at t = 0 alone.
        let evaluations = if self.exact {
            fluid as f64 * images as f64 * (snaps as f64 + 1.0)
                + images as f64 * self.receiver_samples
        } else {
            fluid as f64 * images as f64
        };
        let work =
            self.step_cost * fluid as f64 * self.steps as f64 + self.exact_cost * evaluations;
        if !(work <= limits.max_particle_steps as f64) {
            let terms = if self.exact {
                "exact-solution"
            } else {
                "initial-field"
            };
            return Err(SceneError::over_limit(
                Limit::MaxParticleSteps,
                "numerics.t_end",
                format!(
                    "needs {work:.3e} particle-steps of work ({fluid} particles, {} steps, \
                     {images} {terms} terms), over the limit of {:.3e}",
                    self.steps, limits.max_particle_steps as f64
                ),
            ));
        }
        Ok(())
    }
}

/// The bounds of `numerics` both dimensions share (dx, h/dx, CFL, t_end, jitter):
/// `(dx, cfl, t_end)`.
pub(crate) fn numerics_bounds(n: &Numerics) -> Result<(f64, f64, f64), SceneError> {
    let dx = positive("numerics.dx", n.dx)?;
    let h_ratio = positive("numerics.h_ratio", n.h_ratio)?;
    if !(0.55..=4.0).contains(&h_ratio) {
        return Err(SceneError::new(
            "numerics.h_ratio",
            format!("must be in [0.55, 4] (2h must reach a neighbour), got {h_ratio}"),
        ));
    }
    let cfl = positive("numerics.cfl", n.cfl)?;
    if cfl > 10.0 {
        return Err(SceneError::new(
            "numerics.cfl",
            format!("must be at most 10, got {cfl}"),
        ));
    }
    let t_end = positive("numerics.t_end", n.t_end)?;
    let jitter = finite("numerics.jitter", n.jitter)?;
    if !(0.0..=0.4).contains(&jitter) {
        return Err(SceneError::new(
            "numerics.jitter",
            format!("must be in [0, 0.4] (a fraction of dx), got {jitter}"),
        ));
    }
    Ok((dx, cfl, t_end))
}

/// The steps to `t_end` at most `dt_cfl` apart, and the step: a whole number of
/// steps ends exactly at t_end, dt shrinking (never growing) to make it so.
pub(crate) fn time_steps(
    t_end: f64,
    dt_cfl: f64,
    limits: &Limits,
) -> Result<(u64, f64), SceneError> {
    let ratio = t_end / dt_cfl;
    if !(ratio <= limits.max_steps as f64) {
        return Err(SceneError::over_limit(
            Limit::MaxSteps,
            "numerics.t_end",
            format!(
                "needs {ratio:.0} steps, over the limit of {}",
                limits.max_steps
            ),
        ));
    }
    let steps = if (ratio - ratio.round()).abs() <= 1e-6 {
        ratio.round()
    } else {
        ratio.ceil()
    } as u64;
    let steps = steps.max(1);
    Ok((steps, t_end / steps as f64))
}

/// The steps of the snapshots `times` asks for (each in [0, t_end]), t_end's
/// last, ascending, each once.
pub(crate) fn snapshot_steps(
    times: &[f64],
    t_end: f64,
    steps: u64,
    dt: f64,
    limits: &Limits,
) -> Result<Vec<u64>, SceneError> {
    if times.len() > limits.max_snapshots {
        return Err(SceneError::over_limit(
            Limit::MaxSnapshots,
            "output.times",
            format!(
                "has {} times, over the limit of {}",
                times.len(),
                limits.max_snapshots
            ),
        ));
    }
    let mut out = Vec::with_capacity(times.len() + 1);
    for (i, &t) in times.iter().enumerate() {
        let field = format!("output.times[{i}]");
        finite(&field, t)?;
        if t < 0.0 || t > t_end * (1.0 + 1e-12) {
            return Err(SceneError::new(
                field,
                format!("must be in [0, t_end = {t_end}], got {t}"),
            ));
        }
        out.push(((t / dt).round() as u64).min(steps));
    }
    out.push(steps);
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

/// A point's coordinate along one axis of a scene of `dims` dimensions (axis
/// 0, 1, 2: x, y, z; `lo..=hi` the domain's extent there): given where the
/// scene has the axis, in the extent, and absent where it does not.
fn coordinate(
    field: &str,
    axis: usize,
    value: Option<f64>,
    dims: usize,
    (lo, hi): (f64, f64),
) -> Result<(), SceneError> {
    const AXES: [&str; 3] = ["x", "y", "z"];
    let name = AXES[axis];
    let at = format!("{field}.{name}");
    match value {
        None if axis < dims => Err(SceneError::new(
            at,
            format!("is required: a {dims}D scene's points take {}", {
                AXES[..dims].join(", ")
            }),
        )),
        None => Ok(()),
        Some(_) if axis >= dims => Err(SceneError::new(
            at,
            if axis == 1 {
                "applies to 2D and 3D scenes only (a 1D point is its x)".to_string()
            } else {
                format!("applies to 3D scenes only (a {dims}D point has no z)")
            },
        )),
        Some(v) => {
            finite(&at, v)?;
            if v < lo || v > hi {
                return Err(SceneError::new(
                    at,
                    format!("must be in [{name}_min, {name}_max] = [{lo}, {hi}], got {v}"),
                ));
            }
            Ok(())
        }
    }
}

/// The probes and receivers of a scene of `dims` dimensions whose domain spans
/// `extents` by axis (x, y, z; the first `dims` read), `steps` steps to `t_end`:
/// each point inside the domain with one coordinate an axis, a probe's time in
/// [0, t_end], a receiver's `every` at least 1, their counts and the receivers'
/// values under the limits. The receivers' samples, counted ([`receivers`]).
pub(crate) fn points(
    output: &super::schema::Output,
    dims: usize,
    extents: [(f64, f64); 3],
    steps: u64,
    t_end: f64,
    limits: &Limits,
) -> Result<f64, SceneError> {
    probes(output, dims, extents, t_end, limits)?;
    receivers(output, dims, extents, steps, limits)
}

/// The probes of [`points`].
pub(crate) fn probes(
    output: &super::schema::Output,
    dims: usize,
    extents: [(f64, f64); 3],
    t_end: f64,
    limits: &Limits,
) -> Result<(), SceneError> {
    if output.probes.len() > limits.max_snapshots {
        return Err(SceneError::over_limit(
            Limit::MaxSnapshots,
            "output.probes",
            format!(
                "has {} probes, over the limit of {}",
                output.probes.len(),
                limits.max_snapshots
            ),
        ));
    }
    for (i, probe) in output.probes.iter().enumerate() {
        let field = format!("output.probes[{i}]");
        for (axis, value) in [Some(probe.x), probe.y, probe.z].into_iter().enumerate() {
            coordinate(&field, axis, value, dims, extents[axis])?;
        }
        let t = format!("{field}.t");
        finite(&t, probe.t)?;
        if probe.t < 0.0 || probe.t > t_end {
            return Err(SceneError::new(
                t,
                format!("must be in [0, t_end = {t_end}], got {}", probe.t),
            ));
        }
    }
    Ok(())
}

/// The receivers of [`points`]: their samples over the run, counted (the
/// exact solution is evaluated at each).
pub(crate) fn receivers(
    output: &super::schema::Output,
    dims: usize,
    extents: [(f64, f64); 3],
    steps: u64,
    limits: &Limits,
) -> Result<f64, SceneError> {
    if output.receivers.len() > limits.max_snapshots {
        return Err(SceneError::over_limit(
            Limit::MaxSnapshots,
            "output.receivers",
            format!(
                "has {} receivers, over the limit of {}",
                output.receivers.len(),
                limits.max_snapshots
            ),
        ));
    }
    // Each receiver sample holds t, p and the exact p: counted with the
    // snapshot fields against the same bound.
    let mut values = 0.0;
    for (i, r) in output.receivers.iter().enumerate() {
        let field = format!("output.receivers[{i}]");
        for (axis, value) in [Some(r.x), r.y, r.z].into_iter().enumerate() {
            coordinate(&field, axis, value, dims, extents[axis])?;
        }
        let every = format!("{field}.every");
        if r.every == 0 {
            return Err(SceneError::new(every, "must be at least 1 (steps)"));
        }
        values += 3.0 * (steps / r.every + 1) as f64;
        if !(values <= limits.max_field_values as f64) {
            return Err(SceneError::over_limit(
                Limit::MaxFieldValues,
                every,
                format!(
                    "would store {values:.0} values with the receivers before it ({steps} \
                     steps), over the limit of {}",
                    limits.max_field_values
                ),
            ));
        }
    }
    Ok(values / 3.0)
}
