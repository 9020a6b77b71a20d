//! Verification with uncertainty, on numbers from a set of grids: the observed
//! order of an error against the spacing with its 95 % interval, Celik et al.
//! (2008)'s grid convergence index with Richardson extrapolation (the procedure of
//! ASME V&V 20) and a least-squares variant over four or more grids after Eca &
//! Hoekstra (2014), the order of self-convergence (differences between grids, for
//! scenes without an exact solution), and whether the finest grids are in the
//! asymptotic range. Pure functions of their inputs.
//!
//! Spacings `h` are any consistent measure of grid size (dx in 1D and 2D alike);
//! inputs come in any order and are sorted finest first where it matters.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};

/// Roache's factor of safety for a study of three or more grids.
pub const SAFETY_FACTOR: f64 = 1.25;

/// A refinement ratio below this makes the GCI doubtful (Celik et al. 2008).
pub const MIN_RATIO: f64 = 1.3;

/// An observed order of convergence against the spacing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Order {
    /// Unweighted least-squares slope of ln E on ln h (positive when the error
    /// falls with h).
    pub fit: f64,
    /// 95 % confidence interval of `fit` from the Student t distribution with
    /// n - 2 degrees of freedom; null below three points (see `reason`).
    pub ci95: Option<[f64; 2]>,
    /// ln(E_coarse / E_fine) / ln(h_coarse / h_fine) from the end points; null
    /// where the end points give no number (equal spacings or errors).
    #[cfg_attr(feature = "openapi", schema(value_type = Option<f64>))]
    pub endpoints: f64,
    /// Points the fit used.
    pub points: usize,
    /// Why there is no interval, when there is none.
    pub reason: Option<String>,
}

/// Two-sided 95 % quantile of Student's t with `dof` degrees of freedom.
fn t95(dof: usize) -> f64 {
    StudentsT::new(0.0, 1.0, dof as f64)
        .expect("a positive number of degrees of freedom")
        .inverse_cdf(0.975)
}

/// Least-squares line y = a + b x with the standard error of b (`None` for two
/// points, where the line is exact). `None` when the xs do not vary.
fn line(xs: &[f64], ys: &[f64]) -> Option<(f64, f64, Option<f64>)> {
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    if !(sxx > 0.0) {
        return None;
    }
    let sxy: f64 = xs.iter().zip(ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let b = sxy / sxx;
    let a = my - b * mx;
    let se = (xs.len() > 2).then(|| {
        let ssr: f64 = xs
            .iter()
            .zip(ys)
            .map(|(x, y)| (y - a - b * x).powi(2))
            .sum();
        (ssr / (n - 2.0) / sxx).sqrt()
    });
    Some((a, b, se))
}

/// The observed order of `errors` against `spacings`: `None` with fewer than two
/// distinct spacings or any value that is not positive and finite.
pub fn observed_order(spacings: &[f64], errors: &[f64]) -> Option<Order> {
    assert_eq!(spacings.len(), errors.len());
    let positive = |v: &f64| v.is_finite() && *v > 0.0;
    if !spacings.iter().all(positive) || !errors.iter().all(positive) {
        return None;
    }
    let xs: Vec<f64> = spacings.iter().map(|h| h.ln()).collect();
    let ys: Vec<f64> = errors.iter().map(|e| e.ln()).collect();
    let (_, slope, se) = line(&xs, &ys)?;
    let fine = (0..xs.len()).min_by(|&a, &b| xs[a].total_cmp(&xs[b]))?;
    let coarse = (0..xs.len()).max_by(|&a, &b| xs[a].total_cmp(&xs[b]))?;
    let endpoints = (ys[coarse] - ys[fine]) / (xs[coarse] - xs[fine]);
    let n = xs.len();
    let (ci95, reason) = match se {
        Some(se) => {
            let half = t95(n - 2) * se;
            (Some([slope - half, slope + half]), None)
        }
        None => (
            None,
            Some("two points: an interval needs three or more".to_string()),
        ),
    };
    Some(Order {
        fit: slope,
        ci95,
        endpoints,
        points: n,
        reason,
    })
}

/// What makes a GCI doubtful.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "kebab-case")]
pub enum GciFlag {
    /// The differences between successive grids change sign.
    Oscillatory,
    /// A refinement ratio is below 1.3.
    #[serde(rename = "ratio-below-1.3")]
    RatioBelow13,
    /// The two finer grids give the same value: no order can be observed.
    NoChange,
    /// The fixed-point iteration for the apparent order did not settle.
    NotConverged,
    /// The apparent order is far from a plausible one (below 0.5 or above 8).
    ImplausibleOrder,
}

/// The least-squares variant over four or more grids: phi = phi0 + alpha h^p
/// fitted to every grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LeastSquaresGci {
    /// Fitted order.
    pub p: f64,
    /// phi0, the value at h = 0.
    pub extrapolated: f64,
    /// 1.25 |phi_1 - phi0| / |phi_1|.
    pub gci_fine: f64,
    /// Root-mean-square residual of the fit, relative to |phi_1|.
    pub residual: f64,
    /// Grids fitted.
    pub grids: usize,
}

