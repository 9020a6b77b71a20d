//! The cubic spline smoothing kernel (paper eq. 3) in one dimension, in the
//! plane ([`CubicSpline::plane`], normalised with 10 / (7 pi h^2)) and in space
//! ([`CubicSpline::space`], 1 / (pi h^3)); [`CubicSpline::of_dims`] picks by D.
//! The paper's 3D constant `3 / (2 pi h^3)` belongs to the bracket `2/3 - q^2 +
//! q^3/2`, which is ours times 2/3: the same kernel (tests integrate ours).
//!
//! **Normalisation.** The paper prints `alpha_D = 1/h` for 1D. The integral of the
//! bracket over the real line is `2 * (int_0^1 (1 - 3/2 q^2 + 3/4 q^3) dq +
//! int_1^2 (2-q)^3/4 dq) h = 2 * (11/16 + 1/16) h = 3h/2`, so the constant that makes
//! the kernel integrate to one is `alpha = 2/(3h)`. We use `2/(3h)`: CSPM's ratios
//! (eq. 28-29) cancel any constant, but plain SPH (eq. 17, 19) does not, and with
//! `1/h` it would propagate sound 1.5 times too fast. `tests` checks the integral.
//!
//! **Gradient convention.** `grad_i W_ij = dW(x_i - x_j)/dx_i`, i.e.
//! `dW/dr(|x_i - x_j|) * sign(x_i - x_j)`. Every operator in `operators` is written
//! under this one convention.

/// The 1D cubic spline kernel of Monaghan and Lattanzio with smoothing length `h`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicSpline {
    /// Smoothing length h, m.
    h: f64,
    /// Normalisation constant 2/(3h), 1/m.
    alpha: f64,
}

impl CubicSpline {
    /// A kernel with smoothing length `h` (m, positive and finite).
    pub fn new(h: f64) -> Self {
        debug_assert!(h > 0.0 && h.is_finite());
        Self {
            h,
            alpha: 2.0 / (3.0 * h),
        }
    }

    /// The 2D kernel with smoothing length `h`: the same bracket, normalised with
    /// `10 / (7 pi h^2)` so that it integrates to one over the plane (tested).
    pub fn plane(h: f64) -> Self {
        debug_assert!(h > 0.0 && h.is_finite());
        Self {
            h,
            alpha: 10.0 / (7.0 * std::f64::consts::PI * h * h),
        }
    }

    /// The 3D kernel with smoothing length `h`: the same bracket, normalised with
    /// `1 / (pi h^3)` so that it integrates to one over space (tested).
    pub fn space(h: f64) -> Self {
        debug_assert!(h > 0.0 && h.is_finite());
        Self {
            h,
            alpha: 1.0 / (std::f64::consts::PI * h * h * h),
        }
    }

    /// The kernel normalised for `D` dimensions (1, 2 or 3).
    pub fn of_dims<const D: usize>(h: f64) -> Self {
        match D {
            1 => Self::new(h),
            2 => Self::plane(h),
            3 => Self::space(h),
            _ => panic!("the cubic spline is normalised for 1, 2 and 3 dimensions"),
        }
    }

    /// grad_i W_ij in `D` dimensions for `x_i - x_j`: [`CubicSpline::grad2`]'s
    /// arithmetic in the plane (the distance by `hypot`), the Euclidean norm
    /// otherwise.
    pub fn grad_d<const D: usize>(&self, xij: [f64; D]) -> [f64; D] {
        let r = distance(xij);
        if r == 0.0 {
            return [0.0; D];
        }
        let d = self.dw_dr(r) / r;
        xij.map(|x| d * x)
    }

    /// grad_i W_ij in the plane for `(x_i - x_j, y_i - y_j)`, 1/m^3 (a 2D kernel).
    pub fn grad2(&self, xij: f64, yij: f64) -> (f64, f64) {
        let r = xij.hypot(yij);
        if r == 0.0 {
            return (0.0, 0.0);
        }
        let d = self.dw_dr(r) / r;
        (d * xij, d * yij)
    }

    /// Smoothing length h, m.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Support radius 2h, m: W and its gradient vanish at and beyond it.
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r, h) for a distance r >= 0 (eq. 3), 1/m.
    pub fn w(&self, r: f64) -> f64 {
        let q = r.abs() / self.h;
        self.alpha
            * if q < 1.0 {
                1.0 - 1.5 * q * q + 0.75 * q * q * q
            } else if q < 2.0 {
                let s = 2.0 - q;
                0.25 * s * s * s
            } else {
                0.0
            }
    }

    /// dW/dr for a distance r >= 0, 1/m^2 (non-positive).
    pub fn dw_dr(&self, r: f64) -> f64 {
        let q = r.abs() / self.h;
        self.alpha / self.h
            * if q < 1.0 {
                -3.0 * q + 2.25 * q * q
            } else if q < 2.0 {
                let s = 2.0 - q;
                -0.75 * s * s
            } else {
                0.0
            }
    }

    /// grad_i W_ij = dW(x_i - x_j)/dx_i for `xij = x_i - x_j`, 1/m^2.
    pub fn grad(&self, xij: f64) -> f64 {
        self.dw_dr(xij.abs()) * xij.signum()
    }
}

