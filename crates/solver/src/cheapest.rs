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

/// Runs the search with `eval(h_ratio, cfl, dx)`.
pub fn cheapest(search: &Search, eval: &mut dyn FnMut(f64, f64, f64) -> Evaluated) -> Found {
    let mut trials: Vec<Trial> = Vec::new();
    let mut run = |h: f64, cfl: f64, dx: f64, stage: &'static str, trials: &mut Vec<Trial>| {
        if let Some(t) = trials
            .iter()
            .find(|t| t.h_ratio == h && t.cfl_requested == cfl && t.dx_requested == dx)
        {
            return t.result;
        }
        let result = eval(h, cfl, dx);
        trials.push(Trial {
            h_ratio: h,
            cfl_requested: cfl,
            dx_requested: dx,
            result,
            stage,
        });
        result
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
        if !stable(run(h, lo, dx0, "stability", &mut trials)) {
            limit.smallest_unstable = Some(lo);
            limits.push(limit);
            continue;
        }
        let (mut s, mut u) = (lo, hi);
        if stable(run(h, hi, dx0, "stability", &mut trials)) {
            s = hi;
        } else {
            while u - s > search.cfl_tol {
                let mid = 0.5 * (s + u);
                if stable(run(h, mid, dx0, "stability", &mut trials)) {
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
            run(h, cfl, dx0, "cfl", trials)
                .l_error
                .unwrap_or(f64::INFINITY)
        };
        let g = (5f64.sqrt() - 1.0) / 2.0;
        let (mut a, mut b) = ((0.5 * s).max(lo), s);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (error(c, &mut trials), error(d, &mut trials));
        while b - a > search.cfl_tol {
            if fc < fd {
                (b, d, fd) = (d, c, fc);
                c = b - g * (b - a);
                fc = error(c, &mut trials);
            } else {
                (a, c, fc) = (c, d, fd);
                d = a + g * (b - a);
                fd = error(d, &mut trials);
            }
        }
        // The limit itself is a candidate: the least error is often at it.
        let e_s = error(s, &mut trials);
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
        let e1 = run(h, cfl, 0.5 * dx0, "order", &mut trials).l_error;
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
            let r = run(h, cfl, next, "dx", &mut trials);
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
    Found {
        margin: best.as_ref().map(|(t, s)| 1.0 - t.cfl_requested / s),
        pick: best.map(|(t, _)| t),
        trials,
        limits,
    }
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
}
