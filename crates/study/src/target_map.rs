//! A target sweep's answer read back: per group, the search replayed over the
//! runs its chain stored (the pick of least work that reaches the target, its
//! stability margin, the limits per h/dx) and every run with the Pareto front
//! of work against l_error marked. Pure functions.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use cspm_solver::scene::{expand_key, Integrator, Kinematics, Method};

use crate::chain::StabilityPlan;
use crate::cheapest::{next, Evaluated, Known, Limit, Next};
use crate::target::{Target, TargetChain, SEARCHED};

/// One stored job of a target sweep, as [`cheapest_map`] reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetRun {
    /// The job.
    pub job_id: i64,
    /// Its grid values (the searched keys included).
    pub params: Map<String, Value>,
    /// The chain state it carries, decoded (or why it does not decode).
    pub chain: Option<Result<TargetChain, String>>,
    /// Queued or running.
    pub pending: bool,
    /// What its current result gave (`l_error` only when it succeeded), if it has
    /// one.
    pub result: Option<Evaluated>,
    /// Wall time of the run, s.
    pub wall_s: Option<f64>,
}

/// One run of a group's search, as served.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TargetTrial {
    /// h / dx.
    pub h_ratio: f64,
    /// Courant number asked for.
    pub cfl_requested: f64,
    /// Spacing asked for, m.
    pub dx_requested: f64,
    /// Courant number run (`c0 dt / dx`; null when not run).
    pub cfl: Option<f64>,
    /// Spacing run, m (null when not run).
    pub dx: Option<f64>,
    /// eq. 40 at t_end; null when the run diverged or was not run.
    pub l_error: Option<f64>,
    /// Particle-steps done (fluid particles times steps; null when not run).
    pub work: Option<f64>,
    /// Wall time of the stored run, s.
    pub wall_s: Option<f64>,
    /// The job that ran it.
    pub job_id: Option<i64>,
    /// What the search ran it for: `stability`, `cfl`, `order` or `dx` (null while
    /// the search is not over).
    pub stage: Option<String>,
    /// Why it was not run (the limits refused its scene), when it was not.
    pub refused: Option<String>,
    /// `l_error` is at most the target.
    pub meets_target: bool,
    /// No other trial has both less work and a lower l_error (work, not wall
    /// time: the measure the pick is made on, free of the clock's noise).
    pub pareto: bool,
}

/// The answer of one group's chain.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TargetGroup {
    /// The params shared by the group (every grid key; the searched ones are not).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub group: Map<String, Value>,
    /// `cspm`, `sph`, `sph-printed` or `cspm-adjoint`.
    pub method: Method,
    /// `leapfrog` or `liu-leapfrog`.
    pub integrator: Integrator,
    /// `fixed` or `lagrangian`.
    pub kinematics: Kinematics,
    /// The run of least work that reached the target (null: none did, or the
    /// search is not over).
    pub pick: Option<TargetTrial>,
    /// `1 - cfl / largest stable CFL` at the coarse spacing, of the pick (CFLs as
    /// asked for).
    pub margin: Option<f64>,
    /// Per h/dx: the stability limit and the CFL of least error below it (empty
    /// while the search is not over).
    pub limits: Vec<Limit>,
    /// Every run of the search in the order made (refused configurations
    /// included), with the Pareto front of work against l_error marked.
    pub front: Vec<TargetTrial>,
    /// Runs finished (jobs with a result).
    pub runs: usize,
    /// Configurations the limits refused (not run; unreachable).
    pub refused: usize,
    /// Jobs still queued or running.
    pub pending: usize,
    /// The search is over: nothing pending and its replay over the stored runs
    /// is done.
    pub resolved: bool,
    /// Why the chain's state could not be read, if it could not.
    pub error: Option<String>,
}

/// The target answers of a sweep, per group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TargetMap {
    /// The sweep's target option.
    pub target: Target,
    /// One entry per group, in order of first appearance.
    pub groups: Vec<TargetGroup>,
}

/// The params of a run without the keys the search sets: its group.
fn group_of(params: &Map<String, Value>) -> Map<String, Value> {
    let mut g = params.clone();
    g.retain(|k, _| !SEARCHED.iter().any(|s| expand_key(s) == expand_key(k)));
    g
}