/// Celik et al. (2008)'s procedure on the three finest grids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Gci {
    /// Apparent order.
    pub p: f64,
    /// Richardson-extrapolated value phi_ext^21.
    pub extrapolated: f64,
    /// Approximate relative error |phi_1 - phi_2| / |phi_1|, a fraction.
    pub e_a: f64,
    /// Extrapolated relative error |phi_ext - phi_1| / |phi_ext|, a fraction.
    pub e_ext: f64,
    /// GCI of the finest grid, 1.25 e_a / (r21^p - 1), a fraction.
    pub gci_fine: f64,
    /// h_2 / h_1.
    pub r21: f64,
    /// h_3 / h_2.
    pub r32: f64,
    /// What makes the numbers doubtful (empty: nothing known).
    pub flags: Vec<GciFlag>,
    /// The variant over all grids when there are four or more.
    pub least_squares: Option<LeastSquaresGci>,
}

/// Celik et al. (2008)'s GCI of `values` on grids of spacing `spacings` (three or
/// more grids, distinct spacings; `None` otherwise), with the least-squares
/// variant when there are four or more.
pub fn gci(spacings: &[f64], values: &[f64]) -> Option<Gci> {
    assert_eq!(spacings.len(), values.len());
    if spacings.len() < 3 || !values.iter().chain(spacings).all(|v| v.is_finite()) {
        return None;
    }
    let mut grids: Vec<(f64, f64)> = spacings
        .iter()
        .copied()
        .zip(values.iter().copied())
        .collect();
    grids.sort_by(|a, b| a.0.total_cmp(&b.0));
    if grids.windows(2).any(|w| !(w[0].0 < w[1].0)) || !(grids[0].0 > 0.0) {
        return None;
    }
    let [(h1, f1), (h2, f2), (h3, f3)] = [grids[0], grids[1], grids[2]];
    let (r21, r32) = (h2 / h1, h3 / h2);
    let (e21, e32) = (f2 - f1, f3 - f2);
    let mut flags = Vec::new();
    if r21 < MIN_RATIO || r32 < MIN_RATIO {
        flags.push(GciFlag::RatioBelow13);
    }
    let s = (e32 / e21).signum();
    if s < 0.0 {
        flags.push(GciFlag::Oscillatory);
    }
    let p = if e21 == 0.0 || e32 == 0.0 {
        flags.push(GciFlag::NoChange);
        f64::NAN
    } else {
        // p = |ln|e32/e21| + q(p)| / ln r21, q(p) = ln((r21^p - s) / (r32^p - s)).
        let ratio = (e32 / e21).abs().ln();
        let mut p = (ratio / r21.ln()).abs();
        let mut settled = false;
        for _ in 0..200 {
            let q = ((r21.powf(p) - s) / (r32.powf(p) - s)).ln();
            let next = ((ratio + q) / r21.ln()).abs();
            if !next.is_finite() {
                break;
            }
            if (next - p).abs() < 1e-12 * next.max(1.0) {
                p = next;
                settled = true;
                break;
            }
            p = next;
        }
        if !settled {
            flags.push(GciFlag::NotConverged);
        }
        p
    };
    if p.is_finite() && !(0.5..=8.0).contains(&p) {
        flags.push(GciFlag::ImplausibleOrder);
    }
    let rp = r21.powf(p);
    let extrapolated = (rp * f1 - f2) / (rp - 1.0);
    let e_a = ((f1 - f2) / f1).abs();
    let e_ext = ((extrapolated - f1) / extrapolated).abs();
    let gci_fine = SAFETY_FACTOR * e_a / (rp - 1.0);
    Some(Gci {
        p,
        extrapolated,
        e_a,
        e_ext,
        gci_fine,
        r21,
        r32,
        flags,
        least_squares: (grids.len() >= 4).then(|| least_squares(&grids)).flatten(),
    })
}

/// The p in `[lo, hi]` that minimises `f`: a scan over `cells` cells, then a
/// golden-section search in the cells beside the best point (orders are smooth
/// and the scan keeps a search off a far local minimum). `None` where `f` is.
fn minimise(f: impl Fn(f64) -> Option<f64>, lo: f64, hi: f64, cells: usize) -> Option<f64> {
    let at = |i: usize| lo + (hi - lo) * i as f64 / cells as f64;
    let best = (0..=cells)
        .filter_map(|i| f(at(i)).map(|v| (i, v)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?
        .0;
    let (mut a, mut b) = (at(best.saturating_sub(1)), at((best + 1).min(cells)));
    let g = (5f64.sqrt() - 1.0) / 2.0;
    // Each step keeps one of the two inner points, so it costs one evaluation.
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c)?, f(d)?);
    while b - a > 1e-13 * a.abs().max(1.0) {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - g * (b - a);
            fc = f(c)?;
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + g * (b - a);
            fd = f(d)?;
        }
    }
    Some(0.5 * (a + b))
}

