//! The worker's executor: decodes a claimed job once into the solver's types, runs
//! its scene and turns the run into a queue outcome, with the next job of its search
//! chain when it has one. This is where the queue meets the solver.

use std::time::Instant;

use crate::chain::{follow_up, identity, Chain, Point};
use crate::cheapest::Evaluated;
use crate::plan::job_of;
use cspm_queue::{Claimed, ExecOutcome, Executor, JobContext, Outcome, ResultStatus};
use cspm_solver::report::RunReport;
use cspm_solver::run::{run, Control, Status};
use cspm_solver::scene::{ErrorKind, Limits, Scene, SceneError, ValidScene};

/// Runs jobs with the CSPM solver under the given scene limits.
#[derive(Debug, Clone, Default)]
pub struct SolverExecutor {
    /// Limits every stored scene is validated against again before it runs.
    pub limits: Limits,
}

/// A claimed job as the solver's types. A stored scene was validated at submission;
/// validating it again guards against a database edited by hand or written by
/// another version. What does not decode is named by its column.
pub fn decode(job: &Claimed, limits: &Limits) -> Result<Point, SceneError> {
    let scene = Scene::from_value(job.scene.clone())
        .map_err(|e| SceneError::corrupt(format!("scene.{}", e.field), e.message))?;
    let scene = ValidScene::new(scene, limits)?;
    let params = job
        .params
        .as_object()
        .cloned()
        .ok_or_else(|| SceneError::corrupt("params", "must be an object"))?;
    let chain = job
        .chain
        .clone()
        .map(serde_json::from_value::<Chain>)
        .transpose()
        .map_err(|e| SceneError::corrupt("chain", e.to_string()))?;
    Ok(Point {
        params,
        hash: identity(&scene),
        scene,
        chain,
    })
}

impl Executor for SolverExecutor {
    fn execute(&self, job: &Claimed, ctx: &JobContext) -> ExecOutcome {
        let point = match decode(job, &self.limits) {
            Ok(p) => p,
            Err(e) => {
                return ExecOutcome::Failed {
                    error: format!("invalid stored job: {e}"),
                    retryable: false,
                }
            }
        };
        let scene = &point.scene;
        let progress = |step: u64, steps: u64| ctx.set_progress(step, steps);
        let control = Control {
            cancel: Some(ctx.cancel_flag()),
            progress: Some(&progress),
            ..Control::default()
        };
        let start = Instant::now();
        let out =
            match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(scene, &control))) {
                Ok(out) => out,
                Err(panic) => {
                    let msg = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned());
                    return ExecOutcome::Failed {
                        error: format!("solver panicked: {}", msg.unwrap_or_default()),
                        retryable: false,
                    };
                }
            };
        let wall = start.elapsed().as_secs_f64();
        let status = match out.status {
            Status::Ok => ResultStatus::Succeeded,
            Status::Diverged { .. } => ResultStatus::Diverged,
            Status::Cancelled { .. } => return ExecOutcome::Cancelled,
        };
        let report = RunReport::new(scene, &out, wall);
        let outcome = Outcome {
            status,
            l_error: report.l_error,
            m_error: report.m_error,
            wall_s: wall,
            steps: out.steps_done as i64,
            particles: out.particles as i64,
            dx: Some(report.dx),
            cfl: Some(report.cfl),
            probes: (!report.probes.is_empty())
                .then(|| serde_json::to_value(&report.probes).expect("probes serialise")),
            shift: report.shift,
            samples: report
                .samples
                .as_ref()
                .map(|s| serde_json::to_value(s).expect("samples serialise")),
            report: serde_json::to_value(&report).expect("a report serialises"),
        };
        if point.chain.is_none() {
            return ExecOutcome::Done(outcome);
        }
        let stable = status == ResultStatus::Succeeded;
        // What a target chain keeps of the run (`cspm bench --target`'s measure).
        let ran = Evaluated {
            l_error: report.l_error,
            work: out.particles as f64 * out.steps_done as f64,
            dx: report.dx,
            cfl: report.cfl,
        };
        match follow_up(&point, stable, ran, &self.limits) {
            Ok(next) => ExecOutcome::Chained {
                outcome,
                follow_ups: next.into_iter().map(job_of).collect(),
            },
            // The result stands; the chain stops here, and says why.
            Err(e) => {
                if e.kind == ErrorKind::CorruptState {
                    tracing::error!(error = %e, "chain stopped: its stored state is corrupt");
                } else {
                    tracing::warn!(error = %e, "chain stopped: no valid follow-up");
                }
                ExecOutcome::Done(outcome)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn claimed(
        scene: serde_json::Value,
        params: serde_json::Value,
        chain: Option<serde_json::Value>,
    ) -> Claimed {
        Claimed {
            job_id: 1,
            sweep_id: 1,
            attempt: 1,
            scene,
            params,
            chain,
            worker: "w".into(),
        }
    }

    #[test]
    fn a_stored_job_that_does_not_decode_is_corrupt_state_named_by_its_column() {
        let limits = Limits::default();
        let scene = cspm_solver::scene::case("pulse").unwrap().to_value();
        let chain = json!({"key": "cfl", "lo": 0.1, "hi": 1.0, "tol": 0.01,
                           "lo_stable": false, "hi_unstable": false});
        let good = decode(
            &claimed(scene.clone(), json!({"cfl": 0.5}), Some(chain.clone())),
            &limits,
        )
        .unwrap();
        assert!(matches!(good.chain, Some(Chain::Bisection(b)) if b.hi == 1.0));
        for (job, field) in [
            (
                claimed(scene.clone(), json!({}), Some(json!({"lo": 1}))),
                "chain",
            ),
            (claimed(scene.clone(), json!([1]), None), "params"),
            (
                claimed(json!({"numerics": 3}), json!({}), None),
                "scene.numerics",
            ),
        ] {
            let e = decode(&job, &limits).unwrap_err();
            assert_eq!(
                (e.kind, e.field.as_str()),
                (ErrorKind::CorruptState, field),
                "{e}"
            );
        }
        // Over today's limits is not corruption: the limit is named.
        let tight = Limits {
            max_particles: 10,
            ..Limits::default()
        };
        let e = decode(&claimed(scene, json!({}), None), &tight).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::OverLimit(_)), "{e}");
    }
}