/// The target answer of each group of a target sweep from its stored jobs (in
/// ordinal order): the last job of each chain carries every run before it, and
/// its own result is the last run; the search replayed over them gives the pick,
/// or the next run while it is not over. `None` for a sweep without `target`.
pub fn cheapest_map(plan: &StabilityPlan, runs: &[TargetRun]) -> Option<TargetMap> {
    let target = plan.target.clone()?;
    let search = target.search();
    let mut groups: Vec<TargetGroup> = Vec::new();
    for p in &plan.points {
        let group = group_of(&p.params);
        if groups.iter().any(|g| g.group == group) {
            continue;
        }
        let mine: Vec<&TargetRun> = runs
            .iter()
            .filter(|r| group_of(&r.params) == group)
            .collect();
        let pending = mine.iter().filter(|r| r.pending).count();
        let mut error = None;
        // The latest job of the chain (follow-ups come after what queued them).
        let known: Vec<Known> = match mine.iter().rev().find(|r| r.chain.is_some()) {
            None => Vec::new(),
            Some(last) => match last.chain.as_ref().expect("found with a chain") {
                Ok(state) => match (last.pending, last.result) {
                    (false, Some(ran)) => state.with(ran),
                    _ => state.trials.clone(),
                },
                Err(e) => {
                    error = Some(format!("job {}: chain: {e}", last.job_id));
                    Vec::new()
                }
            },
        };
        let (found, stages) = match next(&search, &known) {
            Ok(Next::Done(found)) => (Some(found), true),
            Ok(Next::Run { .. }) => (None, false),
            Err(e) => {
                error.get_or_insert(e);
                (None, false)
            }
        };
        let row_of = |k: &Known| {
            mine.iter().find(|r| {
                let v = |key: &str| r.params.get(key).and_then(Value::as_f64);
                v("h_ratio") == Some(k.h_ratio)
                    && v("cfl") == Some(k.cfl_requested)
                    && v("dx") == Some(k.dx_requested)
                    && r.result.is_some()
            })
        };
        let mut front: Vec<TargetTrial> = known
            .iter()
            .enumerate()
            .map(|(i, k)| {
                let row = row_of(k);
                let l_error = k.result.and_then(|r| r.l_error);
                TargetTrial {
                    h_ratio: k.h_ratio,
                    cfl_requested: k.cfl_requested,
                    dx_requested: k.dx_requested,
                    cfl: k.result.map(|r| r.cfl),
                    dx: k.result.map(|r| r.dx),
                    l_error,
                    work: k.result.map(|r| r.work),
                    wall_s: row.and_then(|r| r.wall_s),
                    job_id: row.map(|r| r.job_id),
                    stage: found
                        .as_ref()
                        .filter(|_| stages)
                        .map(|f| f.trials[i].stage.to_string()),
                    refused: k.refused.clone(),
                    meets_target: l_error.is_some_and(|l| l <= target.l_error),
                    pareto: false,
                }
            })
            .collect();
        mark_pareto(&mut front);
        let pick = found.as_ref().and_then(|f| f.pick).and_then(|p| {
            front
                .iter()
                .find(|t| {
                    t.h_ratio == p.h_ratio
                        && t.cfl_requested == p.cfl_requested
                        && t.dx_requested == p.dx_requested
                })
                .cloned()
        });
        groups.push(TargetGroup {
            group,
            method: p.method,
            integrator: p.integrator,
            kinematics: p.kinematics,
            pick,
            margin: found.as_ref().and_then(|f| f.margin),
            limits: found.as_ref().map(|f| f.limits.clone()).unwrap_or_default(),
            runs: known.iter().filter(|k| k.result.is_some()).count(),
            refused: known.iter().filter(|k| k.refused.is_some()).count(),
            pending,
            resolved: pending == 0 && found.is_some(),
            error,
            front,
        });
    }
    Some(TargetMap { target, groups })
}

/// Marks `pareto` on the trials no other one beats on both work and l_error
/// (at least as good in both, better in one); runs without an l_error never are.
fn mark_pareto(trials: &mut [TargetTrial]) {
    let key = |t: &TargetTrial| {
        (
            t.work.unwrap_or(f64::INFINITY),
            t.l_error.unwrap_or(f64::INFINITY),
        )
    };
    let points: Vec<(f64, f64)> = trials.iter().map(key).collect();
    for (i, t) in trials.iter_mut().enumerate() {
        let (w, e) = points[i];
        let dominated = points
            .iter()
            .enumerate()
            .any(|(j, &(w2, e2))| j != i && w2 <= w && e2 <= e && (w2 < w || e2 < e));
        t.pareto = e.is_finite() && !dominated;
    }
}
