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
