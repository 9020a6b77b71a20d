//! Stability limits: the bisection that finds, for one point of a sweep, the largest
//! value of a scene key (CFL by default) at which a run stays stable, one run at a
//! time; and the stability map that reads the limits back from stored results.
//!
//! The bisection is a chain of jobs. Each job carries its [`Bisection`] state (the
//! bracket before it ran); when it finishes, [`Bisection::after`] says which value to
//! run next, or that the limit is known. The queue stores the state and queues the
//! follow-up in the transaction that stores the result, so an interrupted search
//! resumes where it stopped. Pure functions: no I/O.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::cheapest::Evaluated;
use crate::scene::{
    expand_key, set_path, Integrator, Kinematics, Limits, Method, Scene, SceneError, ValidScene,
};
use crate::sweep::{identity, Chain, Point, SweepSpec};
use crate::target::Target;

/// Most runs one search may take (its bisection steps and at most one confirming
/// run); bounds `(hi - lo) / tol`.
pub const MAX_SEARCH_RUNS: u32 = 40;

/// A sweep's search option: for every point of the rest of the grid, bisect on `key`
/// in `[lo, hi]` until the stability limit is bracketed to within `tol`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Search {
    /// Scene key searched on (short name or dotted path). Default `cfl`.
    #[serde(default = "default_key")]
    pub key: String,
    /// Lower end of the range searched (positive).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub lo: f64,
    /// Upper end of the range searched: above `lo`.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub hi: f64,
    /// The limit is known when the bracket is at most this wide (positive; at most
    /// 40 runs per point: ceil(log2((hi - lo) / tol)) + 1).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub tol: f64,
}

fn default_key() -> String {
    "cfl".to_string()
}

impl Search {
    /// Checks the numbers and the key; errors name the field under `search`.
    pub fn validate(&self, grid: &BTreeMap<String, Vec<Value>>) -> Result<(), SceneError> {
        let finite_positive = |field: &str, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(SceneError::new(
                    format!("search.{field}"),
                    format!("must be a positive number, got {x}"),
                ))
            }
        };
        finite_positive("lo", self.lo)?;
        finite_positive("hi", self.hi)?;
        finite_positive("tol", self.tol)?;
        if self.hi <= self.lo {
            return Err(SceneError::new(
                "search.hi",
                format!("must be above search.lo ({}), got {}", self.lo, self.hi),
            ));
        }
        let runs = self.max_runs();
        if runs > MAX_SEARCH_RUNS {
            return Err(SceneError::new(
                "search.tol",
                format!(
                    "needs {runs} runs to bracket [{}, {}], over the limit of {MAX_SEARCH_RUNS}",
                    self.lo, self.hi
                ),
            ));
        }
        let path = expand_key(&self.key);
        if let Some(k) = grid.keys().find(|k| expand_key(k) == path) {
            return Err(SceneError::new(
                "search.key",
                format!(
                    "`{}` is also a grid key (`grid.{k}`): search on it or list it, not both",
                    self.key
                ),
            ));
        }
        Ok(())
    }

    /// Most runs a search over this range takes: bisection steps until the bracket is
    /// within `tol`, plus one run to confirm an end of the range never observed.
    pub fn max_runs(&self) -> u32 {
        let ratio = (self.hi - self.lo) / self.tol;
        let halvings = if ratio <= 1.0 {
            0.0
        } else {
            ratio.log2().ceil()
        };
        (halvings.min(1e6) as u32).saturating_add(1)
    }

    /// The state the first job of a search starts from.
    pub fn start(&self) -> Bisection {
        Bisection {
            key: self.key.clone(),
            lo: self.lo,
            hi: self.hi,
            tol: self.tol,
            lo_stable: false,
            hi_unstable: false,
        }
    }
}

/// The state of one search: the bracket and what has been observed at its ends.
///
/// The limit lies in `[lo, hi]`. An end moves only onto a value that was run
/// (`lo` onto a stable one, `hi` onto an unstable one), so `lo_stable` and
/// `hi_unstable` say whether that end is an observation or still the range given.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bisection {
    /// The scene key searched on.
    pub key: String,
    /// Lower end of the bracket.
    pub lo: f64,
    /// Upper end of the bracket.
    pub hi: f64,
    /// Bracket width at which the search stops.
    pub tol: f64,
    /// A run at `lo` was stable.
    pub lo_stable: bool,
    /// A run at `hi` was unstable.
    pub hi_unstable: bool,
}

