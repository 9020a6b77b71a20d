//! Dispersion and dissipation of a scheme (issue 18 item 5): the numerical phase
//! speed and amplitude of a sine wave against points per wavelength, predicted
//! from the discrete operator (von Neumann, [`von_neumann`]) and measured from a
//! run's field ([`measure`]), so the two can be put side by side.
//!
//! On a lattice every interior row of every operator here is the same
//! antisymmetric stencil `(G f)_i = sum_k c_k (f_{i+k} - f_{i-k})`, whose symbol
//! is `i kt` with `kt dx = 2 sum_k c_k dx sin(k kappa dx)` (kappa the wavenumber).
//! The staggered leap-frog then advances the mode kappa by the frequency `w` with
//! `sin(w dt / 2) = c0 dt kt / 2` exactly, with no loss of amplitude while
//! `c0 dt kt / 2 <= 1` (and growth beyond it), so
//! `c_num / c0 = 2 asin(C kt dx / 2) / (C kappa dx)` at Courant number C.

use crate::kernel::CubicSpline;
use crate::operators::{half_bandwidth, odd_weights, Operator};
use crate::scene::Method;

/// The staggered leap-frog's numerical phase speed over c0 for a sine of
/// `points_per_wavelength` particle spacings on a lattice, with `method`'s
/// interior stencil at `h_ratio` and Courant number `cfl`; `None` where the mode
/// is unstable (it grows instead).
pub fn von_neumann(
    method: Method,
    h_ratio: f64,
    cfl: f64,
    points_per_wavelength: f64,
) -> Option<f64> {
    let op = match method {
        // The adjoint is CSPM on a lattice; SPH's gradient and divergence share one
        // lattice row, and sph-printed is that row at first order in amplitude.
        Method::Cspm | Method::CspmFull | Method::CspmAdjoint | Method::CspmStable => {
            Operator::Cspm
        }
        Method::Sph | Method::SphPrinted => Operator::SphGradient,
    };
    // In units of dx.
    let kernel = CubicSpline::new(h_ratio);
    let half = half_bandwidth(kernel.support(), 1.0);
    let offsets: Vec<f64> = (1..=half).map(|k| k as f64).collect();
    let mut c = vec![0.0; half];
    odd_weights(op, &kernel, &offsets, 1.0, &mut c);
    let kappa = 2.0 * std::f64::consts::PI / points_per_wavelength;
    let kt: f64 = c
        .iter()
        .zip(&offsets)
        .map(|(c, k)| 2.0 * c * (k * kappa).sin())
        .sum();
    let s = 0.5 * cfl * kt;
    (s.abs() <= 1.0).then(|| 2.0 * s.asin() / (cfl * kappa))
}

/// The largest Courant number at which the staggered leap-frog with `method`'s
/// interior lattice stencil at `h_ratio` grows no mode: `2 / max kt dx` over the
/// wavenumbers the lattice carries (a grid over (0, pi], then refined about its
/// best point).
pub fn stability_limit(method: Method, h_ratio: f64) -> f64 {
    // kt dx at kappa dx = theta: von_neumann's symbol at a tiny CFL, where its
    // ratio is kt / kappa.
    let kt = |theta: f64| {
        let ppw = 2.0 * std::f64::consts::PI / theta;
        von_neumann(method, h_ratio, 1e-9, ppw).map_or(0.0, |r| r * theta)
    };
    let n = 512;
    let step = std::f64::consts::PI / n as f64;
    let (mut at, mut best) = (step, kt(step));
    for i in 2..=n {
        let v = kt(i as f64 * step);
        if v > best {
            (at, best) = (i as f64 * step, v);
        }
    }
    let mut h = step;
    while h > 1e-12 {
        let next = [at - h, at + h]
            .into_iter()
            .map(|x| x.clamp(1e-9, std::f64::consts::PI))
            .map(|x| (x, kt(x)))
            .fold((at, best), |m, c| if c.1 > m.1 { c } else { m });
        if next.1 > best {
            (at, best) = next;
        } else {
            h *= 0.5;
        }
    }
    2.0 / best
}

