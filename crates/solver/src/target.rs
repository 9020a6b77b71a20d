//! The cheapest configuration for a target error as a sweep option: `target:
//! {l_error, h_ratios, cfl, coarse_dx, cfl_tol, dx_min}` turns every point of the
//! rest of the grid into a chain of jobs that runs [`cheapest`](crate::cheapest)'s
//! search (the stability limit per h/dx, the CFL of least error below it, dx from
//! the observed order) one run per job.
//!
//! Resumable by replay: each job carries a [`TargetChain`], the search's
//! parameters and every run made before it ([`Known`]). When the job finishes,
//! its run joins the list and [`next`](crate::cheapest::next) replays the
//! deterministic search over the list, answering from it, to the first run it
//! lacks: that is the follow-up job. So a chain stopped anywhere (a crash, a
//! worker lost, a cancel and a rerun) resumes where it was, and gives exactly the
//! answer `cspm bench --target` gives on the same runs. A configuration the limits
//! refuse is not run: it joins the list as unreachable (as in `cspm bench`), and
//! the replay goes on in the same job.
//!
//! [`cheapest_map`] reads the answer back per group from the stored runs. Pure
//! functions: no I/O.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::cheapest::{self, next, Evaluated, Known, Limit, Next};
use crate::scene::{
    expand_key, set_path, Integrator, Kinematics, Method, Scene, SceneError, ValidScene,
};
use crate::search::StabilityPlan;
use crate::sweep::{identity, Chain, Point};

/// Most runs one chain may take ([`cheapest::max_runs`] of its search).
pub const MAX_TARGET_RUNS: u64 = 200;

/// Most h/dx values one target search tries.
pub const MAX_H_RATIOS: usize = 8;

/// The grid keys a target search sets itself (its chain's params).
pub const SEARCHED: [&str; 3] = ["h_ratio", "cfl", "dx"];

/// A sweep's target option: for every point of the rest of the grid, the
/// cheapest h/dx, CFL and dx whose run reaches `l_error`. Defaults are those of
/// `cspm bench --target`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Target {
    /// The l_error (eq. 40 at t_end) to reach: positive.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub l_error: f64,
    /// The h/dx values to try, each positive, at most 8. Default 1.0, 1.2, 1.45.
    #[serde(default = "default_h_ratios")]
    pub h_ratios: Vec<f64>,
    /// The Courant numbers searched, `[lo, hi]`, positive, lo below hi. Default
    /// `[0.5, 3.0]`.
    #[serde(default = "default_cfl")]
    pub cfl: [f64; 2],
    /// The coarse spacing of the stability and CFL stages, m. Default 0.08.
    #[serde(default = "default_coarse_dx")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub coarse_dx: f64,
    /// Bisection and golden-section tolerance in CFL. Default 0.005. With the CFL
    /// range it bounds the runs: at most 200 per chain.
    #[serde(default = "default_cfl_tol")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub cfl_tol: f64,
    /// The finest spacing the search may ask for, m, at most `coarse_dx`.
    /// Default `coarse_dx / 64`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dx_min: Option<f64>,
}

fn default_h_ratios() -> Vec<f64> {
    vec![1.0, 1.2, 1.45]
}
fn default_cfl() -> [f64; 2] {
    [0.5, 3.0]
}
fn default_coarse_dx() -> f64 {
    0.08
}
fn default_cfl_tol() -> f64 {
    DEFAULT_CFL_TOL
}

/// The CFL tolerance of `cspm bench --target` and a target sweep's default.
pub const DEFAULT_CFL_TOL: f64 = 0.005;

/// The finest spacing a search may ask for, as a fraction of its coarse one
/// (`cspm bench --target`'s, a target sweep's default).
pub const DX_MIN_FRACTION: f64 = 1.0 / 64.0;

impl Target {
    /// The search [`cheapest`](crate::cheapest::cheapest) runs.
    pub fn search(&self) -> cheapest::Search {
        cheapest::Search {
            target: self.l_error,
            h_ratios: self.h_ratios.clone(),
            cfl: (self.cfl[0], self.cfl[1]),
            cfl_tol: self.cfl_tol,
            dx: self.coarse_dx,
            dx_min: self.dx_min.unwrap_or(self.coarse_dx * DX_MIN_FRACTION),
        }
    }

    /// Most runs (jobs and refused configurations) one chain takes.
    pub fn max_runs(&self) -> u64 {
        cheapest::max_runs(&self.search())
    }

