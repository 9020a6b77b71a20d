//! Stability searches: a sweep's `search` option (bisect on a scene key, CFL by
//! default, for the largest value at which a run stays stable) and the
//! [`Bisection`] state one search carries from run to run.
//!
//! A search is a chain of jobs. Each job carries its [`Bisection`] (the bracket
//! before it ran); when it finishes, [`Bisection::after`] says which value to run
//! next, with the state that run carries, or that the limit is known. The chain's
//! vocabulary (the job, its follow-up, the stored plan) is [`crate::chain`]'s; the
//! map of limits read back from stored runs is [`crate::stability`]'s. Pure
//! functions: no I/O.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use cspm_solver::scene::{expand_key, SceneError};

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

/// The key a search or a stability map is on when none is given: `cfl`.
pub(crate) fn default_key() -> String {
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

/// `x` to 10 significant digits, so the values a search runs read as they were
/// meant (1.5503125, not 1.5503124999999999) in params and tables.
fn tidy(x: f64) -> f64 {
    format!("{x:.9e}").parse().unwrap_or(x)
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
}