/// phi = phi0 + alpha h^p over `grids` (finest first) by least squares: for each p
/// the best phi0 and alpha are linear; p minimises the residual ([`minimise`]).
fn least_squares(grids: &[(f64, f64)]) -> Option<LeastSquaresGci> {
    let residual = |p: f64| -> Option<(f64, f64, f64)> {
        let xs: Vec<f64> = grids.iter().map(|g| g.0.powf(p)).collect();
        let ys: Vec<f64> = grids.iter().map(|g| g.1).collect();
        let (phi0, alpha, _) = line(&xs, &ys)?;
        let ssr: f64 = xs
            .iter()
            .zip(&ys)
            .map(|(x, y)| (y - phi0 - alpha * x).powi(2))
            .sum();
        Some((ssr, phi0, alpha))
    };
    let p = minimise(|p| residual(p).map(|r| r.0), 0.05, 8.0, 160)?;
    let (ssr, phi0, _) = residual(p)?;
    let f1 = grids[0].1;
    Some(LeastSquaresGci {
        p,
        extrapolated: phi0,
        gci_fine: SAFETY_FACTOR * ((f1 - phi0) / f1).abs(),
        residual: (ssr / grids.len() as f64).sqrt() / f1.abs(),
        grids: grids.len(),
    })
}

/// The order of self-convergence from the differences `d_i = ||u_i - u_1||` of
/// each coarser grid i from the finest (spacing `h_1`), fitted as
/// `d_i = C (h_i^p - h_1^p)` in log space (a plain power law `C h_i^p` on these
/// differences overstates p, since `d_i` vanishes at `h_1`, not at 0). Two
/// differences give the order exactly (no interval); three or more give a 95 %
/// interval from the linearised fit (n - 2 degrees of freedom).
pub fn self_order(h_finest: f64, spacings: &[f64], differences: &[f64]) -> Option<Order> {
    assert_eq!(spacings.len(), differences.len());
    let ok = |v: &f64| v.is_finite() && *v > 0.0;
    if spacings.len() < 2
        || !ok(&h_finest)
        || !differences.iter().all(ok)
        || !spacings.iter().all(|h| ok(h) && *h > h_finest)
    {
        return None;
    }
    let ys: Vec<f64> = differences.iter().map(|d| d.ln()).collect();
    // For fixed p the best ln C is the mean residual: minimise over p alone.
    let fit = |p: f64| -> (f64, f64) {
        let f: Vec<f64> = spacings
            .iter()
            .map(|h| (h.powf(p) - h_finest.powf(p)).ln())
            .collect();
        let c = ys.iter().zip(&f).map(|(y, f)| y - f).sum::<f64>() / ys.len() as f64;
        let ssr = ys.iter().zip(&f).map(|(y, f)| (y - c - f).powi(2)).sum();
        (ssr, c)
    };
    let p = minimise(|p| Some(fit(p).0), 0.05, 10.0, 400)?;
    let n = spacings.len();
    let fine = (0..n).min_by(|&i, &j| spacings[i].total_cmp(&spacings[j]))?;
    let coarse = (0..n).max_by(|&i, &j| spacings[i].total_cmp(&spacings[j]))?;
    // The same model through the two extreme differences alone.
    let endpoints = two_point_self_order(
        h_finest,
        (spacings[fine], differences[fine]),
        (spacings[coarse], differences[coarse]),
    )
    .unwrap_or(f64::NAN);
    let (ci95, reason) = if n > 2 {
        // Jacobian of the model (ln C, p) -> ln C + ln(h^p - h1^p).
        let (ssr, _) = fit(p);
        let dfdp: Vec<f64> = spacings
            .iter()
            .map(|h| {
                (h.powf(p) * h.ln() - h_finest.powf(p) * h_finest.ln())
                    / (h.powf(p) - h_finest.powf(p))
            })
            .collect();
        let mean = dfdp.iter().sum::<f64>() / n as f64;
        let sxx: f64 = dfdp.iter().map(|d| (d - mean).powi(2)).sum();
        if sxx > 0.0 {
            let se = (ssr / (n - 2) as f64 / sxx).sqrt();
            let half = t95(n - 2) * se;
            (Some([p - half, p + half]), None)
        } else {
            (
                None,
                Some("the differences do not determine the order".to_string()),
            )
        }
    } else {
        (
            None,
            Some("two differences (three grids): the order is exact, with no interval".into()),
        )
    };
    Some(Order {
        fit: p,
        ci95,
        endpoints,
        points: n + 1,
        reason,
    })
}

