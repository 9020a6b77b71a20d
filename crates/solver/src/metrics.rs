//! Error metrics (eq. 40-41) and convergence rates (eq. 42 and a least-squares fit).

use serde::{Deserialize, Serialize};

/// eq. 40: relative RMS error `sqrt(mean (p - p_exact)^2) / sqrt(mean p_exact^2)`.
/// Zero when both are zero; infinite when only the exact solution is zero.
pub fn l_error(p: &[f64], exact: &[f64]) -> f64 {
    assert_eq!(p.len(), exact.len());
    let (mut num, mut den) = (0.0, 0.0);
    for (a, e) in p.iter().zip(exact) {
        num += (a - e) * (a - e);
        den += e * e;
    }
    if num == 0.0 {
        0.0
    } else {
        (num / den).sqrt()
    }
}

/// eq. 41: largest absolute error `max |p - p_exact|`, in the unit of p.
pub fn m_error(p: &[f64], exact: &[f64]) -> f64 {
    assert_eq!(p.len(), exact.len());
    p.iter()
        .zip(exact)
        .map(|(a, e)| (a - e).abs())
        .fold(0.0, f64::max)
}

/// The signed shift of the computed field against the exact one, m: the distance
/// s by which the exact field, translated, best explains the error to first order,
/// `p - p_exact ~ -s dp_exact/dx`, so `s = -sum (p - p_exact) g / sum g^2` with
/// `g = dp_exact/dx`. For a travelling pulse it is how far the computed pulse runs
/// ahead (positive) or lags (negative); for any field it is a linear functional
/// of the error, so its leading terms keep their signs (time and space
/// dispersion of the leap-frog show as terms of opposite sign, where a norm adds
/// them). NaN when the exact field has no slope.
pub fn shift(p: &[f64], exact: &[f64], slope: &[f64]) -> f64 {
    assert!(p.len() == exact.len() && p.len() == slope.len());
    let (mut num, mut den) = (0.0, 0.0);
    for ((a, e), g) in p.iter().zip(exact).zip(slope) {
        num += (a - e) * g;
        den += g * g;
    }
    if den > 0.0 {
        -num / den
    } else {
        f64::NAN
    }
}

/// Convergence rate of an error against particle count, by two estimates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Rate {
    /// eq. 42: `|ln E(NP_max) - ln E(NP_min)| / |ln NP_max - ln NP_min|`, from the
    /// finest and the coarsest point.
    pub endpoints: f64,
    /// Least-squares slope of ln E against ln NP over all points, negated (positive
    /// when the error falls as particles are added).
    pub fit: f64,
}

/// Rates from `(particles, error)` points; `None` with fewer than two distinct
/// particle counts or any error that is not positive and finite.
pub fn convergence_rate(points: &[(f64, f64)]) -> Option<Rate> {
    if points
        .iter()
        .any(|&(n, e)| !(n > 0.0 && n.is_finite() && e > 0.0 && e.is_finite()))
    {
        return None;
    }
    let lo = points.iter().copied().min_by(|a, b| a.0.total_cmp(&b.0))?;
    let hi = points.iter().copied().max_by(|a, b| a.0.total_cmp(&b.0))?;
    if lo.0 == hi.0 {
        return None;
    }
    let endpoints = ((hi.1.ln() - lo.1.ln()) / (hi.0.ln() - lo.0.ln())).abs();
    let m = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), &(n, e)| (a + n.ln(), b + e.ln()));
    let (mx, my) = (sx / m, sy / m);
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &(n, e) in points {
        let (dx, dy) = (n.ln() - mx, e.ln() - my);
        sxy += dx * dy;
        sxx += dx * dx;
    }
    Some(Rate {
        endpoints,
        fit: -sxy / sxx,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_of_known_fields() {
        let exact = [1.0, -2.0, 2.0, 0.0];
        let p = [1.5, -2.0, 1.0, 0.0];
        // RMS of (0.5, 0, -1, 0) over RMS of exact: sqrt(1.25/4) / sqrt(9/4).
        assert!((l_error(&p, &exact) - (1.25f64 / 9.0).sqrt()).abs() < 1e-15);
        assert_eq!(m_error(&p, &exact), 1.0);
        assert_eq!(l_error(&exact, &exact), 0.0);
        assert_eq!(m_error(&exact, &exact), 0.0);
    }

    #[test]
    fn rate_of_an_exact_power_law() {
        let pts: Vec<(f64, f64)> = [1000.0, 2000.0, 5000.0, 10000.0]
            .iter()
            .map(|&n: &f64| (n, 3.0 * n.powf(-2.0)))
            .collect();
        let r = convergence_rate(&pts).unwrap();
        assert!((r.endpoints - 2.0).abs() < 1e-12);
        assert!((r.fit - 2.0).abs() < 1e-12);
    }

    #[test]
    fn fit_uses_every_point_while_eq42_uses_the_ends() {
        // Unevenly spaced counts: with three evenly spaced in log n the least-squares
        // slope equals the end points' whatever the middle does, so `fit =
        // endpoints` would pass. Here, in log10 units, x = (2, log10 200, 4) and
        // y = (-2, -3, -6): eq. 42 is 4 / 2 = 2, while the fit is
        // -sum dx dy / sum dx^2 = 1.92026847639727 (dx, dy about the means 2.7670,
        // -3.6667), moved by the middle point lying off the end points' line.
        let pts = [(100.0, 1e-2), (200.0, 1e-3), (10000.0, 1e-6)];
        let r = convergence_rate(&pts).unwrap();
        assert!((r.endpoints - 2.0).abs() < 1e-12, "{r:?}");
        assert!((r.fit - 1.920_268_476_397_27).abs() < 1e-12, "{r:?}");
        // The middle point moves the fit, not eq. 42.
        let pts = [(100.0, 1e-2), (200.0, 1e-2), (10000.0, 1e-6)];
        let r = convergence_rate(&pts).unwrap();
        assert!((r.endpoints - 2.0).abs() < 1e-12);
        assert!(r.fit > 2.0 + 0.1, "{r:?}");
    }

    #[test]
    fn degenerate_inputs_give_no_rate() {
        assert!(convergence_rate(&[]).is_none());
        assert!(convergence_rate(&[(10.0, 1.0)]).is_none());
        assert!(convergence_rate(&[(10.0, 1.0), (10.0, 0.5)]).is_none());
        assert!(convergence_rate(&[(10.0, 0.0), (20.0, 0.5)]).is_none());
        assert!(convergence_rate(&[(10.0, f64::NAN), (20.0, 0.5)]).is_none());
    }
}
