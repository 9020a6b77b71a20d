//! The cheapest configuration for a target error: the spacing, Courant number and
//! h/dx that reach an l_error target in the least work, found from what the runs
//! say rather than by a brute grid.
//!
//! Per h/dx: (1) the stability limit in CFL by bisection at a coarse spacing;
//! (2) the Courant number of least error at that spacing, by golden section below
//! the limit: in the staggered leap-frog the time error cancels part of the space
//! error, so the least error is near the limit, where no monotone model of the
//! error would look; (3) the spacing from the observed order between that spacing
//! and its half, refined until the target is met. The pick is the candidate of
//! least work (particle-steps, the measure of run time that does not depend on a
//! noisy clock; the caller may time it). Pure: the runs are the caller's closure.

use serde::{Deserialize, Serialize};

/// What the caller's run of one configuration gave.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Evaluated {
    /// eq. 40 at t_end; `None` when the run diverged.
    pub l_error: Option<f64>,
    /// Particle-steps (fluid particles times steps run).
    pub work: f64,
    /// The spacing and Courant number run (the asked ones fitted to the domain
    /// and to t_end).
    pub dx: f64,
    /// Courant number run.
    pub cfl: f64,
}

/// One run the search made.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Trial {
    /// h / dx.
    pub h_ratio: f64,
    /// Courant number asked for.
    pub cfl_requested: f64,
    /// Spacing asked for, m.
    pub dx_requested: f64,
    /// What it gave.
    #[serde(flatten)]
    pub result: Evaluated,
    /// What the search ran it for: `stability`, `cfl`, `order` or `dx`.
    pub stage: &'static str,
}

/// The stability limit found for one h/dx.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Limit {
    /// h / dx.
    pub h_ratio: f64,
    /// Largest Courant number found stable (asked for).
    pub largest_stable: Option<f64>,
    /// Smallest found unstable (`None`: stable to the end of the range).
    pub smallest_unstable: Option<f64>,
    /// The Courant number of least error below it, at the coarse spacing.
    pub best_cfl: Option<f64>,
}

/// What to search.
#[derive(Debug, Clone, PartialEq)]
pub struct Search {
    /// The l_error to reach.
    pub target: f64,
    /// The h/dx values to try.
    pub h_ratios: Vec<f64>,
    /// Courant numbers to search, `(lo, hi)`.
    pub cfl: (f64, f64),
    /// Bisection tolerance of the stability limit.
    pub cfl_tol: f64,
    /// The coarse spacing of stages 1 and 2, m.
    pub dx: f64,
    /// The finest spacing the search may ask for, m.
    pub dx_min: f64,
}

/// The search's answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Found {
    /// The cheapest run that reached the target (`None`: none did).
    pub pick: Option<Trial>,
    /// Its stability margin: `1 - cfl / largest stable CFL` at the coarse spacing.
    pub margin: Option<f64>,
    /// Every run, in the order made.
    pub trials: Vec<Trial>,
    /// The limits per h/dx.
    pub limits: Vec<Limit>,
}

/// Most runs [`cheapest`] makes for `search`, from its loops' bounds: per h/dx
/// the two ends of the CFL range and the bisection between them, the golden
/// section on at most `[hi / 2, hi]` with its two first points and the limit
/// itself, the order run and at most 8 steps of dx; each loop one more for
/// rounding. Memoised repeats make the real count lower.
pub fn max_runs(search: &Search) -> u64 {
    let (lo, hi) = search.cfl;
    let tol = search.cfl_tol;
    let steps = |width: f64, shrink: f64| -> u64 {
        if !(width > tol) {
            return 0;
        }
        let n = ((width / tol).ln() / shrink.ln()).ceil();
        if n.is_finite() {
            (n as u64).saturating_add(1)
        } else {
            u64::MAX / 1024
        }
    };
    let bisection = steps(hi - lo, 2.0);
    let golden = steps((0.5 * hi).min(hi - lo), 2.0 / (5f64.sqrt() - 1.0));
    let per_h = 2 + bisection + 3 + golden + 1 + 8;
    per_h.saturating_mul(search.h_ratios.len() as u64)
}