/// What a search does after a run.
#[derive(Debug, Clone, PartialEq)]
pub enum Next {
    /// Run `value` next, with this state.
    Run {
        /// The value of the key to run.
        value: f64,
        /// The state the run carries.
        state: Bisection,
    },
    /// The search is over.
    Done,
}

impl Bisection {
    /// The value to run first: the middle of the bracket, or its lower end when the
    /// bracket is already within the tolerance.
    pub fn first(&self) -> f64 {
        match self.next() {
            Next::Run { value, .. } => value,
            Next::Done => self.lo,
        }
    }

    fn next(&self) -> Next {
        let value = if self.hi - self.lo > self.tol {
            tidy(0.5 * (self.lo + self.hi))
        } else if !self.lo_stable {
            // Every run so far was unstable: confirm the bottom of the range.
            self.lo
        } else if !self.hi_unstable {
            // Every run so far was stable: confirm the top of the range.
            self.hi
        } else {
            return Next::Done;
        };
        Next::Run {
            value,
            state: self.clone(),
        }
    }

    /// Folds in the outcome of a run at `value` and says what to run next.
    pub fn after(&self, value: f64, stable: bool) -> Next {
        let mut s = self.clone();
        if stable {
            if value >= self.hi {
                return Next::Done; // stable at the top of the range: limit >= hi
            }
            s.lo = value;
            s.lo_stable = true;
        } else {
            if value <= self.lo {
                return Next::Done; // unstable at the bottom: limit < lo
            }
            s.hi = value;
            s.hi_unstable = true;
        }
        s.next()
    }
}

/// After a job of a chain finished (`stable`: it ran to the end without
/// diverging; `ran`: what it gave, which a target chain keeps), the job that
/// follows it, or `None` when the chain is over or the job is no chain's. A
/// stability search's and a target search's chains each go their own way
/// ([`crate::target::follow_up`] for the second).
pub fn follow_up(
    job: &Point,
    stable: bool,
    ran: Evaluated,
    limits: &Limits,
) -> Result<Option<Point>, SceneError> {
    match &job.chain {
        None => Ok(None),
        Some(Chain::Bisection(state)) => bisection_follow_up(job, state, stable, limits),
        Some(Chain::Target(state)) => {
            // A diverged run has no l_error, whatever the report holds.
            let ran = Evaluated {
                l_error: ran.l_error.filter(|_| stable),
                ..ran
            };
            crate::target::follow_up(job, state, ran, limits)
        }
    }
}

/// The bisection's follow-up. `job` is the finished job as decoded from the queue:
/// params without the searched key are
/// [`ErrorKind::CorruptState`](crate::scene::ErrorKind); the next scene over
/// today's limits is an over-limit error as at submission.
fn bisection_follow_up(
    job: &Point,
    state: &Bisection,
    stable: bool,
    limits: &Limits,
) -> Result<Option<Point>, SceneError> {
    let value = job
        .params
        .get(&state.key)
        .and_then(Value::as_f64)
        .ok_or_else(|| {
            SceneError::corrupt(
                "chain",
                format!("params lack the searched key `{}`", state.key),
            )
        })?;
    let Next::Run { value, state } = state.after(value, stable) else {
        return Ok(None);
    };
    // The scene's dotted-path override works on its JSON form, as a sweep's grid does.
    let mut next_scene = job.scene.scene().to_value();
    let corrupt = |e: SceneError| SceneError::corrupt(e.field, e.message);
    set_path(&mut next_scene, &state.key, Value::from(value)).map_err(corrupt)?;
    let scene = ValidScene::new(Scene::from_value(next_scene).map_err(corrupt)?, limits)?;
    let mut params = job.params.clone();
    params.insert(state.key.clone(), Value::from(value));
    Ok(Some(Point {
        params,
        hash: identity(&scene),
        scene,
        chain: Some(Chain::Bisection(state)),
    }))
}

/// `x` to 10 significant digits, so the values a search runs read as they were
/// meant (1.5503125, not 1.5503124999999999) in params and tables.
fn tidy(x: f64) -> f64 {
    format!("{x:.9e}").parse().unwrap_or(x)
}

/// One stored run, as the stability map needs it.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityRun {
    /// The grid values of the run (the searched key included).
    pub params: Map<String, Value>,
    /// `Some(true)` stable (succeeded), `Some(false)` unstable (diverged), `None` not
    /// finished or failed.
    pub stable: Option<bool>,
    /// Whether the job is still queued or running.
    pub pending: bool,
    /// Its l_error (eq. 40), when it has one.
    pub l_error: Option<f64>,
    /// The spacing it ran (the grid's dx fitted to the domain), when stored.
    pub dx_run: Option<f64>,
    /// The Courant number it ran (dt shrinks so t_end is a whole number of steps),
    /// when stored.
    pub cfl_run: Option<f64>,
}