/// p with d_a / d_b = (h_a^p - h1^p) / (h_b^p - h1^p), by bisection (the ratio is
/// monotone in p for h1 < h_a < h_b).
fn two_point_self_order(h1: f64, a: (f64, f64), b: (f64, f64)) -> Option<f64> {
    if a.0 == b.0 {
        return None;
    }
    let (a, b) = if a.0 < b.0 { (a, b) } else { (b, a) };
    let target = (a.1 / b.1).ln();
    let g = |p: f64| ((a.0.powf(p) - h1.powf(p)) / (b.0.powf(p) - h1.powf(p))).ln() - target;
    let (mut lo, mut hi) = (1e-3, 20.0);
    if g(lo).signum() == g(hi).signum() {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid).signum() == g(lo).signum() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// Space and time orders apart, from a signed error `s` over grids that vary the
/// spacing and the time step together.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SpaceTime {
    /// The order in the spacing, `p` of `A h^p`.
    pub space: Order,
    /// The order in the time step, `q` of `B tau^q`.
    pub time: Order,
    /// `A`, in the unit of the error per m^p.
    pub space_coefficient: f64,
    /// `B`, in the unit of the error per m^q.
    pub time_coefficient: f64,
    /// RMS of the fit's relative residuals, (s - fit) / s.
    pub residual: f64,
    /// Whether the grids are in the asymptotic range for this model: not when an
    /// order's interval is wider than a quarter of it; unknown when an order has
    /// none; else the fit again without the coarsest spacing (`local_orders`: its
    /// space and time orders) must give orders within the first fit's 95 %
    /// intervals (or 10 %). On coarse grids a two-term model with free powers can
    /// trade one term for the other and still fit closely; this is what says so.
    pub asymptotic: Asymptotic,
}

/// Solves the symmetric positive definite system `a x = b` in place by Cholesky;
/// `None` when `a` is not positive definite (the parameters are not determined).
fn cholesky_solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for j in 0..N {
        let d = a[j][j] - (0..j).map(|k| a[j][k] * a[j][k]).sum::<f64>();
        if !(d > 0.0) {
            return None;
        }
        a[j][j] = d.sqrt();
        for i in j + 1..N {
            a[i][j] = (a[i][j] - (0..j).map(|k| a[i][k] * a[j][k]).sum::<f64>()) / a[j][j];
        }
    }
    for i in 0..N {
        b[i] = (b[i] - (0..i).map(|k| a[i][k] * b[k]).sum::<f64>()) / a[i][i];
    }
    for i in (0..N).rev() {
        b[i] = (b[i] - (i + 1..N).map(|k| a[k][i] * b[k]).sum::<f64>()) / a[i][i];
    }
    Some(b)
}

/// Separate orders of space and time from a signed error over grids `(h, tau, s)`:
/// `h` the spacing, `tau` the time step in any unit (c0 dt, or CFL times h: a
/// constant factor only rescales `B`), `s` a signed error (a linear functional of
/// the error field, such as the shift of a pulse), fitted by least squares as
/// `s = A h^p + B tau^q`. Signed, because in the staggered leap-frog the time
/// and space terms have opposite signs and partly cancel: a norm of the error
/// would add them. Residuals are relative (see the weights below). For each
/// (p, q) the best A and B are linear; p and q minimise the residual (a nested
/// [`minimise`]); the intervals are the linearised fit's
/// (Student t, n - 4 degrees of freedom), so they need five grids or more.
/// `None` unless both h and tau take at least two values apart from each other
/// (four grids, two spacings, two time steps per spacing at least somewhere).
pub fn space_time_orders(grids: &[(f64, f64, f64)]) -> Option<SpaceTime> {
    let mut st = fit_space_time(grids)?;
    let coarsest = grids.iter().map(|g| g.0).fold(f64::NEG_INFINITY, f64::max);
    let finer: Vec<(f64, f64, f64)> = grids.iter().copied().filter(|g| g.0 < coarsest).collect();
    let half = |o: &Order| o.ci95.map(|[lo, hi]| 0.5 * (hi - lo));
    let wide = [("space", &st.space), ("time", &st.time)]
        .into_iter()
        .find(|(_, o)| half(o).is_some_and(|h| h > 0.25 * o.fit.abs()));
    let open = [("space", &st.space), ("time", &st.time)]
        .into_iter()
        .find(|(_, o)| o.ci95.is_none());
    st.asymptotic = if let Some((part, o)) = wide {
        Asymptotic {
            in_range: Some(false),
            local_orders: Vec::new(),
            reason: format!(
                "the {part} order {:.3} has an interval wider than a quarter of it: the grids do not pin the model down",
                o.fit
            ),
        }
    } else if let Some((part, o)) = open {
        Asymptotic {
            in_range: None,
            local_orders: Vec::new(),
            reason: format!(
                "the {part} order has no interval ({})",
                o.reason.as_deref().unwrap_or("none")
            ),
        }
    } else {
        match fit_space_time(&finer) {
            None => Asymptotic {
                in_range: None,
                local_orders: Vec::new(),
                reason: "too few grids without the coarsest spacing to fit again".to_string(),
            },
            Some(f) => {
                let agrees = |a: &Order, b: &Order| {
                    (a.fit - b.fit).abs() <= half(a).unwrap_or(0.0).max(0.1 * a.fit.abs())
                };
                let in_range = agrees(&st.space, &f.space) && agrees(&st.time, &f.time);
                Asymptotic {
                    in_range: Some(in_range),
                    local_orders: vec![f.space.fit, f.time.fit],
                    reason: format!(
                        "without the coarsest spacing the orders are {:.3} (space) and {:.3} \
                         (time), {} {:.3} and {:.3}",
                        f.space.fit,
                        f.time.fit,
                        if in_range {
                            "agreeing with"
                        } else {
                            "not within the intervals of"
                        },
                        st.space.fit,
                        st.time.fit
                    ),
                }
            }
        }
    };
    Some(st)
}

