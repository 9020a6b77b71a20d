//! The 2D scheme's von Neumann analysis on the lattice: the stability limit and
//! the phase speed by direction that a method's interior stencil gives the
//! staggered leap-frog, read from the weights a run builds (the same
//! [`Weights::build`] on an undisturbed lattice), so it holds for every method
//! and h/dx rather than for one worked case.
//!
//! On a lattice every interior row applies the same weights, so a Fourier mode
//! `f = exp(i k . r)` is an eigenvector of each operator, with the symbol
//! `G(k) = sum_j w_j exp(i k . (r_j - r_i))`. The leap-frog `p^{n+1} = p^n - dt K
//! D v`, `v^{n+3/2} = v^{n+1/2} - dt / rho0 G p` then advances the mode by the
//! frequency `w` with `sin^2(w dt / 2) = (c0 dt)^2 lambda(k) / 4`, where
//! `lambda = -(D_x G_x + D_y G_y)` (for CSPM, `D = G = i g` with g real, and
//! lambda is `|g|^2`). It is stable while that stays at most 1 over every k:
//! `CFL <= 2 / (dx sqrt(max lambda))`.
//!
//! Why it matters: CSPM at h/dx 1.0 has a spatial phase error that is nearly the
//! same in every direction, `-(k dx)^2 / 6`, and the leap-frog's time error,
//! `+(CFL k dx)^2 / 24`, cancels most of it just below the limit (about 1.917),
//! as in 1D at CFL 2, where the cancellation is exact.

use crate::kernel::CubicSpline;
use crate::scene::Method;

use super::operators::{CellList, Cloud, Derivative, Weights};

/// One operator's interior weights in units of dx: `(offset x, offset y, w_x, w_y)`.
type Terms = Vec<(f64, f64, f64, f64)>;

/// The interior stencils of a method on the lattice, spacing 1.
#[derive(Debug, Clone)]
pub struct LatticeSymbol {
    grad: Terms,
    div: Terms,
}

impl LatticeSymbol {
    /// The gradient's and the divergence's interior weights of `method` at
    /// `h_ratio`, from the row at the centre of a lattice wide enough that its
    /// support is whole.
    pub fn of(method: Method, h_ratio: f64) -> Self {
        let kernel = CubicSpline::plane(h_ratio);
        let reach = kernel.support().ceil() as isize + 1;
        let mut cloud = Cloud::default();
        for j in -reach..=reach {
            for i in -reach..=reach {
                cloud.pos[0].push(i as f64);
                cloud.pos[1].push(j as f64);
                cloud.vol.push(1.0);
            }
        }
        let side = 2 * reach as usize + 1;
        let centre = side * side / 2;
        let cells = CellList::new(&cloud, kernel.support());
        let terms = |op| {
            let w = Weights::build(op, &kernel, &cloud, &cells, &[centre]);
            let st = w.uniform().expect("one row");
            st.offsets
                .iter()
                .zip(st.wx.iter().zip(&st.wy))
                .map(|(&o, (&wx, &wy))| {
                    let j = (centre as isize + o) as usize;
                    (cloud.pos[0][j], cloud.pos[1][j], wx, wy)
                })
                .collect::<Terms>()
        };
        let (g, d) = Derivative::of(method);
        Self {
            grad: terms(g),
            div: terms(d.unwrap_or(g)),
        }
    }

    /// `lambda(k) = -(D_x G_x + D_y G_y)` at the wavevector (kx, ky) in units of
    /// 1/dx: the square of the semi-discrete frequency over c0, times dx^2.
    pub fn lambda(&self, kx: f64, ky: f64) -> f64 {
        let symbol = |terms: &Terms| {
            terms.iter().fold([0.0; 4], |s, &(x, y, wx, wy)| {
                let (sin, cos) = (kx * x + ky * y).sin_cos();
                [
                    s[0] + wx * cos,
                    s[1] + wx * sin,
                    s[2] + wy * cos,
                    s[3] + wy * sin,
                ]
            })
        };
        let (g, d) = (symbol(&self.grad), symbol(&self.div));
        // -Re(D_x G_x + D_y G_y), each a complex product (re, im).
        -((d[0] * g[0] - d[1] * g[1]) + (d[2] * g[2] - d[3] * g[3]))
    }