/// What the stability map needs of a sweep, computed once when it is submitted
/// ([`StabilityPlan::new`]) and stored beside it, so reading the map never expands
/// the sweep again (nor under limits changed since).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityPlan {
    /// The sweep's search option, if it has one.
    pub search: Option<Search>,
    /// The sweep's target option, if it has one (absent in plans stored before it
    /// existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target: Option<Target>,
    /// The sweep's points, in order.
    pub points: Vec<PlannedPoint>,
}

/// The resolved numerics of one point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedPoint {
    /// The point's grid values.
    pub params: Map<String, Value>,
    /// Particle spacing run, m.
    pub dx: f64,
    /// h / dx.
    pub h_ratio: f64,
    /// The method.
    pub method: Method,
    /// The time integrator.
    pub integrator: Integrator,
    /// Fixed or moving particles.
    pub kinematics: Kinematics,
}

impl StabilityPlan {
    /// The plan of a sweep expanded into `points`.
    pub fn new(spec: &SweepSpec, points: &[Point]) -> Self {
        Self {
            search: spec.search.clone(),
            target: spec.target.clone(),
            points: points
                .iter()
                .map(|p| {
                    let n = &p.scene.scene().numerics;
                    PlannedPoint {
                        params: p.params.clone(),
                        dx: p.scene.dx(),
                        h_ratio: n.h_ratio,
                        method: n.method,
                        integrator: n.integrator,
                        kinematics: n.kinematics,
                    }
                })
                .collect(),
        }
    }
}

/// The stability limit of one group of runs (those that differ only in the key).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StabilityGroup {
    /// The params shared by the group (every grid key but the searched one).
    #[cfg_attr(feature = "openapi", schema(value_type = Object))]
    pub group: Map<String, Value>,
    /// Particle spacing run by the group, m.
    pub dx: f64,
    /// h / dx.
    pub h_ratio: f64,
    /// `cspm`, `sph`, `sph-printed` or `cspm-adjoint`.
    pub method: Method,
    /// `leapfrog` or `liu-leapfrog`.
    pub integrator: Integrator,
    /// `fixed` or `lagrangian`.
    pub kinematics: Kinematics,
    /// Largest value at which a run was stable (`None`: none was), as run: for
    /// `cfl` the run's `c0 dt / dx` (dt shrinks so t_end is a whole number of
    /// steps), for `dx` the spacing fitted to the domain, else the value set.
    pub largest_stable: Option<f64>,
    /// Smallest value above `largest_stable` at which a run was unstable, as run.
    pub smallest_unstable: Option<f64>,
    /// The values asked for (the grid's or the bisection's) of those two runs: the
    /// bracket the search narrows to `tol`.
    pub largest_stable_requested: Option<f64>,
    /// See `largest_stable_requested`.
    pub smallest_unstable_requested: Option<f64>,
    /// l_error of the run at `largest_stable`: "stable" means no blow-up was detected
    /// by t_end, and just below a limit a run can be stable and still useless.
    pub l_error_at_stable: Option<f64>,
    /// Unstable runs below `largest_stable`: stability is not monotone in the key
    /// here, so a bisection may have missed a lower limit.
    pub unstable_below: usize,
    /// Finished runs (stable or not).
    pub runs: usize,
    /// Runs still queued or running.
    pub pending: usize,
    /// Nothing is pending and, for a search, the bracket is within the tolerance or an
    /// end of the range was reached.
    pub resolved: bool,
}

/// Stability limits of a sweep, per group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StabilityMap {
    /// The key (dotted path) the limits are of.
    pub key: String,
    /// The sweep's search option, if it has one.
    pub search: Option<Search>,
    /// One entry per group, in order of first appearance.
    pub groups: Vec<StabilityGroup>,
}