/// The fit of [`space_time_orders`], without the asymptotic verdict.
fn fit_space_time(grids: &[(f64, f64, f64)]) -> Option<SpaceTime> {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    if grids.len() < 4
        || !grids
            .iter()
            .all(|&(h, tau, s)| ok(h) && ok(tau) && s.is_finite())
    {
        return None;
    }
    // Time steps must vary at a fixed spacing, else tau^q and h^p cannot be told
    // apart (tau is proportional to h at a fixed CFL).
    let varies_at_some_h = grids.iter().any(|a| {
        grids
            .iter()
            .any(|b| a.0 == b.0 && (a.1 / b.1 - 1.0).abs() > 1e-9)
    });
    let spacings_vary = grids.iter().any(|a| a.0 != grids[0].0);
    if !varies_at_some_h || !spacings_vary {
        return None;
    }
    // Relative residuals (each weighted by 1 / s^2), as a fit of ln E is for one
    // power law: the errors span decades, and unweighted the coarsest grids, where
    // the higher-order terms are largest, would set both orders. `r` is the
    // square root of the weight and `sign` the weighted s (= s / |s|).
    let r: Vec<f64> = grids.iter().map(|g| 1.0 / g.2.abs()).collect();
    if !r.iter().all(|r| r.is_finite()) {
        return None;
    }
    let sign: Vec<f64> = grids.iter().map(|g| g.2.signum()).collect();
    let (ln_h, ln_tau): (Vec<f64>, Vec<f64>) = grids.iter().map(|g| (g.0.ln(), g.1.ln())).unzip();
    // The weighted columns h^p and tau^q. The nested search evaluates the fit some
    // 15,000 times: h^p is made once per p for all its q.
    let column = |ln: &[f64], p: f64| -> Vec<f64> {
        ln.iter().zip(&r).map(|(l, r)| r * (p * l).exp()).collect()
    };
    // (weighted residual sum of squares, A, B) for the columns xs, ys.
    let solve = |xs: &[f64], ys: &[f64]| -> Option<(f64, f64, f64)> {
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        let [a, b] = cholesky_solve(
            [[dot(xs, xs), dot(xs, ys)], [dot(xs, ys), dot(ys, ys)]],
            [dot(xs, &sign), dot(ys, &sign)],
        )?;
        let ssr = xs
            .iter()
            .zip(ys)
            .zip(&sign)
            .map(|((x, y), s)| (s - a * x - b * y).powi(2))
            .sum();
        Some((ssr, a, b))
    };
    let (lo, hi, cells) = (0.25, 8.0, 62);
    let best_q = |p: f64| {
        let xs = column(&ln_h, p);
        let q = minimise(
            |q| solve(&xs, &column(&ln_tau, q)).map(|f| f.0),
            lo,
            hi,
            cells,
        )?;
        Some((q, solve(&xs, &column(&ln_tau, q))?))
    };
    let p = minimise(|p| best_q(p).map(|(_, f)| f.0), lo, hi, cells)?;
    let (q, (ssr, a, b)) = best_q(p)?;
    let n = grids.len();
    // Local orders through the extreme points of each part, with the other part
    // taken off the data: the same model, read on the two ends of each axis.
    let ends = |key: fn(&(f64, f64, f64)) -> f64, other: &dyn Fn(&(f64, f64, f64)) -> f64| {
        let lo = grids.iter().min_by(|x, y| key(x).total_cmp(&key(y)))?;
        let hi = grids.iter().max_by(|x, y| key(x).total_cmp(&key(y)))?;
        let part = |g: &(f64, f64, f64)| g.2 - other(g);
        Some((part(hi) / part(lo)).ln() / (key(hi) / key(lo)).ln())
    };
    let space_ends = ends(|g| g.0, &|g| b * g.1.powf(q)).unwrap_or(f64::NAN);
    let time_ends = ends(|g| g.1, &|g| a * g.0.powf(p)).unwrap_or(f64::NAN);
    // Gauss-Newton covariance of (A, B, p, q): s^2 (J^T J)^-1, with J's columns
    // the model's derivatives. Only the diagonal entries for p and q are needed:
    // solve J^T J x = e_k for k = p, q.
    let (ci, reason) = if n > 4 {
        let mut jtj = [[0.0; 4]; 4];
        let (xs, ys) = (column(&ln_h, p), column(&ln_tau, q));
        for i in 0..n {
            let (x, y) = (xs[i], ys[i]);
            let j = [x, y, a * x * ln_h[i], b * y * ln_tau[i]];
            for r in 0..4 {
                for c in 0..4 {
                    jtj[r][c] += j[r] * j[c];
                }
            }
        }
        let var = ssr / (n - 4) as f64;
        let t = t95(n - 4);
        let half = |k: usize| {
            let mut e = [0.0; 4];
            e[k] = 1.0;
            cholesky_solve(jtj, e).map(|x| t * (var * x[k]).sqrt())
        };
        match (half(0), half(1), half(2), half(3)) {
            (Some(ha), Some(hb), Some(hp), Some(hq)) => {
                // A term whose coefficient is not told from zero has no order to
                // speak of (its power is then free).
                let seen = |c: f64, h: f64| c.abs() > h;
                (Some((hp, hq, seen(a, ha), seen(b, hb))), None)
            }
            _ => (
                None,
                Some("the grids do not determine both orders".to_string()),
            ),
        }
    } else {
        (
            None,
            Some("four grids: the fit is exact, with no interval; five or more give one".into()),
        )
    };
    // An order the search left at an end of its range, or whose term is not told
    // from zero, is no estimate: no interval, and the reason.
    let at_edge = |v: f64| (v - lo).abs() < 1e-6 || (hi - v).abs() < 1e-6;
    let order = |fit: f64, half: Option<(f64, bool)>, endpoints: f64| {
        let why_not = if at_edge(fit) {
            Some(format!(
                "at the end of the searched range [{lo}, {hi}]: the signed errors do not \
                 follow A h^p + B tau^q"
            ))
        } else if half.is_some_and(|(_, seen)| !seen) {
            Some("its term's coefficient is within its 95 % interval of zero".to_string())
        } else {
            reason.clone()
        };
        Order {
            fit,
            ci95: half
                .filter(|_| why_not.is_none())
                .map(|(h, _)| [fit - h, fit + h]),
            endpoints,
            points: n,
            reason: why_not,
        }
    };
    Some(SpaceTime {
        space: order(p, ci.map(|c| (c.0, c.2)), space_ends),
        time: order(q, ci.map(|c| (c.1, c.3)), time_ends),
        space_coefficient: a,
        time_coefficient: b,
        residual: (ssr / n as f64).sqrt(),
        asymptotic: Asymptotic {
            in_range: None,
            local_orders: Vec::new(),
            reason: String::new(),
        },
    })
}

