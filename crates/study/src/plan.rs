//! Submission: a sweep body validated and expanded into the sweep to enqueue.

use cspm_queue::{NewJob, NewSweep};
use cspm_solver::scene::{Limits, SceneError};

use crate::chain::Point;
use crate::sweep::SweepSpec;
use serde_json::Value;

/// Validates a sweep body into the sweep to enqueue: its spec, one job per point of
/// the grid with the resolved scene and its identity hash, and the stability plan
/// its reads use. The error names the offending field (`case`, `grid.dx[2]`,
/// `scene.numerics.cfl`, `grid`).
pub fn plan_sweep(body: Value, limits: &Limits, max_points: usize) -> Result<NewSweep, SceneError> {
    if !body.is_object() {
        return Err(SceneError::new("sweep", "must be a JSON object"));
    }
    let spec = SweepSpec::from_value(body.clone())?;
    let points = spec.expand(limits, max_points)?;
    let plan = spec.plan(&points);
    // A search's chains grow each point by at most its most runs.
    let max_runs = match (&spec.search, &spec.target) {
        (Some(s), _) => Some(s.max_runs() as usize),
        (None, Some(t)) => Some(usize::try_from(t.max_runs()).unwrap_or(usize::MAX)),
        (None, None) => None,
    };
    let max_jobs = max_runs.map(|runs| points.len().saturating_mul(runs));
    Ok(NewSweep {
        name: spec.name,
        spec: body,
        priority: spec.priority,
        jobs: points.into_iter().map(job_of).collect(),
        plan: Some(serde_json::to_value(plan).expect("a plan serialises")),
        max_jobs,
    })
}

/// The queue job of a planned point: a sweep's point or a search's follow-up.
pub fn job_of(point: Point) -> NewJob {
    NewJob {
        params: Value::Object(point.params),
        scene: point.scene.scene().to_value(),
        hash: point.hash,
        chain: point
            .chain
            .map(|c| serde_json::to_value(c).expect("a chain state serialises")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cspm_solver::scene::Limit;
    use serde_json::json;

    #[test]
    fn each_limit_refusal_names_its_limit() {
        let limits = Limits {
            max_particles: 6000,
            max_steps: 100_000,
            max_snapshots: 2,
            max_field_values: 10_000,
            max_particle_steps: 150_000_000,
        };
        for (body, limit) in [
            (
                json!({"case": "pulse", "grid": {"dx": [0.1, 0.2, 0.3]}}),
                "max_sweep_points",
            ),
            (
                json!({"case": "pulse", "grid": {"dx": [0.01]}}),
                "max_particles",
            ),
            (
                json!({"case": "pulse", "scene": {"numerics": {"t_end": 100.0}}}),
                "max_steps",
            ),
            (
                json!({"case": "pulse", "scene": {"output": {"times": [0.1, 0.2, 0.25]}}}),
                "max_snapshots",
            ),
            (
                json!({"case": "pulse", "scene": {"output": {"fields": true}}}),
                "max_field_values",
            ),
            (
                json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.5}}}),
                "max_particle_steps",
            ),
        ] {
            let e = plan_sweep(body.clone(), &limits, 2).unwrap_err();
            assert_eq!(e.limit().map(Limit::as_str), Some(limit), "{body}: {e}");
        }
        let e = plan_sweep(json!({"case": "pulse", "grid": {"dx": [-1]}}), &limits, 2).unwrap_err();
        assert_eq!(e.limit().map(Limit::as_str), None);
    }

    #[test]
    fn a_sweep_keeps_its_body_and_names_its_points() {
        let body =
            json!({"name": "n", "case": "pulse", "grid": {"dx": [0.05, 0.1]}, "priority": 3});
        let sweep = plan_sweep(body.clone(), &Limits::default(), 10).unwrap();
        assert_eq!(sweep.spec, body);
        assert_eq!((sweep.name.as_str(), sweep.priority), ("n", 3));
        assert_eq!(sweep.jobs.len(), 2);
        assert_eq!(sweep.jobs[1].params, json!({"dx": 0.1}));
        assert_eq!(sweep.jobs[1].scene["numerics"]["dx"], json!(0.1));
        assert_ne!(sweep.jobs[0].hash, sweep.jobs[1].hash);
        let e = plan_sweep(json!([1]), &Limits::default(), 10).unwrap_err();
        assert_eq!(e.field, "sweep");
    }
}