/// Reads the stability map of a sweep from its runs: runs are grouped by every param
/// but the key (the sweep's `search.key`, else `key`, default `cfl`); each group's
/// resolved numerics come from the sweep's plan, and the limits are the values the
/// runs used (`cfl_run`, `dx_run`; the value asked for where a run did not store it).
pub fn stability_map(
    plan: &StabilityPlan,
    key: Option<&str>,
    runs: &[StabilityRun],
) -> StabilityMap {
    let key = plan
        .search
        .as_ref()
        .map(|s| s.key.clone())
        .or_else(|| key.map(str::to_string))
        .unwrap_or_else(default_key);
    let path = expand_key(&key);
    let strip = |params: &Map<String, Value>| {
        let mut g = params.clone();
        g.retain(|k, _| expand_key(k) != path);
        g
    };
    let value_of = |params: &Map<String, Value>| {
        params
            .iter()
            .find(|(k, _)| expand_key(k) == path)
            .and_then(|(_, v)| v.as_f64())
    };
    let as_run = |r: &StabilityRun| match path.as_str() {
        "numerics.cfl" => r.cfl_run,
        "numerics.dx" => r.dx_run,
        _ => None,
    };
    let mut groups: Vec<StabilityGroup> = Vec::new();
    for p in &plan.points {
        let group = strip(&p.params);
        if groups.iter().any(|g| g.group == group) {
            continue;
        }
        groups.push(StabilityGroup {
            group,
            dx: p.dx,
            h_ratio: p.h_ratio,
            method: p.method,
            integrator: p.integrator,
            kinematics: p.kinematics,
            largest_stable: None,
            smallest_unstable: None,
            largest_stable_requested: None,
            smallest_unstable_requested: None,
            l_error_at_stable: None,
            unstable_below: 0,
            runs: 0,
            pending: 0,
            resolved: false,
        });
    }
    for g in &mut groups {
        let mine: Vec<&StabilityRun> = runs
            .iter()
            .filter(|r| strip(&r.params) == g.group)
            .collect();
        let observed: Vec<Observed> = mine
            .iter()
            .filter_map(|r| {
                let asked = value_of(&r.params)?;
                Some(Observed {
                    asked,
                    stable: r.stable?,
                    l_error: r.l_error,
                    run: as_run(r).unwrap_or(asked),
                })
            })
            .collect();
        g.runs = observed.len();
        g.pending = mine.iter().filter(|r| r.pending).count();
        let best = observed
            .iter()
            .filter(|o| o.stable)
            .max_by(|a, b| a.asked.total_cmp(&b.asked));
        g.largest_stable_requested = best.map(|o| o.asked);
        g.largest_stable = best.map(|o| o.run);
        g.l_error_at_stable = best.and_then(|o| o.l_error);
        let floor = g.largest_stable_requested.unwrap_or(f64::NEG_INFINITY);
        let first_unstable = observed
            .iter()
            .filter(|o| !o.stable && o.asked > floor)
            .min_by(|a, b| a.asked.total_cmp(&b.asked));
        g.smallest_unstable_requested = first_unstable.map(|o| o.asked);
        g.smallest_unstable = first_unstable.map(|o| o.run);
        g.unstable_below = observed
            .iter()
            .filter(|o| !o.stable && o.asked < floor)
            .count();
        g.resolved = g.pending == 0
            && match &plan.search {
                None => true,
                Some(s) => match (g.largest_stable_requested, g.smallest_unstable_requested) {
                    (Some(a), Some(b)) => b - a <= s.tol * (1.0 + 1e-9),
                    (Some(a), None) => a >= s.hi,
                    (None, Some(b)) => b <= s.lo,
                    (None, None) => false,
                },
            };
    }
    StabilityMap {
        key: path,
        search: plan.search.clone(),
        groups,
    }
}

/// A finished run of a group, as the map reads it.
struct Observed {
    /// The key's value asked for (the grid's or the bisection's).
    asked: f64,
    stable: bool,
    l_error: Option<f64>,
    /// The key's value as run.
    run: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs a whole search against a sharp limit and returns the values run.
    fn search_against(limit: f64, s: &Search) -> (Vec<f64>, Bisection) {
        let mut state = s.start();
        let mut value = state.first();
        let mut runs = vec![];
        loop {
            runs.push(value);
            assert!(runs.len() as u32 <= s.max_runs(), "{runs:?}");
            match state.after(value, value <= limit) {
                Next::Run {
                    value: v,
                    state: st,
                } => {
                    // The state a run carries is the bracket after the previous run.
                    value = v;
                    state = st;
                }
                Next::Done => return (runs, state),
            }
        }
    }

    #[test]
    fn bisection_brackets_the_limit_within_tol() {
        let s = Search {
            key: "cfl".into(),
            lo: 0.1,
            hi: 3.0,
            tol: 0.01,
        };
        for limit in [0.1, 0.55, 1.0, 2.79, 2.995] {
            let (runs, state) = search_against(limit, &s);
            let stable = runs
                .iter()
                .copied()
                .filter(|v| *v <= limit)
                .fold(f64::NAN, f64::max);
            let unstable = runs
                .iter()
                .copied()
                .filter(|v| *v > limit)
                .fold(f64::NAN, f64::min);
            assert!(stable <= limit && limit < unstable, "{limit}: {runs:?}");
            assert!(unstable - stable <= s.tol, "{limit}: {runs:?}");
            assert!(state.lo <= limit && limit < state.hi, "{limit}: {state:?}");
        }
    }