/// A sine's phase speed and amplitude as a run carried it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measured {
    /// Numerical phase speed over c0.
    pub c_ratio: f64,
    /// Amplitude over the exact one (1: no dissipation).
    pub amplitude: f64,
    /// Whole turns of phase added to the principal value (from the hint).
    pub turns: i64,
    /// The hint: the von Neumann prediction, where there is one.
    pub predicted: Option<f64>,
}

/// Measures the phase speed and amplitude of the wavenumber `2 pi / wavelength`
/// in a field `p` at the particles `x` at time `t` (after a travel at `c0`),
/// against the exact field there: the ratio of their discrete Fourier components
/// at that wavenumber, `Z = sum_i p_i exp(-i kappa x_i)`. For a packet away from
/// the ends a linear scheme moves each Fourier component on its own, so the phase
/// of `Z / Z_exact` is `-kappa (c_num - c0) t`, known modulo 2 pi: with a
/// `hint` of the ratio (the von Neumann prediction), the branch nearest it is
/// taken (a coarse packet that has travelled far slips whole turns: at 20 points
/// per wavelength CSPM's 3.4 % lag is a turn in 30 wavelengths), else the
/// principal one (valid while the phase is under pi). `turns` says how many
/// whole turns were added.
pub fn measure(
    x: &[f64],
    p: &[f64],
    exact: &[f64],
    wavelength: f64,
    c0: f64,
    t: f64,
    hint: Option<f64>,
) -> Measured {
    let kappa = 2.0 * std::f64::consts::PI / wavelength;
    let component = |f: &[f64]| {
        x.iter().zip(f).fold((0.0, 0.0), |(re, im), (&x, &f)| {
            let (s, c) = (kappa * x).sin_cos();
            (re + f * c, im - f * s)
        })
    };
    let (a, b) = (component(p), component(exact));
    // Z / Z_exact = a / b.
    let den = b.0 * b.0 + b.1 * b.1;
    let ratio = ((a.0 * b.0 + a.1 * b.1) / den, (a.1 * b.0 - a.0 * b.1) / den);
    let principal = ratio.1.atan2(ratio.0);
    let tau = 2.0 * std::f64::consts::PI;
    let turns = hint.map_or(0.0, |c| {
        ((-kappa * (c - 1.0) * c0 * t - principal) / tau).round()
    });
    let phase = principal + tau * turns;
    Measured {
        c_ratio: 1.0 - phase / (kappa * c0 * t),
        amplitude: (ratio.0 * ratio.0 + ratio.1 * ratio.1).sqrt(),
        turns: turns as i64,
        predicted: hint,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_prediction_tends_to_c0_at_second_order_and_has_the_stability_limit() {
        let err = |ppw: f64| 1.0 - von_neumann(Method::Cspm, 1.45, 0.1, ppw).unwrap();
        let (e1, e2) = (err(40.0), err(80.0));
        assert!(e1 > 0.0, "CSPM lags: {e1}");
        let order = (e1 / e2).log2();
        assert!((1.95..2.05).contains(&order), "order {order}");
        // The staggered limit of README's stability table (h/dx 1.45: 2.796 stable,
        // 2.800 not) is where the fastest mode's s reaches 1.
        let worst = |cfl: f64| {
            (2..=400)
                .map(|i| 2.0 + i as f64 * 0.02)
                .all(|ppw| von_neumann(Method::Cspm, 1.45, cfl, ppw).is_some())
        };
        assert!(worst(2.79) && !worst(2.81));
        // The same limit, found directly: README's table brackets it by runs.
        let limit = stability_limit(Method::Cspm, 1.45);
        assert!(limit > 2.796 && limit < 2.800, "{limit}");
        // At h = dx the stencil is the central difference over 2 dx: sin(theta).
        assert!((stability_limit(Method::Cspm, 1.0) - 2.0).abs() < 1e-9);
    }
}
