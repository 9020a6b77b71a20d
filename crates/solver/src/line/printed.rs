//! `sph-printed`: SPH as Zhang, Li & Zhang (2017) print it, beside our linearised
//! `sph`, so the two can be compared run for run.
//!
//! With `G_ij = grad_i W_ij` (the convention of `operators`), fixed masses
//! `m_j = (rho0 + drho_j(0)) V_j` (virtual particles included), densities
//! `rho_j = rho0 + drho_j` and `p = c0^2 drho`:
//!
//! - eq. 17, sign corrected as in `sph`: `Drho_i/Dt = +sum_j m_j (v_i - v_j) G_ij`;
//! - eq. 19 kept whole: `Dv_i/Dt = -sum_j m_j (p_i + p_j) / (rho_i rho_j) G_ij`.
//!
//! The weights `m_j / (rho_i rho_j)` change with the state, so no operator of them
//! can be stored. Both sums are instead written with one fixed operator, the plain
//! kernel-gradient sum `(G f)_i = sum_j G_ij f_j` (`Operator::KernelSum`), and
//! pointwise products:
//!
//! - `Drho_i/Dt = v_i (G m)_i - (G (m v))_i`;
//! - `Dv_i/Dt = -(1/rho_i) [p_i (G q)_i + (G r)_i]` with `q_j = m_j / rho_j` and
//!   `r_j = q_j p_j`.
//!
//! On a lattice G is one constant antisymmetric stencil, so the fixed-lattice fast
//! path stays: three stencil passes a step instead of `sph`'s two.
//!
//! Time levels are those of the staggered `leapfrog` (see `run`): p, and so rho,
//! at whole steps, v at half steps, with a half kick at the start. Only p is
//! stored (drho = p / c0^2 exactly for the linear equation of state), so the
//! boundary rules, the blow-up watch, the energy and the snapshots see the same
//! state as for every other method. `ValidScene::new` refuses other kinematics
//! and integrators.
//!
//! What the printed form adds to `sph`, and why it costs accuracy against the
//! linear exact solution, is worked out in the `Method::SphPrinted` doc: an
//! amplitude-dependent wave speed `c0 (1 - 2 p / (rho0 c0^2))`, second order in
//! the amplitude.

use std::ops::Range;

use super::boundary::Field;
use super::System;
use crate::operators::{Banded, Operator};

/// The fixed parts of `sph-printed` and its scratch vectors (all over the whole
/// particle array: left virtual layers, fluid, right virtual layers).
pub(crate) struct Printed {
    /// `G_ij` over the fluid rows (built with unit volumes).
    g: Banded,
    /// Initial density perturbation `drho_j(0) = p_j(0) / c0^2`: the masses'
    /// share beyond `rho0 V_j`.
    drho0: Vec<f64>,
    /// Masses `m_j = (rho0 + drho_j(0)) V_j`.
    m: Vec<f64>,
    /// `(G V)_i`, zero on lattice rows: the row sums `p_i` meets in eq. 19.
    gv: Vec<f64>,
    /// `(G m)_i`, not zero where the masses vary: eq. 17's `v_i` term.
    gm: Vec<f64>,
    /// Scratch: the vector a pass of G reads, and two outputs.
    f: Vec<f64>,
    r: Vec<f64>,
    out: Vec<f64>,
    out_r: Vec<f64>,
    /// Scratch: `1 / rho_j` and the acceleration of the fluid rows.
    inv_rho: Vec<f64>,
    acc: Vec<f64>,
}

impl Printed {
    /// Fixes the masses from the state at t = 0: call it once the virtual
    /// particles have their initial pressure (`System::initial`).
    pub(crate) fn new(sys: &System) -> Self {
        let total = sys.layout.x.len();
        let (first, n) = (sys.layout.first, sys.layout.n);
        let mut g = Banded::zeros(sys.ops.half(), first, n);
        g.build(
            Operator::KernelSum,
            &sys.kernel,
            &sys.layout.x,
            &vec![1.0; total],
            0..n,
        );
        if sys.skips.uniform_stencil {
            g.detect_uniform();
        }
        let drho0: Vec<f64> = sys.p.iter().map(|p| p / sys.c2).collect();
        let m: Vec<f64> = drho0
            .iter()
            .zip(&sys.layout.vol)
            .map(|(d, vol)| (sys.rho0 + d) * vol)
            .collect();
        let mut gv = vec![0.0; total];
        sum_rows(&g, &sys.layout.vol, &mut gv, 0..n);
        // G m = rho0 G V + G (drho0 V): the second term is the one that matters,
        // and applying G to it alone keeps its digits (m itself is rho0 V to 1e-4).
        let share: Vec<f64> = drho0
            .iter()
            .zip(&sys.layout.vol)
            .map(|(d, v)| d * v)
            .collect();
        let mut gm = vec![0.0; total];
        sum_rows(&g, &share, &mut gm, 0..n);
        for (gm, gv) in gm.iter_mut().zip(&gv) {
            *gm += sys.rho0 * gv;
        }
        Self {
            g,
            drho0,
            m,
            gv,
            gm,
            f: vec![0.0; total],
            r: vec![0.0; total],
            out: vec![0.0; total],
            out_r: vec![0.0; total],
            inv_rho: vec![0.0; total],
            acc: vec![0.0; total],
        }
    }