    #[test]
    fn bisection_confirms_the_ends_of_the_range() {
        let s = Search {
            key: "cfl".into(),
            lo: 0.5,
            hi: 1.0,
            tol: 0.05,
        };
        // Unstable everywhere: the last run is at lo, and it is unstable.
        let (runs, _) = search_against(0.1, &s);
        assert_eq!(*runs.last().unwrap(), 0.5, "{runs:?}");
        assert!(runs.iter().all(|v| *v > 0.1));
        // Stable everywhere: the last run is at hi.
        let (runs, _) = search_against(5.0, &s);
        assert_eq!(*runs.last().unwrap(), 1.0, "{runs:?}");
        assert_eq!(runs.len() as u32, s.max_runs());
    }

    #[test]
    fn bad_searches_name_the_field() {
        let grid: BTreeMap<String, Vec<Value>> =
            [("cfl".to_string(), vec![Value::from(0.1)])].into();
        let base = Search {
            key: "dx".into(),
            lo: 0.1,
            hi: 1.0,
            tol: 0.01,
        };
        let cases = [
            (
                Search {
                    lo: -1.0,
                    ..base.clone()
                },
                "search.lo",
            ),
            (
                Search {
                    hi: f64::NAN,
                    ..base.clone()
                },
                "search.hi",
            ),
            (
                Search {
                    hi: 0.05,
                    ..base.clone()
                },
                "search.hi",
            ),
            (
                Search {
                    tol: 0.0,
                    ..base.clone()
                },
                "search.tol",
            ),
            (
                Search {
                    tol: 1e-15,
                    ..base.clone()
                },
                "search.tol",
            ),
            (
                Search {
                    key: "numerics.cfl".into(),
                    ..base.clone()
                },
                "search.key",
            ),
        ];
        for (s, field) in cases {
            assert_eq!(s.validate(&grid).unwrap_err().field, field, "{s:?}");
        }
        base.validate(&grid).unwrap();
    }

    #[test]
    fn a_job_without_its_searched_key_is_corrupt_state_not_an_invalid_field() {
        use crate::scene::{case, ErrorKind};
        use serde_json::json;
        let limits = Limits::default();
        let ran = Evaluated {
            l_error: Some(0.1),
            work: 1.0,
            dx: 0.04,
            cfl: 0.5,
        };
        let scene = ValidScene::new(case("pulse").unwrap(), &limits).unwrap();
        let job = Point {
            params: [("cfl".to_string(), json!(0.5))].into_iter().collect(),
            hash: identity(&scene),
            scene,
            chain: Some(Chain::Bisection(
                Search {
                    key: "cfl".into(),
                    lo: 0.1,
                    hi: 1.0,
                    tol: 0.01,
                }
                .start(),
            )),
        };
        let next = follow_up(&job, true, ran, &limits).unwrap().unwrap();
        assert_eq!(next.params["cfl"], json!(0.75));
        assert_eq!(next.scene.scene().numerics.cfl, 0.75);
        assert_eq!(next.hash, identity(&next.scene));
        let e = follow_up(
            &Point {
                params: Map::new(),
                ..job.clone()
            },
            true,
            ran,
            &limits,
        )
        .unwrap_err();
        assert_eq!(
            (e.kind, e.field.as_str()),
            (ErrorKind::CorruptState, "chain")
        );
        let plain = Point { chain: None, ..job };
        assert_eq!(follow_up(&plain, true, ran, &limits).unwrap(), None);
    }

    #[test]
    fn an_end_of_the_range_over_a_limit_keeps_the_limit() {
        use crate::scene::Limit;
        use serde_json::json;
        let spec = SweepSpec::from_value(json!({
            "case": "pulse",
            "search": {"key": "cfl", "lo": 0.001, "hi": 1.0, "tol": 0.1},
        }))
        .unwrap();
        let limits = Limits {
            max_steps: 10_000,
            ..Limits::default()
        };
        let e = spec.expand(&limits, 10).unwrap_err();
        assert_eq!(e.field, "search.lo");
        assert_eq!(e.limit(), Some(Limit::MaxSteps), "{e}");
    }
}
