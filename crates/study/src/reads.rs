//! Reads: a sweep's stored rows as convergence groups, as the stability map and
//! as the target answer.

use cspm_queue::{JobStatus, ResultRow};
use cspm_solver::scene::{Limits, SceneError};
use serde_json::Value;

use crate::chain::StabilityPlan;
use crate::cheapest::Evaluated;
use crate::convergence::{convergence, space_time, ConvergenceGroup, ResultPoint, SpaceTimeGroup};
use crate::stability::{stability_map, StabilityMap, StabilityRun};
use crate::sweep::SweepSpec;
use crate::target::TargetChain;
use crate::target_map::{cheapest_map, TargetMap, TargetRun};

/// Convergence groups of a sweep's rows: the rows with a grid `dx` (`dx` or
/// `numerics.dx`), grouped by every other param, each at the spacing it ran (the
/// result's `dx_run`; the grid's value for results stored before it was kept).
/// Rows that cannot take part in a fit are listed in the group's `excluded`.
pub fn convergence_of(rows: &[ResultRow]) -> Vec<ConvergenceGroup> {
    convergence(&points_of(rows))
}

/// Space and time orders of a sweep's rows: one entry per set of rows that
/// differ only in dx and cfl where both vary (see
/// [`space_time`](crate::convergence::space_time)).
pub fn orders_of(rows: &[ResultRow]) -> Vec<SpaceTimeGroup> {
    space_time(&points_of(rows))
}

/// The rows with a grid dx, as the convergence groups read them.
fn points_of(rows: &[ResultRow]) -> Vec<ResultPoint> {
    rows.iter()
        .filter_map(|r| {
            let params = r.params.as_object()?.clone();
            let asked = params
                .get("dx")
                .or_else(|| params.get("numerics.dx"))
                .and_then(Value::as_f64)?;
            // A rerun job shows its previous result while it waits: that result is
            // a run's, so it counts.
            let unusable = if r.particles.is_none() {
                Some(format!("{}: no result yet", r.status.as_str()))
            } else if r.status == JobStatus::Diverged {
                Some("diverged".to_string())
            } else {
                None
            };
            Some(ResultPoint {
                params,
                dx: r.dx_run.unwrap_or(asked),
                particles: r.particles.and_then(|n| u64::try_from(n).ok()).unwrap_or(0),
                l_error: r.l_error,
                m_error: r.m_error,
                unusable,
                // Probes that do not decode are none: they were stored by this
                // crate's executor, and a convergence read must not fail over them.
                probes: r
                    .probes
                    .clone()
                    .and_then(|p| serde_json::from_value(p).ok())
                    .unwrap_or_default(),
                cfl: r.cfl_run,
                shift: r.shift,
                // Likewise samples.
                samples: r
                    .samples
                    .clone()
                    .and_then(|s| serde_json::from_value(s).ok()),
            })
        })
        .collect()
}

/// The stability map of a sweep from its stored spec, its plan and its rows. `key`
/// is the grid key a plain grid is read on (default `cfl`; a search uses its own).
///
/// A sweep stored before plans were kept has none: its plan is made again from the
/// spec without limits (the spec was accepted once; today's limits must not turn a
/// read into a refusal). A stored spec or plan that does not decode is
/// [`ErrorKind::CorruptState`](cspm_solver::scene::ErrorKind).
pub fn stability_of(
    spec: Value,
    plan: Option<Value>,
    key: Option<&str>,
    rows: &[ResultRow],
) -> Result<StabilityMap, SceneError> {
    let plan = plan_of(spec, plan)?;
    Ok(stability_map(&plan, key, &stability_runs(rows)))
}

/// The target answer of a sweep (`GET /v1/sweeps/{id}/cheapest`) from its stored
/// spec, plan and rows: `Ok(None)` for a sweep without `target`. Each group's
/// answer is the search replayed over the runs its chain stored, so it reads the
/// same whatever the limits are today.
pub fn cheapest_of(
    spec: Value,
    plan: Option<Value>,
    rows: &[ResultRow],
) -> Result<Option<TargetMap>, SceneError> {
    let plan = plan_of(spec, plan)?;
    let runs: Vec<TargetRun> = rows
        .iter()
        .map(|r| TargetRun {
            job_id: r.job_id,
            params: r.params.as_object().cloned().unwrap_or_default(),
            // A state that does not decode is the group's error, not the read's.
            chain: r
                .chain
                .clone()
                .map(|c| serde_json::from_value::<TargetChain>(c).map_err(|e| e.to_string())),
            pending: matches!(r.status, JobStatus::Queued | JobStatus::Running),
            // What the executor handed the chain: a diverged run has no l_error.
            result: match (r.status, r.particles, r.steps_done, r.dx_run, r.cfl_run) {
                (
                    JobStatus::Succeeded | JobStatus::Diverged,
                    Some(particles),
                    Some(steps),
                    Some(dx),
                    Some(cfl),
                ) => Some(Evaluated {
                    l_error: r.l_error.filter(|_| r.status == JobStatus::Succeeded),
                    work: particles as f64 * steps as f64,
                    dx,
                    cfl,
                }),
                _ => None,
            },
            wall_s: r.wall_s,
        })
        .collect();
    Ok(cheapest_map(&plan, &runs))
}

/// The stored plan of a sweep, or one made again from its spec for a sweep stored
/// before plans were kept.
fn plan_of(spec: Value, plan: Option<Value>) -> Result<StabilityPlan, SceneError> {
    let corrupt = |field: &str, e: String| SceneError::corrupt(field, e);
    Ok(match plan {
        Some(plan) => serde_json::from_value(plan).map_err(|e| corrupt("plan", e.to_string()))?,
        None => {
            let spec = SweepSpec::from_value(spec).map_err(|e| corrupt("spec", e.to_string()))?;
            let points = spec
                .expand(&unbounded(), usize::MAX)
                .map_err(|e| corrupt("spec", e.to_string()))?;
            spec.plan(&points)
        }
    })
}

/// No limit at all: only for plans of specs accepted before.
fn unbounded() -> Limits {
    Limits {
        max_particles: usize::MAX,
        max_steps: u64::MAX,
        max_snapshots: usize::MAX,
        max_field_values: usize::MAX,
        max_particle_steps: u64::MAX,
    }
}

/// The rows of a sweep as the stability map reads them.
fn stability_runs(rows: &[ResultRow]) -> Vec<StabilityRun> {
    rows.iter()
        .map(|r| StabilityRun {
            params: r.params.as_object().cloned().unwrap_or_default(),
            stable: match r.status {
                JobStatus::Succeeded => Some(true),
                JobStatus::Diverged => Some(false),
                _ => None,
            },
            pending: matches!(r.status, JobStatus::Queued | JobStatus::Running),
            l_error: r.l_error,
            dx_run: r.dx_run,
            cfl_run: r.cfl_run,
        })
        .collect()
}