/// The length of `v`: `hypot` in the plane (the 2D operators' distance, kept to
/// the bit), the square root of the sum of squares otherwise.
pub fn distance<const D: usize>(v: [f64; D]) -> f64 {
    match D {
        1 => v[0].abs(),
        2 => v[0].hypot(v[1]),
        _ => v.iter().map(|x| x * x).sum::<f64>().sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Composite Simpson over [a, b] with n (even) intervals.
    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    #[test]
    fn integrates_to_one_in_1d() {
        for h in [0.01, 0.058, 1.0, 7.5] {
            let k = CubicSpline::new(h);
            // The kernel is piecewise polynomial with breaks at 0, h, 2h: integrate
            // each piece separately so Simpson is exact.
            let total =
                2.0 * (simpson(|r| k.w(r), 0.0, h, 64) + simpson(|r| k.w(r), h, 2.0 * h, 64));
            assert!((total - 1.0).abs() < 1e-12, "h={h}: integral {total}");
        }
    }

    #[test]
    fn integrates_to_one_in_the_plane() {
        for h in [0.05, 0.29, 2.0] {
            let k = CubicSpline::plane(h);
            // Over the plane: 2 pi int r W(r) dr, each piece separately.
            let f = |r: f64| 2.0 * std::f64::consts::PI * r * k.w(r);
            // r W(r) is a quartic in each piece: Simpson's error, O(n^-4), is
            // below 1e-13 at 4096 intervals.
            let total = simpson(f, 0.0, h, 4096) + simpson(f, h, 2.0 * h, 4096);
            assert!((total - 1.0).abs() < 1e-12, "h={h}: integral {total}");
        }
        // The gradient points from j to i with dW/dr's magnitude.
        let k = CubicSpline::plane(0.3);
        let (gx, gy) = k.grad2(0.12, -0.16);
        let r: f64 = 0.2;
        assert!((gx - k.dw_dr(r) * 0.6).abs() < 1e-12 && (gy + k.dw_dr(r) * 0.8).abs() < 1e-12);
        assert_eq!(k.grad2(0.0, 0.0), (0.0, 0.0));
    }

    #[test]
    fn integrates_to_one_in_space() {
        for h in [0.05, 0.29, 2.0] {
            let k = CubicSpline::space(h);
            // Over space: 4 pi int r^2 W(r) dr, a quintic in each piece.
            let f = |r: f64| 4.0 * std::f64::consts::PI * r * r * k.w(r);
            let total = simpson(f, 0.0, h, 4096) + simpson(f, h, 2.0 * h, 4096);
            assert!((total - 1.0).abs() < 1e-12, "h={h}: integral {total}");
        }
        // The paper's 3 / (2 pi h^3) with its bracket 2/3 - q^2 + q^3/2 is ours.
        let (h, q) = (0.7, 0.4);
        let papers =
            3.0 / (2.0 * std::f64::consts::PI * h * h * h) * (2.0 / 3.0 - q * q + q * q * q / 2.0);
        assert!((CubicSpline::space(h).w(q * h) - papers).abs() < 1e-12 * papers);
        // In the plane the generic gradient is grad2's, bit for bit.
        let k = CubicSpline::plane(0.3);
        let g = k.grad_d([0.12, -0.16]);
        assert_eq!((g[0], g[1]), k.grad2(0.12, -0.16));
        let g3 = CubicSpline::space(0.3).grad_d([0.12, -0.16, 0.0]);
        let r = 0.2;
        assert!((g3[0] - CubicSpline::space(0.3).dw_dr(r) * 0.6).abs() < 1e-12);
        assert_eq!(g3[2], 0.0);
    }

    #[test]
    fn paper_normalisation_would_integrate_to_three_halves() {
        // The paper's 1/h differs from ours by a factor 3/2: check the arithmetic
        // behind the doc comment rather than trusting it.
        let h = 0.3;
        let k = CubicSpline::new(h);
        let ours = 2.0 * (simpson(|r| k.w(r), 0.0, h, 64) + simpson(|r| k.w(r), h, 2.0 * h, 64));
        let papers = ours * (1.0 / h) / (2.0 / (3.0 * h));
        assert!((papers - 1.5).abs() < 1e-12);
    }

    #[test]
    fn symmetric_compact_and_continuous() {
        let k = CubicSpline::new(0.5);
        for i in 0..200 {
            let r = i as f64 * 0.0071;
            assert_eq!(k.w(r), k.w(-r));
            assert_eq!(k.grad(r), -k.grad(-r));
        }
        assert_eq!(k.w(1.0), 0.0);
        assert_eq!(k.dw_dr(1.0), 0.0);
        assert_eq!(k.w(1.3), 0.0);
        // Continuity of W and dW/dr at q = 1.
        let e = 1e-9;
        assert!((k.w(0.5 - e) - k.w(0.5 + e)).abs() < 1e-7);
        assert!((k.dw_dr(0.5 - e) - k.dw_dr(0.5 + e)).abs() < 1e-6);
        assert_eq!(k.grad(0.0), 0.0);
    }

    #[test]
    fn derivative_matches_finite_differences() {
        let k = CubicSpline::new(0.058);
        let e = 1e-7;
        for i in 1..120 {
            let r = i as f64 * 0.001;
            if (r / 0.058 - 1.0).abs() < 1e-3 || (r / 0.058 - 2.0).abs() < 1e-3 {
                continue;
            }
            let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
            let scale = k.dw_dr(0.058).abs();
            assert!(
                (fd - k.dw_dr(r)).abs() < 1e-6 * scale,
                "r={r}: fd {fd} vs {}",
                k.dw_dr(r)
            );
            // grad_i W_ij is the derivative with respect to x_i of W(x_i - x_j).
            let xj = 0.3;
            let xi = xj + r;
            let fd_i = (k.w(xi + e - xj) - k.w(xi - e - xj)) / (2.0 * e);
            assert!((fd_i - k.grad(xi - xj)).abs() < 1e-6 * scale);
        }
    }
}