    /// Checks the numbers, the bound on the runs and that no grid key is one the
    /// search sets; errors name the field under `target` (or the grid key).
    pub fn validate(&self, grid: &BTreeMap<String, Vec<Value>>) -> Result<(), SceneError> {
        let positive = |field: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(SceneError::new(
                    format!("target.{field}"),
                    format!("must be a positive number, got {x}"),
                ))
            }
        };
        positive("l_error", self.l_error)?;
        if self.h_ratios.is_empty() || self.h_ratios.len() > MAX_H_RATIOS {
            return Err(SceneError::new(
                "target.h_ratios",
                format!(
                    "must list 1 to {MAX_H_RATIOS} values, got {}",
                    self.h_ratios.len()
                ),
            ));
        }
        for (i, &h) in self.h_ratios.iter().enumerate() {
            positive(&format!("h_ratios[{i}]"), h)?;
            if self.h_ratios[..i].contains(&h) {
                return Err(SceneError::new(
                    format!("target.h_ratios[{i}]"),
                    format!("{h} is listed twice"),
                ));
            }
        }
        positive("cfl[0]", self.cfl[0])?;
        positive("cfl[1]", self.cfl[1])?;
        if self.cfl[1] <= self.cfl[0] {
            return Err(SceneError::new(
                "target.cfl",
                format!(
                    "must be [lo, hi] with lo below hi, got [{}, {}]",
                    self.cfl[0], self.cfl[1]
                ),
            ));
        }
        positive("coarse_dx", self.coarse_dx)?;
        positive("cfl_tol", self.cfl_tol)?;
        if let Some(dx_min) = self.dx_min {
            positive("dx_min", dx_min)?;
            if dx_min > self.coarse_dx {
                return Err(SceneError::new(
                    "target.dx_min",
                    format!(
                        "must be at most target.coarse_dx ({}), got {dx_min}",
                        self.coarse_dx
                    ),
                ));
            }
        }
        let runs = self.max_runs();
        if runs > MAX_TARGET_RUNS {
            return Err(SceneError::new(
                "target.cfl_tol",
                format!(
                    "the search over {} h/dx values and CFL [{}, {}] to {} takes up to \
                     {runs} runs, over the limit of {MAX_TARGET_RUNS}",
                    self.h_ratios.len(),
                    self.cfl[0],
                    self.cfl[1],
                    self.cfl_tol
                ),
            ));
        }
        for k in grid.keys() {
            let path = expand_key(k);
            if SEARCHED.iter().any(|s| expand_key(s) == path) {
                return Err(SceneError::new(
                    format!("grid.{k}"),
                    format!(
                        "`{k}` is what target searches (h_ratio, cfl and dx): search it or \
                         list it, not both"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The chain state of a chain's first job, and the configuration it runs.
    pub fn start(&self) -> TargetChain {
        match next(&self.search(), &[]) {
            Ok(Next::Run {
                h_ratio,
                cfl,
                dx,
                stage,
            }) => TargetChain {
                target: self.clone(),
                trials: Vec::new(),
                run: Asked {
                    h_ratio,
                    cfl,
                    dx,
                    stage: stage.to_string(),
                },
            },
            // The search's first step is always a run.
            other => unreachable!("a search starts with a run, not {other:?}"),
        }
    }
}

/// The configuration one job of a chain runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Asked {
    /// h / dx.
    pub h_ratio: f64,
    /// Courant number asked for.
    pub cfl: f64,
    /// Spacing asked for, m.
    pub dx: f64,
    /// What the search runs it for: `stability`, `cfl`, `order` or `dx`.
    pub stage: String,
}

/// The state a job of a target chain carries: the search, every run before this
/// job (refused configurations included), and this job's own configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetChain {
    /// The sweep's target option.
    pub target: Target,
    /// The runs made before this job, in order.
    pub trials: Vec<Known>,
    /// This job's configuration.
    pub run: Asked,
}

impl TargetChain {
    /// The known runs once this job's run gave `ran`.
    pub fn with(&self, ran: Evaluated) -> Vec<Known> {
        let mut known = self.trials.clone();
        known.push(Known {
            h_ratio: self.run.h_ratio,
            cfl_requested: self.run.cfl,
            dx_requested: self.run.dx,
            result: Some(ran),
            refused: None,
        });
        known
    }
}

/// `scene` (a scene's JSON form) with the configuration set.
fn configured(scene: &Value, h_ratio: f64, cfl: f64, dx: f64) -> Result<Scene, SceneError> {
    let mut value = scene.clone();
    for (key, v) in SEARCHED.iter().zip([h_ratio, cfl, dx]) {
        set_path(&mut value, key, Value::from(v))?;
    }
    Scene::from_value(value)
}

/// After the job `job` of a target chain ran and gave `ran`, the job that
/// follows it, or `None` when the search is over. Configurations today's limits
/// refuse are recorded as unreachable and skipped in this call (bounded: the
/// search makes at most [`Target::max_runs`] runs). A chain state the replay does
/// not accept is [`ErrorKind::CorruptState`](crate::scene::ErrorKind).
pub fn follow_up(
    job: &Point,
    state: &TargetChain,
    ran: Evaluated,
    limits: &crate::scene::Limits,
) -> Result<Option<Point>, SceneError> {
    let search = state.target.search();
    let mut known = state.with(ran);
    let base = job.scene.scene().to_value();
    loop {
        if known.len() as u64 > state.target.max_runs() {
            return Err(SceneError::corrupt(
                "chain",
                format!("{} runs, over the search's bound", known.len()),
            ));
        }
        let step = next(&search, &known).map_err(|e| SceneError::corrupt("chain", e))?;
        let Next::Run {
            h_ratio,
            cfl,
            dx,
            stage,
        } = step
        else {
            return Ok(None);
        };
        let corrupt = |e: SceneError| SceneError::corrupt(e.field, e.message);
        let scene = configured(&base, h_ratio, cfl, dx).map_err(corrupt)?;
        match ValidScene::new(scene, limits) {
            Ok(scene) => {
                let mut params = job.params.clone();
                for (key, v) in SEARCHED.iter().zip([h_ratio, cfl, dx]) {
                    params.insert(key.to_string(), Value::from(v));
                }
                return Ok(Some(Point {
                    params,
                    hash: identity(&scene),
                    scene,
                    chain: Some(Chain::Target(TargetChain {
                        target: state.target.clone(),
                        trials: known,
                        run: Asked {
                            h_ratio,
                            cfl,
                            dx,
                            stage: stage.to_string(),
                        },
                    })),
                }));
            }
            // Not run: unreachable, as `cspm bench --target` counts it.
            Err(e) => known.push(Known {
                h_ratio,
                cfl_requested: cfl,
                dx_requested: dx,
                result: None,
                refused: Some(e.to_string()),
            }),
        }
    }
}

/// One stored job of a target sweep, as [`cheapest_map`] reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetRun {
    /// The job.
    pub job_id: i64,
    /// Its grid values (the searched keys included).
    pub params: Map<String, Value>,
    /// The chain state it carries (JSON as stored).
    pub chain: Option<Value>,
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
            Some(last) => {
                let chain = last.chain.clone().expect("found with a chain");
                match serde_json::from_value::<TargetChain>(chain) {
                    Ok(state) => match (last.pending, last.result) {
                        (false, Some(ran)) => state.with(ran),
                        _ => state.trials,
                    },
                    Err(e) => {
                        error = Some(format!("job {}: chain: {e}", last.job_id));
                        Vec::new()
                    }
                }
            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{ErrorKind, Limits};
    use crate::sweep::SweepSpec;
    use serde_json::json;

    fn spec(body: Value) -> Result<Vec<Point>, SceneError> {
        SweepSpec::from_value(body)?.expand(&Limits::default(), 100)
    }

    #[test]
    fn bad_targets_name_the_field() {
        let ok = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
                        "grid": {"method": ["cspm", "sph"]}, "target": {"l_error": 1e-2}});
        let points = spec(ok.clone()).unwrap();
        assert_eq!(points.len(), 2);
        for p in &points {
            assert_eq!(p.params["h_ratio"], json!(1.0));
            assert_eq!(p.params["cfl"], json!(0.5));
            assert_eq!(p.params["dx"], json!(0.08));
            assert_eq!(p.scene.scene().numerics.cfl, 0.5);
            assert!(matches!(&p.chain, Some(Chain::Target(c)) if c.trials.is_empty()));
        }
        let cases = [
            (json!({"l_error": -1.0}), "target.l_error"),
            (json!({}), "target"),
            (json!({"l_error": 1e-2, "h_ratios": []}), "target.h_ratios"),
            (
                json!({"l_error": 1e-2, "h_ratios": [1.0, 0.0]}),
                "target.h_ratios[1]",
            ),
            (
                json!({"l_error": 1e-2, "h_ratios": [1.0, 1.0]}),
                "target.h_ratios[1]",
            ),
            (
                json!({"l_error": 1e-2, "h_ratios": [1.0, 99.0]}),
                "target.h_ratios[1]",
            ),
            (json!({"l_error": 1e-2, "cfl": [2.0, 1.0]}), "target.cfl"),
            (json!({"l_error": 1e-2, "cfl": [0.0, 1.0]}), "target.cfl[0]"),
            (json!({"l_error": 1e-2, "cfl": [1.0]}), "target.cfl"),
            (
                json!({"l_error": 1e-2, "coarse_dx": 0.0}),
                "target.coarse_dx",
            ),
            (
                json!({"l_error": 1e-2, "coarse_dx": 1e-5}),
                "target.coarse_dx",
            ),
            (json!({"l_error": 1e-2, "cfl_tol": 1e-9}), "target.cfl_tol"),
            (json!({"l_error": 1e-2, "dx_min": 0.5}), "target.dx_min"),
            (json!({"l_error": 1e-2, "dx": 0.5}), "target.dx"),
        ];
        for (target, field) in cases {
            let mut body = ok.clone();
            body["target"] = target.clone();
            let e = spec(body).unwrap_err();
            assert_eq!(e.field, field, "{target}: {e}");
        }
        for key in ["dx", "numerics.cfl", "h_ratio"] {
            let mut body = ok.clone();
            body["grid"] = json!({ key: [0.1] });
            assert_eq!(spec(body).unwrap_err().field, format!("grid.{key}"));
        }
        let mut both = ok.clone();
        both["search"] = json!({"lo": 0.1, "hi": 1.0, "tol": 0.1});
        assert_eq!(spec(both).unwrap_err().field, "target");
    }

    #[test]
    fn a_bisection_stored_before_target_chains_still_decodes() {
        let stored = json!({"key": "cfl", "lo": 0.1, "hi": 1.0, "tol": 0.01,
                            "lo_stable": true, "hi_unstable": false});
        let chain: Chain = serde_json::from_value(stored.clone()).unwrap();
        let Chain::Bisection(b) = &chain else {
            panic!("{chain:?}")
        };
        assert!(b.lo_stable && b.hi == 1.0);
        // And it is stored as it was.
        assert_eq!(serde_json::to_value(&chain).unwrap(), stored);
        let target = Target {
            l_error: 1e-3,
            h_ratios: vec![1.0],
            cfl: [0.5, 3.0],
            coarse_dx: 0.08,
            cfl_tol: 0.005,
            dx_min: None,
        };
        let chain = Chain::Target(target.start());
        let back: Chain = serde_json::from_value(serde_json::to_value(&chain).unwrap()).unwrap();
        assert_eq!(back, chain);
        // A broken target chain says what is wrong with it.
        let e = serde_json::from_value::<Chain>(json!({"target": {"l_error": 1e-3}}))
            .unwrap_err()
            .to_string();
        assert!(e.contains("trials"), "{e}");
    }

    #[test]
    fn a_configuration_the_limits_refuse_is_unreachable_and_the_chain_goes_on() {
        let body = json!({"case": "pulse", "scene": {"numerics": {"t_end": 0.01}},
                          "target": {"l_error": 0.05, "h_ratios": [1.0, 1.2]}});
        let mut job = spec(body).unwrap().remove(0);
        // 2501 particles at the coarse 0.08 m pass, 5001 at its half do not: the
        // order stage is refused, and the search goes on from the coarse spacing.
        let limits = Limits {
            max_particles: 4000,
            ..Limits::default()
        };
        let mut jobs = 1;
        let mut refused;
        loop {
            let Some(Chain::Target(state)) = job.chain.clone() else {
                panic!("{job:?}")
            };
            let n = &job.scene.scene().numerics;
            assert_eq!(
                (n.h_ratio, n.cfl, n.dx),
                (state.run.h_ratio, state.run.cfl, state.run.dx)
            );
            assert_eq!(job.params["dx"], json!(state.run.dx));
            refused = state.trials.iter().filter(|k| k.refused.is_some()).count();
            let (h, cfl, dx) = (n.h_ratio, n.cfl, n.dx);
            let ran = Evaluated {
                l_error: (cfl <= 2.0).then_some(5.0 * h * h * dx * dx),
                work: (200.0 / dx) * (85.0 / cfl),
                dx,
                cfl,
            };
            match follow_up(&job, &state, ran, &limits).unwrap() {
                Some(next) => {
                    job = next;
                    jobs += 1;
                    assert!(jobs <= MAX_TARGET_RUNS, "{jobs}");
                }
                None => break,
            }
        }
        assert!(refused >= 1, "{refused} refused in {jobs} jobs");
        // A state the replay does not accept is corrupt, not invalid.
        let Some(Chain::Target(state)) = job.chain.clone() else {
            panic!()
        };
        let mut wrong = state.clone();
        wrong.trials[0].h_ratio = 9.0;
        let e = follow_up(&job, &wrong, state.trials[0].evaluated(), &limits).unwrap_err();
        assert_eq!(e.kind, ErrorKind::CorruptState, "{e}");
    }
}
