//! Liu & Liu's predictor leap-frog (`liu-leapfrog`): p and v kept at half steps,
//! predicted to the whole step with the previous step's rates, the rates
//! evaluated there, then both advanced from the half step. The system's p and v
//! hold the predicted whole-step values, which the end rules, the operators and
//! the checks read; the half-step levels and the rates live here.

use super::boundary::Field;

use super::System;
use crate::engine::{Drifted, Look, Stepper};

/// The predictor form's own state, over every particle (virtual ones keep their
/// values at t = 0: only the fluid rows advance).
pub(super) struct Liu {
    /// p and v at the last half step, Pa and m/s.
    p_half: Vec<f64>,
    v_half: Vec<f64>,
    /// Their rates at the last whole step, Pa/s and m/s^2.
    dp: Vec<f64>,
    dv: Vec<f64>,
    /// Scratch for the snapshots' whole-step v.
    v_whole: Vec<f64>,
}

impl Liu {
    /// From the state at t = 0 with the end rules applied.
    pub(super) fn start(sys: &System) -> Self {
        let total = sys.layout.x.len();
        Self {
            p_half: sys.p.clone(),
            v_half: sys.v.clone(),
            dp: vec![0.0; total],
            dv: vec![0.0; total],
            v_whole: Vec::new(),
        }
    }
}

impl Stepper<System<'_>> for Liu {
    fn step(&mut self, sys: &mut System, n: u64) -> Result<(), Drifted> {
        let Self {
            p_half,
            v_half,
            dp,
            dv,
            ..
        } = self;
        let (dt, rho0, c2) = (sys.dt, sys.rho0, sys.c2);
        let t = n as f64 * dt;
        let fluid = sys.layout.fluid();
        if n > 0 {
            // Predict p, v at t_n from the half step with the last rates.
            for i in fluid.clone() {
                sys.p[i] = p_half[i] + 0.5 * dt * dp[i];
                sys.v[i] = v_half[i] + 0.5 * dt * dv[i];
            }
            sys.bound(Field::P, t);
            sys.bound(Field::V, t);
        }
        dp.fill(0.0);
        dv.fill(0.0);
        match &sys.media {
            None => {
                sys.ops.div().apply_add(&sys.v, -rho0 * c2, dp);
                sys.ops.grad().apply_add(&sys.p, -1.0 / rho0, dv);
            }
            Some(m) => {
                // A layered medium: each row by its own K and 1/rho0.
                sys.ops.div().apply_add(&sys.v, -1.0, dp);
                sys.ops.grad().apply_add(&sys.p, -1.0, dv);
                for i in fluid.clone() {
                    dp[i] *= m.k[i];
                    dv[i] *= m.inv_rho[i];
                }
            }
        }
        // From the half step by a whole step; at first from t = 0 (which the
        // half-step levels still hold) by half a step.
        let k = if n == 0 { 0.5 } else { 1.0 };
        for i in fluid {
            p_half[i] += k * dt * dp[i];
            v_half[i] += k * dt * dv[i];
        }
        // Liu's form drifts with the new half-step velocity.
        sys.drift_by(n + 1, 0..sys.layout.n, Some(v_half))
            .map_err(|error| Drifted {
                t: t + dt,
                reason: error.to_string(),
            })
    }

    fn settle(&mut self, sys: &mut System, done: u64, look: Look) {
        // What reads the state at t_{n+1} wants the predicted whole-step pressure
        // (a source's boundary particle: its signal, as the next step sets it).
        if look != Look::None {
            let dt = sys.dt;
            for i in sys.layout.fluid() {
                sys.p[i] = self.p_half[i] + 0.5 * dt * self.dp[i];
            }
            sys.drive_sources(done as f64 * dt);
        }
    }

    fn whole_step_v(&mut self, sys: &System) -> &[f64] {
        // Predicted whole-step v, as for p.
        let dt = sys.dt;
        self.v_whole.clear();
        self.v_whole.extend(
            self.v_half
                .iter()
                .zip(&self.dv)
                .map(|(v, dv)| v + 0.5 * dt * dv),
        );
        &self.v_whole
    }
}