    /// The largest Courant number (`c0 dt / dx`) at which no mode grows: `2 /
    /// sqrt(max lambda)`, the maximum over the quarter of the Brillouin zone
    /// that the stencils' symmetry leaves (a grid, then refined about its best
    /// point).
    pub fn stability_limit(&self) -> f64 {
        use std::f64::consts::PI;
        let n = 64;
        let step = PI / n as f64;
        let mut best = (0.0, 0.0, f64::NEG_INFINITY);
        for a in 0..=n {
            for b in 0..=n {
                let (kx, ky) = (a as f64 * step, b as f64 * step);
                let l = self.lambda(kx, ky);
                if l > best.2 {
                    best = (kx, ky, l);
                }
            }
        }
        // Shrinking pattern search: the maximum is smooth, and a grid point is
        // within one step of it.
        let mut h = step;
        while h > 1e-10 {
            let (kx, ky, l) = best;
            let next = [(h, 0.0), (-h, 0.0), (0.0, h), (0.0, -h)]
                .into_iter()
                .map(|(dx, dy)| ((kx + dx).clamp(0.0, PI), (ky + dy).clamp(0.0, PI)))
                .map(|(x, y)| (x, y, self.lambda(x, y)))
                .fold(best, |m, c| if c.2 > m.2 { c } else { m });
            if next.2 > l {
                best = next;
            } else {
                h *= 0.5;
            }
        }
        2.0 / best.2.sqrt()
    }

    /// The numerical phase speed over c0 of a plane wave of `points_per_wavelength`
    /// spacings travelling at `angle` (radians from the x axis) at Courant number
    /// `cfl`; `None` where the mode grows.
    pub fn phase_speed(&self, cfl: f64, points_per_wavelength: f64, angle: f64) -> Option<f64> {
        let k = 2.0 * std::f64::consts::PI / points_per_wavelength;
        let s = 0.5
            * cfl
            * self
                .lambda(k * angle.cos(), k * angle.sin())
                .max(0.0)
                .sqrt();
        (s <= 1.0).then(|| 2.0 * s.asin() / (cfl * k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_semi_discrete_speed_tends_to_c0_at_second_order_in_every_direction() {
        for h in [1.0, 1.2, 1.45] {
            let s = LatticeSymbol::of(Method::Cspm, h);
            for angle in [0.0, 0.3, std::f64::consts::FRAC_PI_4] {
                // At a tiny CFL the leap-frog adds nothing: the spatial error alone.
                let err = |ppw: f64| 1.0 - s.phase_speed(1e-6, ppw, angle).unwrap();
                let (e1, e2) = (err(40.0), err(80.0));
                let order = (e1 / e2).log2();
                assert!(
                    e1 > 0.0 && (1.95..2.05).contains(&order),
                    "{h} {angle}: {e1} {e2}"
                );
            }
        }
        // SPH's lattice sums miss the first moment (1.3 % at h/dx 1.45, as the
        // runs in tests/plane.rs find): its speed tends to a constant off c0.
        let s = LatticeSymbol::of(Method::Sph, 1.45);
        let (a, b) = (
            s.phase_speed(1e-6, 200.0, 0.3).unwrap(),
            s.phase_speed(1e-6, 400.0, 0.3).unwrap(),
        );
        assert!((a - b).abs() < 1e-3 && (b - 1.0).abs() > 5e-3, "{a} {b}");
    }

    #[test]
    fn along_an_axis_at_h_dx_one_it_is_the_central_difference() {
        // At h = dx the cubic spline reaches the four nearest neighbours and the
        // four diagonal ones; along x (ky = 0) the diagonal pairs sum to the
        // nearest pair's difference, so the x symbol is sin(k) / 1 exactly.
        let s = LatticeSymbol::of(Method::Cspm, 1.0);
        for k in [0.1, 0.7, 1.5, 3.0] {
            let l = s.lambda(k, 0.0);
            assert!((l - k.sin().powi(2)).abs() < 1e-12, "{k}: {l}");
        }
    }

    #[test]
    fn near_the_limit_the_leapfrog_cancels_most_of_cspms_phase_error() {
        let s = LatticeSymbol::of(Method::Cspm, 1.0);
        let limit = s.stability_limit();
        assert!(limit > 1.8 && limit < 2.0, "{limit}");
        for angle in [0.0, 0.4, std::f64::consts::FRAC_PI_4] {
            let lag = |cfl: f64| 1.0 - s.phase_speed(cfl, 20.0, angle).unwrap();
            let (low, near) = (lag(0.3), lag(0.99 * limit));
            assert!(near > 0.0 && near < 0.15 * low, "{angle}: {low} -> {near}");
        }
    }
}