/// One run of a search as a chain of jobs stores it: what was asked and what it
/// gave (or that the limits refused it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Known {
    /// h / dx asked for.
    pub h_ratio: f64,
    /// Courant number asked for.
    pub cfl_requested: f64,
    /// Spacing asked for, m.
    pub dx_requested: f64,
    /// What the run gave; `None` when it was not run because the limits refused
    /// its scene (see `refused`): it counts as unreachable, as a diverged run of
    /// infinite work.
    pub result: Option<Evaluated>,
    /// Why the configuration was not run, when it was not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refused: Option<String>,
}

impl Known {
    /// The answer the search reads: a refused configuration is unreachable.
    pub fn evaluated(&self) -> Evaluated {
        self.result.unwrap_or(Evaluated {
            l_error: None,
            work: f64::INFINITY,
            dx: self.dx_requested,
            cfl: self.cfl_requested,
        })
    }
}

/// What a chain of jobs does next.
#[derive(Debug, Clone, PartialEq)]
pub enum Next {
    /// Run this configuration (no known run answers it yet).
    Run {
        /// h / dx.
        h_ratio: f64,
        /// Courant number.
        cfl: f64,
        /// Spacing, m.
        dx: f64,
        /// What the search runs it for: `stability`, `cfl`, `order` or `dx`.
        stage: &'static str,
    },
    /// The search is over: the answer [`cheapest`] gives on the same runs.
    Done(Found),
}

/// The search replayed over the runs made so far, in the order made: the next
/// run to make, or the answer. The search is deterministic, so the runs a chain
/// made answer its first calls in order; the first call past them is the next
/// run. An answer kept for a different configuration than the one the replay asks
/// (a state edited by hand, or written by another version of the search) is an
/// error, as are runs left over once the search is done.
pub fn next(search: &Search, known: &[Known]) -> Result<Next, String> {
    let same = |a: f64, b: f64| a == b || (a - b).abs() <= 1e-12 * a.abs().max(b.abs());
    let mut used = 0;
    let mut stopped: Option<Result<Next, String>> = None;
    let found = search_with(search, &mut |h, cfl, dx, stage| match known.get(used) {
        Some(k) if same(k.h_ratio, h) && same(k.cfl_requested, cfl) && same(k.dx_requested, dx) => {
            used += 1;
            Some(k.evaluated())
        }
        Some(k) => {
            stopped = Some(Err(format!(
                "run {used} is kept for h/dx {}, cfl {}, dx {}; the search asks for h/dx {h}, \
                 cfl {cfl}, dx {dx}",
                k.h_ratio, k.cfl_requested, k.dx_requested
            )));
            None
        }
        None => {
            stopped = Some(Ok(Next::Run {
                h_ratio: h,
                cfl,
                dx,
                stage,
            }));
            None
        }
    });
    match (found, stopped) {
        (Some(found), _) if used == known.len() => Ok(Next::Done(found)),
        (Some(_), _) => Err(format!(
            "{} runs are kept; the search makes {used}",
            known.len()
        )),
        (None, Some(stop)) => stop,
        (None, None) => Err("the search stopped without a reason".to_string()),
    }
}

/// Runs the search with `eval(h_ratio, cfl, dx)`.
pub fn cheapest(search: &Search, eval: &mut dyn FnMut(f64, f64, f64) -> Evaluated) -> Found {
    search_with(search, &mut |h, cfl, dx, _| Some(eval(h, cfl, dx))).expect("every run is answered")
}