    /// The staggered start: `v^{1/2} = v^0 + dt/2 (Dv/Dt)(p^0)`, and the v end
    /// rules half a step on, as `run` does for the linear methods.
    pub(crate) fn half_kick(&mut self, sys: &mut System) {
        let rows = 0..sys.layout.n;
        self.accel(sys, rows.clone());
        let k = 0.5 * sys.dt;
        for i in span(sys.layout.first, &rows) {
            sys.v[i] += k * self.acc[i];
        }
        sys.bound_half_step(Field::V, 0.5 * sys.dt);
    }

    /// One step over the fluid rows `rows` (the others are quiet, and stay so:
    /// with p = v = 0 around a row both sums vanish): `p^{n+1}` from `v^{n+1/2}`,
    /// the p end rules at `t1`, then `v^{n+3/2}` from `p^{n+1}` and the densities
    /// at `t1`. The caller then sets the v end rules at `t1 + dt/2`, as after the
    /// linear methods' fused step.
    pub(crate) fn step(&mut self, sys: &mut System, t1: f64, rows: Range<usize>) {
        let rows = rows.start..rows.end.min(sys.layout.n);
        let dt = sys.dt;
        let (first, half) = (sys.layout.first, self.g.half());
        // Continuity: drho_i += dt [v_i (G m)_i - (G (m v))_i], in p = c0^2 drho.
        // (Loops over zipped slices: no bounds checks, so they vectorise.)
        let reach = first + rows.start - half..first + rows.end + half;
        for ((f, m), v) in self.f[reach.clone()]
            .iter_mut()
            .zip(&self.m[reach.clone()])
            .zip(&sys.v[reach])
        {
            *f = m * v;
        }
        sum_rows(&self.g, &self.f, &mut self.out, rows.clone());
        let k = dt * sys.c2;
        let fl = span(first, &rows);
        for (((p, v), gm), out) in sys.p[fl.clone()]
            .iter_mut()
            .zip(&sys.v[fl.clone()])
            .zip(&self.gm[fl.clone()])
            .zip(&self.out[fl])
        {
            *p += k * (v * gm - out);
        }
        sys.bound(Field::P, t1);
        // Momentum at the new pressures and densities.
        self.accel(sys, rows.clone());
        for i in span(first, &rows) {
            sys.v[i] += dt * self.acc[i];
        }
    }

    /// v at the whole step of p into `v`, from the v half a step ahead:
    /// `v^{n+1} = v^{n+3/2} - dt/2 (Dv/Dt)(p^{n+1})` over the fluid (the snapshots'
    /// energy), virtual particles as they are.
    pub(crate) fn whole_step_v(&mut self, sys: &System, v: &mut Vec<f64>) {
        let rows = 0..sys.layout.n;
        self.accel(sys, rows.clone());
        v.clear();
        v.extend_from_slice(&sys.v);
        for i in span(sys.layout.first, &rows) {
            v[i] -= 0.5 * sys.dt * self.acc[i];
        }
    }

    /// `acc_i = -(1/rho_i) [p_i (G q)_i + (G r)_i]` for the fluid rows `rows`, at
    /// the current pressures (virtual ones included, as the end rules left them).
    fn accel(&mut self, sys: &System, rows: Range<usize>) {
        let (first, half) = (sys.layout.first, self.g.half());
        let (rho0, c2) = (sys.rho0, sys.c2);
        // q_j = m_j / rho_j = V_j + V_j (drho_j(0) - drho_j) / rho_j. G is applied
        // to the second part only: q is V to 1e-4, and G V is known (`gv`), so the
        // sum keeps the digits of what varies.
        // One division a particle: 1/rho_j serves q_j here and 1/rho_i below.
        let reach = first + rows.start - half..first + rows.end + half;
        let inv_c2 = 1.0 / c2;
        for (((((f, r), inv_rho), &p), &vol), &drho0) in self.f[reach.clone()]
            .iter_mut()
            .zip(&mut self.r[reach.clone()])
            .zip(&mut self.inv_rho[reach.clone()])
            .zip(&sys.p[reach.clone()])
            .zip(&sys.layout.vol[reach.clone()])
            .zip(&self.drho0[reach])
        {
            let drho = p * inv_c2;
            *inv_rho = 1.0 / (rho0 + drho);
            let dq = vol * (drho0 - drho) * *inv_rho;
            *f = dq;
            *r = (vol + dq) * p;
        }
        sum_rows(&self.g, &self.f, &mut self.out, rows.clone());
        sum_rows(&self.g, &self.r, &mut self.out_r, rows.clone());
        let fl = span(first, &rows);
        for (((((acc, &p), inv_rho), gv), gq), gr) in self.acc[fl.clone()]
            .iter_mut()
            .zip(&sys.p[fl.clone()])
            .zip(&self.inv_rho[fl.clone()])
            .zip(&self.gv[fl.clone()])
            .zip(&self.out[fl.clone()])
            .zip(&self.out_r[fl])
        {
            // The p_i term must stay: for varying rho_j, sum_j (m_j / rho_j) G_ij
            // is not zero, and it is half of what the printed form adds to `sph`.
            *acc = -(p * (gv + gq) + gr) * inv_rho;
        }
    }
}

/// Particle indices of the fluid rows `rows`.
fn span(first: usize, rows: &Range<usize>) -> Range<usize> {
    first + rows.start..first + rows.end
}

/// `out_i = (G f)_i` for the fluid rows `rows` (particle indices `first + i`).
fn sum_rows(g: &Banded, f: &[f64], out: &mut [f64], rows: Range<usize>) {
    out[span(g.first(), &rows)].fill(0.0);
    if g.has_fast_rows() {
        g.apply_add_rows(f, 1.0, out, rows);
    } else {
        g.apply_add_weights(f, 1.0, out, rows);
    }
}
