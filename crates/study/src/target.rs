//! Target searches: a sweep's `target` option (`{l_error, h_ratios, cfl,
//! coarse_dx, cfl_tol, dx_min}`: the cheapest configuration for a target error)
//! turns every point of the rest of the grid into a chain of jobs that runs
//! [`cheapest`](crate::cheapest)'s search (the stability limit per h/dx, the CFL
//! of least error below it, dx from the observed order) one run per job.
//!
//! Resumable by replay: each job carries a [`TargetChain`], the search's
//! parameters and every run made before it ([`Known`]). When the job finishes,
//! its run joins the list and [`TargetChain::after`] replays the deterministic
//! search over the list ([`next`](crate::cheapest::next)), answering from it, to
//! the first run it lacks: that is the next job's configuration and state. So a
//! chain stopped anywhere (a crash, a worker lost, a cancel and a rerun) resumes
//! where it was, and gives exactly the answer `cspm bench --target` gives on the
//! same runs. A configuration the limits refuse is not run: it joins the list as
//! unreachable (as in `cspm bench`), and the replay goes on in the same job.
//!
//! The chain's vocabulary (the job, its follow-up, the stored plan) is
//! [`crate::chain`]'s; the answer read back per group is
//! [`crate::target_map`]'s. Pure functions: no I/O.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use cspm_solver::scene::{expand_key, set_path, Limits, Scene, SceneError, ValidScene};

use crate::cheapest::{self, next, Evaluated, Known, Next};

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

impl Asked {
    /// The grid keys the search sets ([`SEARCHED`]), each with this
    /// configuration's value: what a job's params and scene take from it.
    pub fn settings(&self) -> [(&'static str, f64); 3] {
        [
            (SEARCHED[0], self.h_ratio),
            (SEARCHED[1], self.cfl),
            (SEARCHED[2], self.dx),
        ]
    }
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

    /// After this chain's job ran `base` (the job's scene) and gave `ran`, the
    /// scene of the job that follows it and the state that job carries, or
    /// `None` when the search is over. Configurations today's limits refuse are
    /// recorded as unreachable and skipped in this call (bounded: the search
    /// makes at most [`Target::max_runs`] runs). A chain state the replay does
    /// not accept is [`ErrorKind::CorruptState`](cspm_solver::scene::ErrorKind).
    pub fn after(
        &self,
        base: &Scene,
        ran: Evaluated,
        limits: &Limits,
    ) -> Result<Option<(ValidScene, TargetChain)>, SceneError> {
        let search = self.target.search();
        let mut known = self.with(ran);
        let base = base.to_value();
        loop {
            if known.len() as u64 > self.target.max_runs() {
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
                    let state = TargetChain {
                        target: self.target.clone(),
                        trials: known,
                        run: Asked {
                            h_ratio,
                            cfl,
                            dx,
                            stage: stage.to_string(),
                        },
                    };
                    return Ok(Some((scene, state)));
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
}

/// `scene` (a scene's JSON form) with the configuration set.
fn configured(scene: &Value, h_ratio: f64, cfl: f64, dx: f64) -> Result<Scene, SceneError> {
    let mut value = scene.clone();
    for (key, v) in SEARCHED.iter().zip([h_ratio, cfl, dx]) {
        set_path(&mut value, key, Value::from(v))?;
    }
    Scene::from_value(value)
}
