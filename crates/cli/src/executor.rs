//! The worker's executor: runs a claimed job's scene with the solver and turns the
//! run into a queue outcome. This is where the queue meets the solver.

use std::time::Instant;

use cspm_queue::{Claimed, ExecOutcome, Executor, JobContext, NewJob, Outcome, ResultStatus};
use cspm_solver::report::RunReport;
use cspm_solver::run::{run, Control, Status};
use cspm_solver::scene::{ErrorKind, Limits, Scene, ValidScene};
use cspm_solver::search::follow_up;
use serde_json::Value;

/// Runs jobs with the CSPM solver under the given scene limits.
#[derive(Debug, Clone, Default)]
pub struct SolverExecutor {
    /// Limits every stored scene is validated against again before it runs.
    pub limits: Limits,
}

impl Executor for SolverExecutor {
    fn execute(&self, job: &Claimed, ctx: &JobContext) -> ExecOutcome {
        // A stored scene was validated at submission; checking again guards against
        // a database edited by hand or written by another version.
        let scene = match Scene::from_value(job.scene.clone())
            .and_then(|s| ValidScene::new(s, &self.limits))
        {
            Ok(s) => s,
            Err(e) => {
                return ExecOutcome::Failed {
                    error: format!("invalid stored scene: {e}"),
                    retryable: false,
                }
            }
        };
        let progress = |step: u64, steps: u64| ctx.set_progress(step, steps);
        let control = Control {
            cancel: Some(ctx.cancel_flag()),
            progress: Some(&progress),
        };
        let start = Instant::now();
        let out = match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run(&scene, &control)
        })) {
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
        let report = RunReport::new(&scene, &out, wall);
        let outcome = Outcome {
            status,
            l_error: report.l_error,
            m_error: report.m_error,
            wall_s: wall,
            steps: out.steps_done as i64,
            particles: out.particles as i64,
            dx: Some(report.dx),
            cfl: Some(report.cfl),
            report: serde_json::to_value(&report).expect("a report serialises"),
        };
        let Some(chain) = &job.chain else {
            return ExecOutcome::Done(outcome);
        };
        let params = job.params.as_object().cloned().unwrap_or_default();
        let stable = status == ResultStatus::Succeeded;
        match follow_up(&job.scene, &params, chain, stable, &self.limits) {
            Ok(next) => ExecOutcome::Chained {
                outcome,
                follow_ups: next
                    .into_iter()
                    .map(|f| NewJob {
                        params: Value::Object(f.params),
                        scene: f.scene.scene().to_value(),
                        hash: f.hash,
                        chain: Some(f.chain),
                    })
                    .collect(),
            },
            // The result stands; the chain stops here, and says why.
            Err(e) => {
                if e.kind == ErrorKind::CorruptState {
                    tracing::error!(error = %e, "search chain stopped: its stored state is corrupt");
                } else {
                    tracing::warn!(error = %e, "search chain stopped: no valid follow-up");
                }
                ExecOutcome::Done(outcome)
            }
        }
    }
}
