//! The stability map: a sweep's stored runs read back as each group's
//! stability limit (the runs that differ only in the key, `search.key` or a
//! plain grid's `cfl`), the bracket as asked and as run, with each group's
//! resolved numerics from the sweep's stored plan. Pure functions.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use cspm_solver::scene::{expand_key, Integrator, Kinematics, Method};

use crate::chain::StabilityPlan;
use crate::search::{default_key, Search};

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
    /// The sweep's search option, if it has one, its `key` written as `key` is (the
    /// dotted path).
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
    // One spelling of the key in the answer: the search's as the dotted path `key`
    // has (it was submitted as `cfl` and answered beside `key: numerics.cfl`).
    let search = plan.search.clone().map(|mut s| {
        s.key = path.clone();
        s
    });
    StabilityMap {
        key: path,
        search,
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