/// The search itself, shared by [`cheapest`] (every run answered at once) and
/// [`next`] (runs answered from those already made): `eval(h_ratio, cfl, dx,
/// stage)` answers a run not made before, or `None` to stop the search there
/// (then the answer is `None`). Deterministic: the same answers give the same runs
/// in the same order, which is what makes a chain of jobs replayable.
fn search_with(
    search: &Search,
    eval: &mut dyn FnMut(f64, f64, f64, &'static str) -> Option<Evaluated>,
) -> Option<Found> {
    let mut trials: Vec<Trial> = Vec::new();
    let mut run = |h: f64, cfl: f64, dx: f64, stage: &'static str, trials: &mut Vec<Trial>| {
        if let Some(t) = trials
            .iter()
            .find(|t| t.h_ratio == h && t.cfl_requested == cfl && t.dx_requested == dx)
        {
            return Some(t.result);
        }
        let result = eval(h, cfl, dx, stage)?;
        trials.push(Trial {
            h_ratio: h,
            cfl_requested: cfl,
            dx_requested: dx,
            result,
            stage,
        });
        Some(result)
    };
    let mut limits = Vec::new();
    let mut best: Option<(Trial, f64)> = None;
    for &h in &search.h_ratios {
        let (lo, hi) = search.cfl;
        let dx0 = search.dx;
        // 1. The stability limit.
        let stable = |e: Evaluated| e.l_error.is_some();
        let mut limit = Limit {
            h_ratio: h,
            largest_stable: None,
            smallest_unstable: None,
            best_cfl: None,
        };
        if !stable(run(h, lo, dx0, "stability", &mut trials)?) {
            limit.smallest_unstable = Some(lo);
            limits.push(limit);
            continue;
        }
        let (mut s, mut u) = (lo, hi);
        if stable(run(h, hi, dx0, "stability", &mut trials)?) {
            s = hi;
        } else {
            while u - s > search.cfl_tol {
                let mid = 0.5 * (s + u);
                if stable(run(h, mid, dx0, "stability", &mut trials)?) {
                    s = mid;
                } else {
                    u = mid;
                }
            }
            limit.smallest_unstable = Some(u);
        }
        limit.largest_stable = Some(s);
        // 2. The least error below the limit (golden section on [s / 2, s]).
        let mut error = |cfl: f64, trials: &mut Vec<Trial>| {
            run(h, cfl, dx0, "cfl", trials).map(|r| r.l_error.unwrap_or(f64::INFINITY))
        };
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let (mut a, mut b) = ((0.5 * s).max(lo), s);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (error(c, &mut trials)?, error(d, &mut trials)?);
        while b - a > search.cfl_tol {
            if fc < fd {
                (b, d, fd) = (d, c, fc);
                c = b - g * (b - a);
                fc = error(c, &mut trials)?;
            } else {
                (a, c, fc) = (c, d, fd);
                d = a + g * (b - a);
                fd = error(d, &mut trials)?;
            }
        }
        // The limit itself is a candidate: the least error is often at it.
        let e_s = error(s, &mut trials)?;
        let (cfl, e0) = [(c, fc), (d, fd), (s, e_s)]
            .into_iter()
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .expect("three candidates");
        limit.best_cfl = Some(cfl);
        limits.push(limit);
        if !e0.is_finite() {
            continue;
        }
        // 3. The spacing: the observed order from dx0 and dx0 / 2, then steps of
        // that order until the target is met.
        let e1 = run(h, cfl, 0.5 * dx0, "order", &mut trials)?.l_error;
        let order = e1
            .filter(|e1| *e1 > 0.0 && e0 > 0.0)
            .map_or(2.0, |e1| (e0 / e1).log2().clamp(0.5, 6.0));
        // Start from the coarser of the two that meets the target (then coarsen),
        // else from the finer (then refine).
        let (mut dx, mut e) = match e1 {
            Some(e1) if e0 > search.target => (0.5 * dx0, e1),
            _ => (dx0, e0),
        };
        // The coarsest spacing known to meet the target, and the finest known not
        // to: steps of the observed order, bisected (geometrically) once both
        // are known, until they are within 5 %.
        let mut met = (e <= search.target).then_some(dx);
        let mut missed = (e > search.target).then_some(dx);
        for _ in 0..8 {
            // Aim 3 % below the target, so that one more step rarely is needed.
            let mut next = (dx * (0.97 * search.target / e).powf(1.0 / order)).max(search.dx_min);
            if let (Some(ok), Some(bad)) = (met, missed) {
                if bad / ok < 1.05 {
                    break;
                }
                if !(next > ok && next < bad) {
                    next = (ok * bad).sqrt();
                }
            }
            if (next - dx).abs() < 1e-3 * dx {
                break;
            }
            let r = run(h, cfl, next, "dx", &mut trials)?;
            match r.l_error {
                Some(en) => {
                    if en <= search.target {
                        met = Some(met.map_or(next, |m: f64| m.max(next)));
                    } else {
                        missed = Some(missed.map_or(next, |m: f64| m.min(next)));
                    }
                    dx = next;
                    e = en;
                }
                // Unstable at this spacing: coarser ones are not to be trusted.
                None => {
                    missed = Some(missed.map_or(next, |m: f64| m.min(next)));
                    match met {
                        Some(ok) => {
                            dx = ok;
                            e = search.target;
                        }
                        None => break,
                    }
                }
            }
        }
        if let Some(dx) = met {
            let trial = *trials
                .iter()
                .find(|t| t.h_ratio == h && t.cfl_requested == cfl && t.dx_requested == dx)
                .expect("a run made above");
            if best
                .as_ref()
                .is_none_or(|(b, _)| trial.result.work < b.result.work)
            {
                best = Some((trial, s));
            }
        }
    }
    Some(Found {
        margin: best.as_ref().map(|(t, s)| 1.0 - t.cfl_requested / s),
        pick: best.map(|(t, _)| t),
        trials,
        limits,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A model of the staggered scheme's error on a domain of 200 m to t = 0.25 s:
    /// space error a(h) dx^2 cancelled in part by the time error b (cfl dx)^2, a
    /// dx^4 term, unstable above a limit that falls with h.
    fn model(h: f64, cfl: f64, dx: f64) -> Evaluated {
        let limit = 2.15 - 0.9 * (h - 1.0);
        let particles = (200.0 / dx).round() + 1.0;
        let steps = (340.0 * 0.25 / (cfl * dx)).ceil();
        let a = 5.0 * h * h;
        let e = (a * dx * dx - 1.0 * (cfl * dx).powi(2)).abs() + 40.0 * dx.powi(4);
        Evaluated {
            l_error: (cfl <= limit).then_some(e),
            work: particles * steps,
            dx,
            cfl,
        }
    }

    #[test]
    fn it_finds_what_a_brute_grid_finds_in_a_fraction_of_the_runs() {
        let search = Search {
            target: 1e-3,
            h_ratios: vec![1.0, 1.2, 1.45],
            cfl: (0.5, 3.0),
            cfl_tol: 0.01,
            dx: 0.08,
            dx_min: 0.002,
        };
        let mut calls = 0;
        let found = cheapest(&search, &mut |h, c, dx| {
            calls += 1;
            model(h, c, dx)
        });
        let pick = found.pick.expect("the target is reachable");
        assert!(pick.result.l_error.unwrap() <= 1e-3);
        assert_eq!(pick.h_ratio, 1.0, "{pick:?}");
        // Near the limit of h = 1 (2.15), within the bisection's tolerance.
        assert!(
            pick.cfl_requested > 2.1 && pick.cfl_requested <= 2.15,
            "{pick:?}"
        );
        let margin = found.margin.unwrap();
        assert!((0.0..0.02).contains(&margin), "{margin}");
        // A brute grid at the same resolution in CFL costs far more runs and finds
        // nothing cheaper by more than the dx step's rounding.
        let mut brute = f64::INFINITY;
        let mut brute_runs = 0;
        for h in [1.0, 1.2, 1.45] {
            for i in 0..=250 {
                let cfl = 0.5 + 0.01 * i as f64;
                for k in 0..200 {
                    let dx = 0.1 * 0.98f64.powi(k);
                    brute_runs += 1;
                    let e = model(h, cfl, dx);
                    if e.l_error.is_some_and(|l| l <= 1e-3) {
                        brute = brute.min(e.work);
                    }
                }
            }
        }
        assert!(
            pick.result.work <= 1.15 * brute,
            "{} against {brute}",
            pick.result.work
        );
        assert!(calls * 1000 < brute_runs, "{calls} runs");
        assert!(calls as u64 <= max_runs(&search), "{calls} runs");
        assert_eq!(calls, found.trials.len());
        let l = &found.limits[0];
        assert!(l.largest_stable.unwrap() <= 2.15 && l.smallest_unstable.unwrap() > 2.15);
    }

    #[test]
    fn a_loose_target_coarsens_from_the_start() {
        // Met at the coarse spacing already: the pick is coarser still, never
        // the finer spacing the order was measured on.
        let search = Search {
            target: 0.05,
            h_ratios: vec![1.0],
            cfl: (0.5, 3.0),
            cfl_tol: 0.01,
            dx: 0.02,
            dx_min: 0.002,
        };
        let found = cheapest(&search, &mut |h, c, dx| model(h, c, dx));
        let pick = found.pick.unwrap();
        assert!(pick.dx_requested > 0.02, "{pick:?}");
        assert!(pick.result.l_error.unwrap() <= 0.05);
    }

    #[test]
    fn an_unreachable_target_and_an_unstable_range_are_said() {
        let search = Search {
            target: 1e-12,
            h_ratios: vec![1.0],
            cfl: (0.5, 1.0),
            cfl_tol: 0.01,
            dx: 0.08,
            dx_min: 0.04,
        };
        let found = cheapest(&search, &mut |h, c, dx| model(h, c, dx));
        assert!(found.pick.is_none() && found.margin.is_none());
        assert_eq!(
            found.limits[0].largest_stable,
            Some(1.0),
            "stable to the end"
        );
        let search = Search {
            cfl: (2.5, 3.0),
            ..search
        };
        let found = cheapest(&search, &mut |h, c, dx| model(h, c, dx));
        assert_eq!(found.limits[0].smallest_unstable, Some(2.5));
        assert!(found.pick.is_none());
    }

    /// `model`, with the configurations finer than `dx_refused` refused as the
    /// limits refuse them in bench.rs (unreachable, infinite work).
    fn answer(h: f64, cfl: f64, dx: f64, dx_refused: f64) -> Option<Evaluated> {
        (dx >= dx_refused).then(|| model(h, cfl, dx))
    }

    #[test]
    fn a_chain_replayed_one_run_at_a_time_finds_exactly_what_cheapest_finds() {
        let base = Search {
            target: 1e-3,
            h_ratios: vec![1.0, 1.2, 1.45],
            cfl: (0.5, 3.0),
            cfl_tol: 0.01,
            dx: 0.08,
            dx_min: 0.002,
        };
        let searches = [
            (base.clone(), 0.0),
            (
                Search {
                    target: 0.05,
                    h_ratios: vec![1.0],
                    dx: 0.02,
                    ..base.clone()
                },
                0.0,
            ),
            // Unreachable, and an unstable range.
            (
                Search {
                    target: 1e-12,
                    cfl: (0.5, 1.0),
                    dx_min: 0.04,
                    ..base.clone()
                },
                0.0,
            ),
            (
                Search {
                    cfl: (2.5, 3.0),
                    ..base.clone()
                },
                0.0,
            ),
            // The limits refuse the fine spacings the target needs.
            (base.clone(), 0.03),
        ];
        for (search, dx_refused) in searches {
            let direct = cheapest(&search, &mut |h, c, dx| {
                answer(h, c, dx, dx_refused).unwrap_or(Evaluated {
                    l_error: None,
                    work: f64::INFINITY,
                    dx,
                    cfl: c,
                })
            });
            let mut known: Vec<Known> = Vec::new();
            let replayed = loop {
                match next(&search, &known).unwrap() {
                    Next::Run {
                        h_ratio, cfl, dx, ..
                    } => {
                        let result = answer(h_ratio, cfl, dx, dx_refused);
                        known.push(Known {
                            h_ratio,
                            cfl_requested: cfl,
                            dx_requested: dx,
                            result,
                            refused: result.is_none().then(|| "over a limit".to_string()),
                        });
                        // Through JSON, as a job's chain state is stored.
                        known =
                            serde_json::from_value(serde_json::to_value(&known).unwrap()).unwrap();
                        assert!(known.len() as u64 <= max_runs(&search), "{search:?}");
                    }
                    Next::Done(found) => break found,
                }
            };
            assert_eq!(replayed, direct, "{search:?}");
            assert_eq!(known.len(), direct.trials.len());
        }
    }

    #[test]
    fn a_chain_state_that_is_not_the_searchs_is_an_error() {
        let search = Search {
            target: 1e-3,
            h_ratios: vec![1.0],
            cfl: (0.5, 3.0),
            cfl_tol: 0.01,
            dx: 0.08,
            dx_min: 0.002,
        };
        let Next::Run {
            h_ratio, cfl, dx, ..
        } = next(&search, &[]).unwrap()
        else {
            panic!("the first run")
        };
        assert_eq!((h_ratio, cfl, dx), (1.0, 0.5, 0.08));
        let wrong = Known {
            h_ratio: 1.2,
            cfl_requested: cfl,
            dx_requested: dx,
            result: Some(model(1.2, cfl, dx)),
            refused: None,
        };
        assert!(next(&search, &[wrong]).unwrap_err().contains("h/dx 1.2"));
        // Runs left over once the search is done.
        let one = Search {
            cfl: (2.5, 3.0),
            ..search.clone()
        };
        let first = Known {
            h_ratio: 1.0,
            cfl_requested: 2.5,
            dx_requested: 0.08,
            result: Some(model(1.0, 2.5, 0.08)),
            refused: None,
        };
        assert!(matches!(
            next(&one, std::slice::from_ref(&first)),
            Ok(Next::Done(_))
        ));
        assert!(next(&one, &[first.clone(), first]).is_err());
    }
}
