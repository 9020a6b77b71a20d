//! Perfectly matched layers (`boundary.<side>.kind = "pml"`): what a layer is
//! whatever the dimension: its damping profile and the factors a step damps by
//! (its fields, their defaults and validation are the scene's,
//! `crate::scene::layer`). The run that lays the layer's particles out and
//! steps them is the dimension's (`plane::run::layers` in 2D, `line::layers` in
//! 1D, where p needs no split).
//!
//! The layer is Berenger's split field for the first-order system: beyond a side
//! normal to x, `dp_x/dt + sigma_x p_x = -K dv_x/dx`, `dp_y/dt + sigma_y p_y =
//! -K dv_y/dy` with `p = p_x + p_y`, and `dv_x/dt + sigma_x v_x = -(1/rho0)
//! dp/dx` (likewise in y). In the continuum a plane wave enters it without
//! reflection at every angle and frequency, and decays as `exp(-(cos theta / c0)
//! int sigma dd)` on its way in; the rigid wall closing the layer sends back what
//! is left, `R0 = exp(-2 (cos theta / c0) int_0^L sigma dd)` at normal incidence.
//! With `sigma(d) = sigma_max (d / L)^m` that integral is `sigma_max L / (m + 1)`,
//! so the design `R0` fixes `sigma_max = (m + 1) c0 ln(1 / R0) / (2 L)`. On the
//! particles the layer reflects also from the grading (the discrete profile is not
//! matched exactly): a smooth profile over more rows is what keeps that small.

pub use crate::scene::layer::Layer;

impl Layer {
    /// The damping at row `j` of the layer (1 next to the side, `thickness` the
    /// wall closing it), 1/s: `sigma_max (d / L)^m` at the row's depth
    /// `d = j dx`, `L = thickness dx`.
    pub fn sigma(&self, j: usize, c0: f64, dx: f64) -> f64 {
        self.sigma_at(j as f64, c0, dx)
    }

    /// `int_0^depth sigma dd`, m/s, for a depth in m (past the layer's
    /// thickness, the whole layer's): a plane wave at cosine `c` to the layer's
    /// normal has decayed by `exp(-c int / c0)` at that depth (the continuum's
    /// layer).
    pub fn integral(&self, depth: f64, c0: f64, dx: f64) -> f64 {
        let length = self.thickness as f64 * dx;
        let frac = (depth / length).clamp(0.0, 1.0);
        c0 * (1.0 / self.reflection).ln() / 2.0 * frac.powf(self.order + 1.0)
    }

    /// `sigma` at a depth of `rows` rows (not necessarily whole).
    fn sigma_at(&self, rows: f64, c0: f64, dx: f64) -> f64 {
        let length = self.thickness as f64 * dx;
        let sigma_max = (self.order + 1.0) * c0 * (1.0 / self.reflection).ln() / (2.0 * length);
        sigma_max * (rows / self.thickness as f64).powf(self.order)
    }
}

/// The factors one step of `dt` damps by at `sigma` (1/s): `u <- a u + b (the undamped
/// step's change)` with `a = exp(-sigma dt)` and `b = (1 - a) / (sigma dt)`, the
/// exact solution of `du/dt + sigma u = r` for a constant r over the step. Unlike
/// the semi-implicit `(1 - sigma dt / 2) / (1 + sigma dt / 2)`, `a` stays in (0,
/// 1] at any sigma dt (near the stability limit sigma_max dt passes 2).
pub fn factors(sigma: f64, dt: f64) -> (f64, f64) {
    let s = sigma * dt;
    if s == 0.0 {
        return (1.0, 1.0);
    }
    let a = (-s).exp();
    // (1 - e^-s) / s without the cancellation of 1 - a at small s.
    (a, -(-s).exp_m1() / s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The profile integrates to what the design reflection asks:
    /// `2 int_0^L sigma dd / c0 = ln(1 / R0)`, by the midpoint rule on a fine
    /// layer; and the factors solve `du/dt + sigma u = r` exactly.
    #[test]
    fn the_profile_gives_the_design_reflection_and_the_factors_are_exact() {
        let layer = Layer {
            thickness: 4000,
            order: 3.0,
            reflection: 1e-6,
        };
        let (c0, dx) = (340.0, 1e-3);
        let integral: f64 = (0..4000)
            .map(|j| layer.sigma_at(j as f64 + 0.5, c0, dx) * dx)
            .sum::<f64>();
        let r = (-2.0 * integral / c0).exp();
        assert!((r / 1e-6 - 1.0).abs() < 1e-3, "R = {r:e}");
        let (sigma, dt, u0, rate) = (700.0f64, 1e-3, 0.3, 2.0);
        let (a, b) = factors(sigma, dt);
        let exact = rate / sigma + (u0 - rate / sigma) * (-sigma * dt).exp();
        assert!((a * u0 + b * rate * dt - exact).abs() < 1e-14);
        assert_eq!(factors(0.0, dt), (1.0, 1.0));
    }
}