/// Whether the finest grids of a study are in the asymptotic range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Asymptotic {
    /// The verdict; null when it cannot be told (fewer than three grids).
    pub in_range: Option<bool>,
    /// Local orders ln(E_i+1 / E_i) / ln(h_i+1 / h_i) of successive pairs, finest
    /// pair first.
    pub local_orders: Vec<f64>,
    /// What the verdict rests on.
    pub reason: String,
}

/// The finest grids are taken to be in the asymptotic range when the local orders
/// of the two finest pairs agree within the fitted order's 95 % interval (or 10 %
/// of the order, whichever is wider), and that interval is itself at most a
/// quarter of the order on each side: from three grids (one degree of freedom,
/// t = 12.7) an interval is wider than the local orders' difference whatever
/// they are, so agreement within it alone would say yes to local orders of -2.3
/// and 4.4 (the space-and-time verdict's rule, `space_time_orders`).
pub fn asymptotic(spacings: &[f64], errors: &[f64], order: Option<&Order>) -> Asymptotic {
    let mut grids: Vec<(f64, f64)> = spacings
        .iter()
        .copied()
        .zip(errors.iter().copied())
        .collect();
    grids.sort_by(|a, b| a.0.total_cmp(&b.0));
    let local_orders: Vec<f64> = grids
        .windows(2)
        .map(|w| (w[1].1 / w[0].1).ln() / (w[1].0 / w[0].0).ln())
        .collect();
    let Some(order) = order.filter(|_| local_orders.len() >= 2) else {
        return Asymptotic {
            in_range: None,
            local_orders,
            reason: "fewer than three grids".to_string(),
        };
    };
    let ci_half = order.ci95.map_or(0.0, |[lo, hi]| 0.5 * (hi - lo));
    let (a, b) = (local_orders[0], local_orders[1]);
    if !(ci_half <= 0.25 * order.fit.abs()) {
        return Asymptotic {
            in_range: Some(false),
            local_orders,
            reason: format!(
                "the fitted order {:.3} has a 95 % interval of +-{ci_half:.3}, wider than a \
                 quarter of it (local orders {a:.3} and {b:.3})",
                order.fit
            ),
        };
    }
    let half = ci_half.max(0.1 * order.fit.abs());
    let agree = (a - b).abs() <= half;
    Asymptotic {
        in_range: Some(agree),
        local_orders,
        reason: if agree {
            format!("the finest pairs' local orders {a:.3} and {b:.3} agree within {half:.3}")
        } else {
            format!(
                "the finest pairs' local orders {a:.3} and {b:.3} differ by more than {half:.3}"
            )
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn celik_2008_worked_example() {
        // Celik et al. (2008), Table 1, phi = dimensionless reattachment length on
        // 18000, 8000 and 4500 cells in 2D: h = (1/N)^(1/2).
        let h: Vec<f64> = [18000.0f64, 8000.0, 4500.0]
            .iter()
            .map(|n| (1.0 / n).sqrt())
            .collect();
        let g = gci(&h, &[6.063, 5.972, 5.863]).unwrap();
        assert!((g.r21 - 1.5).abs() < 1e-12 && (g.r32 - 4.0 / 3.0).abs() < 1e-12);
        assert!((g.p - 1.53).abs() < 0.005, "p {}", g.p);
        assert!(
            (g.extrapolated - 6.1685).abs() < 0.0005,
            "{}",
            g.extrapolated
        );
        assert!((g.e_a - 0.015).abs() < 0.0005, "e_a {}", g.e_a);
        assert!((g.e_ext - 0.017).abs() < 0.0005, "e_ext {}", g.e_ext);
        assert!((g.gci_fine - 0.0217).abs() < 0.00005, "gci {}", g.gci_fine);
        assert!(g.flags.is_empty(), "{:?}", g.flags);
        assert_eq!(g.least_squares, None);
    }

    #[test]
    fn gci_recovers_an_exact_power_law_and_flags_what_is_doubtful() {
        // phi = 2 + 3 h^2 on four grids: Richardson is exact, and so is the fit.
        let h = [0.1, 0.2, 0.4, 0.8];
        let phi: Vec<f64> = h.iter().map(|h| 2.0 + 3.0 * h * h).collect();
        let g = gci(&h, &phi).unwrap();
        assert!((g.p - 2.0).abs() < 1e-9 && (g.extrapolated - 2.0).abs() < 1e-12);
        let ls = g.least_squares.unwrap();
        assert!((ls.p - 2.0).abs() < 1e-6 && (ls.extrapolated - 2.0).abs() < 1e-9);
        assert_eq!(ls.grids, 4);
        // Oscillating differences, and a ratio of 1.2.
        let g = gci(&[1.0, 1.2, 2.0], &[1.0, 1.1, 1.05]).unwrap();
        assert!(g.flags.contains(&GciFlag::Oscillatory), "{:?}", g.flags);
        assert!(g.flags.contains(&GciFlag::RatioBelow13), "{:?}", g.flags);
        let names = serde_json::to_value(&g.flags).unwrap();
        assert_eq!(names[0], "ratio-below-1.3", "{names}");
        assert_eq!(names[1], "oscillatory", "{names}");
        let g = gci(&[1.0, 2.0, 4.0], &[1.0, 1.0, 1.5]).unwrap();
        assert!(g.flags.contains(&GciFlag::NoChange));
        assert!(gci(&[1.0, 2.0], &[1.0, 2.0]).is_none());
        assert!(gci(&[1.0, 1.0, 2.0], &[1.0, 2.0, 3.0]).is_none());
    }

    #[test]
    fn observed_order_with_a_hand_worked_interval() {
        // ln E = ln 3 + 2 ln h + r with residuals r = (+0.01, -0.02, +0.01) at
        // ln h = (-1, 0, 1): slope 2 exactly (the residuals are orthogonal to ln
        // h), SSR = 6e-4, Sxx = 2, se = sqrt(6e-4 / 1 / 2), t(0.975, 1) = 12.7062.
        let lnh = [-1.0f64, 0.0, 1.0];
        let r = [0.01, -0.02, 0.01];
        let h: Vec<f64> = lnh.iter().map(|x| x.exp()).collect();
        let e: Vec<f64> = lnh
            .iter()
            .zip(r)
            .map(|(x, r)| (3f64.ln() + 2.0 * x + r).exp())
            .collect();
        let o = observed_order(&h, &e).unwrap();
        assert!((o.fit - 2.0).abs() < 1e-12, "{o:?}");
        let half = 12.706_204_736 * (6e-4f64 / 2.0).sqrt();
        let [lo, hi] = o.ci95.unwrap();
        assert!(
            (hi - 2.0 - half).abs() < 1e-6 && (2.0 - lo - half).abs() < 1e-6,
            "{o:?}"
        );
        assert!((o.endpoints - 2.0).abs() < 1e-12);
        assert_eq!(o.points, 3);
        // Two points: the order, and no interval, with the reason.
        let o = observed_order(&h[..2], &e[..2]).unwrap();
        assert!(o.ci95.is_none() && o.reason.is_some());
        assert!(observed_order(&[0.1], &[1.0]).is_none());
        assert!(observed_order(&[0.1, 0.2], &[0.0, 1.0]).is_none());
    }

    #[test]
    fn self_convergence_fits_differences_from_the_finest_grid() {
        // u_h = u + C h^2: differences from the finest are C (h^2 - h1^2). A plain
        // power law on them overstates the order (2.8 on 0.02..0.08); this fit
        // recovers 2.
        let h1 = 0.02;
        let hs = [0.04, 0.06, 0.08];
        let d: Vec<f64> = hs.iter().map(|h| 5.0 * (h * h - h1 * h1)).collect();
        let plain = observed_order(&hs, &d).unwrap().fit;
        assert!(plain > 2.3, "plain power law {plain}");
        let o = self_order(h1, &hs, &d).unwrap();
        assert!((o.fit - 2.0).abs() < 1e-6, "{o:?}");
        assert!((o.endpoints - 2.0).abs() < 1e-6, "{o:?}");
        let [lo, hi] = o.ci95.unwrap();
        assert!(lo <= 2.0 && 2.0 <= hi && hi - lo < 1e-4, "{o:?}");
        assert_eq!(o.points, 4);
        // Two differences: exact, no interval.
        let o = self_order(h1, &hs[..2], &d[..2]).unwrap();
        assert!((o.fit - 2.0).abs() < 1e-6 && o.ci95.is_none());
        assert!(self_order(h1, &[0.01, 0.04], &[1.0, 2.0]).is_none());
    }

    #[test]
    fn the_asymptotic_range_is_told_by_the_finest_local_orders() {
        let h = [0.02, 0.04, 0.08, 0.16];
        let e: Vec<f64> = h.iter().map(|h| h * h).collect();
        let o = observed_order(&h, &e).unwrap();
        let a = asymptotic(&h, &e, Some(&o));
        assert_eq!(a.in_range, Some(true), "{a:?}");
        assert_eq!(a.local_orders.len(), 3);
        // An error floor (another term, e.g. time, that the spacing does not reduce)
        // that the finest grids reach.
        let e: Vec<f64> = h.iter().map(|h| h * h + 4e-4).collect();
        let o = observed_order(&h, &e).unwrap();
        let a = asymptotic(&h, &e, Some(&o));
        assert_eq!(a.in_range, Some(false), "{a:?}");
        let a = asymptotic(&h[..2], &e[..2], None);
        assert_eq!(a.in_range, None);
        // Three grids whose errors go down and up (SPH on the plane wave): the
        // interval from one degree of freedom spans both local orders, and is far
        // wider than the order itself.
        let h = [0.1, 0.2, 0.4];
        let e = [0.0814, 0.0164, 0.334];
        let o = observed_order(&h, &e).unwrap();
        let a = asymptotic(&h, &e, Some(&o));
        assert_eq!(a.in_range, Some(false), "{a:?}");
        assert!(a.reason.contains("quarter"), "{}", a.reason);
    }

    #[test]
    fn space_and_time_orders_come_apart_on_signed_errors() {
        // s = -30 h^2 + 300 tau^3 exactly, tau = cfl h: the fit recovers both.
        let mut grids = Vec::new();
        for h in [0.02, 0.04, 0.06, 0.08, 0.1] {
            for cfl in [0.1, 0.5, 0.9] {
                let tau: f64 = cfl * h;
                grids.push((h, tau, -30.0 * h * h + 300.0 * tau.powi(3)));
            }
        }
        let st = space_time_orders(&grids).unwrap();
        assert!((st.space.fit - 2.0).abs() < 1e-6, "{st:?}");
        assert!((st.time.fit - 3.0).abs() < 1e-4, "{st:?}");
        assert!((st.space_coefficient + 30.0).abs() < 1e-4, "{st:?}");
        assert!((st.time_coefficient - 300.0).abs() < 1e-2, "{st:?}");
        assert!(st.residual < 1e-6);
        assert_eq!(st.asymptotic.in_range, Some(true), "{st:?}");
        // Each end's local order: space from h 0.02 to 0.1, time likewise.
        assert!((st.space.endpoints - 2.0).abs() < 1e-4, "{st:?}");
        assert!((st.time.endpoints - 3.0).abs() < 1e-3, "{st:?}");
        // Relative noise of up to 0.5 %: the 95 % intervals hold the truth.
        let noisy: Vec<(f64, f64, f64)> = grids
            .iter()
            .enumerate()
            .map(|(i, &(h, tau, s))| {
                let u = ((i * 7919) % 13) as f64 / 6.0 - 1.0;
                (h, tau, s * (1.0 + 5e-3 * u))
            })
            .collect();
        let st = space_time_orders(&noisy).unwrap();
        let [lo, hi] = st.space.ci95.unwrap();
        assert!(lo < 2.0 && 2.0 < hi && hi - lo < 0.05, "{st:?}");
        let [lo, hi] = st.time.ci95.unwrap();
        assert!(lo < 3.0 && 3.0 < hi, "{st:?}");
        // One CFL only: tau is proportional to h, the two parts cannot be told apart.
        let one_cfl: Vec<_> = grids
            .iter()
            .copied()
            .filter(|g| (g.1 / g.0 - 0.5).abs() < 1e-12)
            .collect();
        assert!(space_time_orders(&one_cfl).is_none());
        // A time part too small to see: its order runs to the end of the range
        // and is said to be no estimate.
        let flat: Vec<_> = grids
            .iter()
            .map(|&(h, tau, _)| (h, tau, -30.0 * h * h))
            .collect();
        let st = space_time_orders(&flat).unwrap();
        assert!(st.time.ci95.is_none() && st.time.reason.is_some(), "{st:?}");
        // A model that trades its terms on coarse grids: a strong dx^4 term
        // fitted by two free powers is told by the refit without the coarsest
        // spacing.
        let coarse: Vec<(f64, f64, f64)> = [0.08, 0.1, 0.12, 0.16]
            .iter()
            .flat_map(|&h: &f64| {
                [0.3, 0.6, 0.9].map(|c: f64| {
                    let tau = c * h;
                    (h, tau, -30.0 * h * h + 3.0 * tau * tau + 400.0 * h.powi(4))
                })
            })
            .collect();
        let st = space_time_orders(&coarse).unwrap();
        assert_eq!(st.asymptotic.in_range, Some(false), "{st:?}");
        // Four grids: an exact fit, no interval.
        let four = [grids[0], grids[2], grids[12], grids[14]];
        let st = space_time_orders(&four).unwrap();
        assert!(st.space.ci95.is_none() && st.space.reason.is_some());
    }
}
