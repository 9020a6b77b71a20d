//! The state of one run: the layout and its operators, the fields p and v over
//! every particle, the medium's constants, and what reads the state whatever the
//! integrator (end rules by stage, energy, snapshots, the active region).

use std::ops::Range;

use super::boundary::{Field, Stage};
use crate::exact::Exact;
use crate::kernel::CubicSpline;
use crate::metrics::{l_error, m_error, shift};
use crate::scene::{Kinematics, Skips, ValidScene};

use super::lagrangian::{DriftError, Lagrangian};
use super::layout::{Layout, Operators};
use crate::engine::{max_abs, Snapshot, CHECK_EVERY};

/// Active region: a particle is quiet while |p| (and rho0 c0 |v|) stays below this
/// fraction of the pulse amplitude.
const QUIET: f64 = 1e-30;

/// A layered medium's properties per particle (`medium.layers`), over every
/// particle: the virtual ones take their end's layer. A particle stands for its
/// cell `[x - dx/2, x + dx/2]`: where an interface cuts the cell, its
/// compressibility 1/K and its density are the means over the cell (the
/// finite-volume averages; half of each side for a particle on the interface).
/// Measured (README.md "Second order at an interface"): with the interface on a
/// particle the scheme stays second order; between particles what the pulse
/// leaves behind converges at first order whatever the averaging (nearest
/// particle's layer or these means), the means making the rest of the field
/// closer to second order (1.74 against 1.51 at a third of a cell).
pub(crate) struct Media {
    /// Bulk modulus K = rho0 c0^2, Pa.
    pub(crate) k: Vec<f64>,
    /// 1 / rho0, m^3/kg.
    pub(crate) inv_rho: Vec<f64>,
    /// rho0, kg/m^3.
    pub(crate) rho: Vec<f64>,
    /// The largest impedance, kg/(m^2 s).
    pub(crate) z_max: f64,
}

impl Media {
    fn new(scene: &ValidScene, x: &[f64]) -> Option<Self> {
        let m = &scene.scene().medium;
        if m.layers.is_empty() {
            return None;
        }
        let dx = scene.dx();
        // Layer j spans [starts[j], starts[j + 1]).
        let starts: Vec<f64> = std::iter::once(f64::NEG_INFINITY)
            .chain(m.layers.iter().map(|l| l.x_start))
            .chain(std::iter::once(f64::INFINITY))
            .collect();
        let props: Vec<(f64, f64)> = std::iter::once((m.c0, m.rho0))
            .chain(m.layers.iter().map(|l| (l.c0, l.rho0)))
            .collect();
        let (mut k, mut rho) = (Vec::with_capacity(x.len()), Vec::with_capacity(x.len()));
        for &xi in x {
            // The particle's cell [x - dx/2, x + dx/2]: 1/K and rho0 averaged
            // over the layers it overlaps, by length.
            let (lo, hi) = (xi - 0.5 * dx, xi + 0.5 * dx);
            let (mut inv_k, mut r) = (0.0, 0.0);
            for (j, &(c, rj)) in props.iter().enumerate() {
                let f = (hi.min(starts[j + 1]) - lo.max(starts[j])).max(0.0) / dx;
                if f > 0.0 {
                    inv_k += f / (rj * c * c);
                    r += f * rj;
                }
            }
            k.push(1.0 / inv_k);
            rho.push(r);
        }
        let z_max = std::iter::once(m.rho0 * m.c0)
            .chain(m.layers.iter().map(|l| l.rho0 * l.c0))
            .fold(0.0, f64::max);
        Some(Self {
            k,
            inv_rho: rho.iter().map(|r| 1.0 / r).collect(),
            rho,
            z_max,
        })
    }
}

/// `out[g] += alpha scale[g] (A f)_g` over the particles `at`, where `apply(f,
/// alpha, out)` adds `alpha A f` over them: with no `scale` (a uniform medium)
/// `apply` itself, bit for bit the uniform path; with one, through `scratch`.
pub(crate) fn scaled(
    apply: impl FnOnce(&[f64], f64, &mut [f64]),
    f: &[f64],
    alpha: f64,
    scale: Option<&[f64]>,
    scratch: &mut [f64],
    out: &mut [f64],
    at: Range<usize>,
) {
    match scale {
        None => apply(f, alpha, out),
        Some(s) => {
            scratch[at.clone()].fill(0.0);
            apply(f, 1.0, scratch);
            for g in at {
                out[g] += alpha * s[g] * scratch[g];
            }
        }
    }
}

/// The particle system of one run.
pub(crate) struct System<'s> {
    scene: &'s ValidScene,
    pub(crate) kernel: CubicSpline,
    /// The exact solution the snapshots are measured against; its free wave feeds
    /// the incident ends. Without one (`output.exact = false`), what the initial
    /// field and the ends need of it ([`Exact::initial`]).
    pub(super) exact: Exact,
    pub(crate) layout: Layout,
    /// Sound pressure of every particle (virtual ones as the end rules set it), Pa.
    pub(crate) p: Vec<f64>,
    /// Particle velocity of every particle, m/s.
    pub(crate) v: Vec<f64>,
    pub(crate) ops: Operators,
    /// What moving particles need; `None` for fixed particles.
    pub(super) lagrangian: Option<Lagrangian>,
    /// Density at rest, kg/m^3.
    pub(crate) rho0: f64,
    /// Speed of sound squared, m^2/s^2.
    pub(crate) c2: f64,
    /// Time step, s.
    pub(crate) dt: f64,
    /// The shortcuts in force.
    pub(crate) skips: Skips,
    /// A layered medium's per-particle properties (`None`: uniform, rho0 and c2).
    pub(crate) media: Option<Media>,
    /// Scratch over every particle for the layered updates ([`scaled`]).
    pub(crate) scratch: Vec<f64>,
    /// A `pml` end's layer (`None` without).
    pub(crate) layers: Option<super::layers::Layers>,
}

impl<'s> System<'s> {
    /// The particles, operators and initial fields (the exact solution at t = 0
    /// everywhere; [`Self::initial`] then applies the end rules).
    pub(super) fn new(scene: &'s ValidScene) -> Self {
        let s = scene.scene();
        let kernel = CubicSpline::new(scene.h());
        let lagrangian = s.numerics.kinematics == Kinematics::Lagrangian;
        let mut skips = s.numerics.skip.resolve();
        let (layout, half) = Layout::new(scene, &kernel);
        let layers = super::layers::Layers::of(scene, layout.n);
        if layers.is_some() {
            // The layers are damped row by row after the per-row step's
            // updates: neither the fused step nor the active region's skip.
            skips.uniform_stencil = false;
            skips.active_region = false;
        }
        let mut ops = Operators::new(
            s.numerics.method,
            &kernel,
            &layout,
            half,
            skips.uniform_stencil && !lagrangian,
        );
        let exact = if s.output.exact {
            Exact::of(s)
        } else {
            Exact::initial(s)
        };
        let (p, v): (Vec<f64>, Vec<f64>) = layout.x.iter().map(|&x| exact.p_and_v(x, 0.0)).unzip();
        let lagrangian = lagrangian.then(|| Lagrangian::new(scene, kernel, &layout, &mut ops, &v));
        let media = Media::new(scene, &layout.x);
        let scratch = if media.is_some() {
            vec![0.0; layout.x.len()]
        } else {
            Vec::new()
        };
        Self {
            layers,
            media,
            scratch,
            scene,
            kernel,
            exact,
            layout,
            p,
            v,
            ops,
            lagrangian,
            rho0: s.medium.rho0,
            c2: s.medium.c0 * s.medium.c0,
            dt: scene.dt(),
            skips,
        }
    }

    pub(crate) fn scene(&self) -> &ValidScene {
        self.scene
    }

    /// Sets the virtual particles of `field` at time t on both ends.
    pub(crate) fn bound(&mut self, field: Field, t: f64) {
        self.ends(Stage::Step, field, t);
    }

    /// Sets the virtual particles of p, then v, at t = 0 (see
    /// [`crate::boundary::End::apply_at`]).
    pub(super) fn initial(&mut self) {
        self.ends(Stage::Initial, Field::P, 0.0);
        self.ends(Stage::Initial, Field::V, 0.0);
    }

    /// Like [`Self::bound`] for a field that has advanced half a step from its
    /// initial level (the staggered start's v).
    pub(crate) fn bound_half_step(&mut self, field: Field, t: f64) {
        self.ends(Stage::HalfStep, field, t);
    }

    /// Both ends' rules for `field` at `stage`.
    fn ends(&mut self, stage: Stage, field: Field, t: f64) {
        let (f, p) = match field {
            Field::P => (&mut self.p, None),
            Field::V => (&mut self.v, Some(&self.p[..])),
        };
        let wave = self.exact.free();
        let Layout { x, left, right, .. } = &mut self.layout;
        for end in [left, right] {
            end.apply_at(stage, field, f, p, x, t, wave);
        }
    }

    /// Sets the boundary particle of each source end to its signal at `t` (what
    /// its p rule does; nothing else changes).
    pub(super) fn drive_sources(&mut self, t: f64) {
        let Layout { x, left, right, .. } = &self.layout;
        for end in [left, right] {
            end.drive(&mut self.p, x, t);
        }
    }

    /// Lagrangian: moves the particles with their own v (see
    /// [`Lagrangian::drift`]); fixed particles stay.
    pub(super) fn drift(&mut self, step: u64, rows: Range<usize>) -> Result<(), DriftError> {
        self.drift_by(step, rows, None)
    }

    /// As [`Self::drift`] with the velocity `v` (an integrator's own level) when
    /// given, else the state's.
    pub(super) fn drift_by(
        &mut self,
        step: u64,
        rows: Range<usize>,
        v: Option<&[f64]>,
    ) -> Result<(), DriftError> {
        let Self {
            lagrangian,
            layout,
            ops,
            v: own,
            ..
        } = self;
        match lagrangian {
            Some(lag) => lag.drift(step, rows, layout, ops, v.unwrap_or(own)),
            None => Ok(()),
        }
    }

    /// Rows rebuilt by the Lagrangian drift so far (0 for fixed particles).
    pub(super) fn rows_rebuilt(&self) -> u64 {
        self.lagrangian.as_ref().map_or(0, Lagrangian::rows_rebuilt)
    }

    /// Rows that need updating over the next `CHECK_EVERY` steps: those within the
    /// stencil's reach (2K rows a step) of any particle, fluid or virtual, that is
    /// not quiet.
    pub(super) fn active_rows(&self, amplitude: f64) -> Range<usize> {
        self.active_rows_with(amplitude, 0..0, |_| unreachable!("no stale particles"))
    }

    /// [`System::active_rows`] with the particles `stale` not up to date in the
    /// state: `held(i)` gives (p, v) of each (the lanes hold them).
    pub(super) fn active_rows_with(
        &self,
        amplitude: f64,
        stale: Range<usize>,
        held: impl Fn(usize) -> (f64, f64),
    ) -> Range<usize> {
        let thr = QUIET * amplitude;
        let zv = match &self.media {
            Some(m) => m.z_max,
            None => self.rho0 * self.c2.sqrt(),
        };
        let loud = |j: &usize| {
            let (p, v) = match stale.contains(j) {
                true => held(*j),
                false => (self.p[*j], self.v[*j]),
            };
            p.abs() > thr || zv * v.abs() > thr
        };
        let total = self.layout.x.len();
        // A source's boundary particle is never quiet: it drives the fluid from
        // rest, below any threshold at first.
        let driven = [&self.layout.left, &self.layout.right]
            .into_iter()
            .filter(|end| end.drives())
            .map(|end| end.index());
        let first = (0..total)
            .find(loud)
            .into_iter()
            .chain(driven.clone())
            .min();
        let last = (0..total).rev().find(loud).into_iter().chain(driven).max();
        let (Some(first_loud), Some(last_loud)) = (first, last) else {
            return 0..0;
        };
        let (first, n) = (self.layout.first, self.layout.n);
        let reach = 2 * self.ops.half() * CHECK_EVERY as usize;
        let lo = first_loud.saturating_sub(reach).saturating_sub(first);
        let hi = (last_loud + reach + 1).saturating_sub(first).min(n);
        lo..hi.max(lo)
    }

    /// Staggered form: v at the whole step of p into `out`, from the v half a step
    /// `ahead` (`v^{n+1/2} + dt/(2 rho0) Gp^n`) or behind
    /// (`v^{n-1/2} - dt/(2 rho0) Gp^n`).
    pub(super) fn whole_step_v(&self, ahead: bool, out: &mut Vec<f64>) {
        out.clear();
        out.extend_from_slice(&self.v);
        let half = if ahead { 0.5 } else { -0.5 };
        let grad = self.ops.grad();
        match &self.media {
            None => grad.apply_add(&self.p, half * self.dt / self.rho0, out),
            Some(m) => {
                let mut w = vec![0.0; out.len()];
                grad.apply_add(&self.p, 1.0, &mut w);
                for g in self.layout.fluid() {
                    out[g] += half * self.dt * m.inv_rho[g] * w[g];
                }
            }
        }
    }

    /// [`System::energy`] for the blow-up watch, summed in eight interleaved
    /// partial sums (so it vectorises; the sum in order is a chain of dependent adds,
    /// 4-5 % of a Table 1 run): it differs from the reported energy by rounding
    /// only (about 1e-15 relative), as does the watch's 4x bound it is held to.
    pub(super) fn watch_energy(&self) -> f64 {
        if self.media.is_some() {
            return self.energy(&self.p, &self.v);
        }
        let fl = self.layout.region.clone();
        let (kp, kv) = self.energy_weights();
        let (p, _) = self.p[fl.clone()].as_chunks::<8>();
        let (v, _) = self.v[fl.clone()].as_chunks::<8>();
        let (vol, _) = self.layout.vol[fl.clone()].as_chunks::<8>();
        let mut acc = [0.0; 8];
        for ((p, v), vol) in p.iter().zip(v).zip(vol) {
            for l in 0..8 {
                acc[l] += vol[l] * (kp * p[l] * p[l] + kv * v[l] * v[l]);
            }
        }
        let tail = fl.start + 8 * p.len()..fl.end;
        let rest: f64 = tail
            .map(|i| {
                let (p, v) = (self.p[i], self.v[i]);
                self.layout.vol[i] * (kp * p * p + kv * v * v)
            })
            .sum();
        acc.iter().sum::<f64>() + rest
    }

    /// A uniform medium's coefficients of one step, `p += a D v` and `v += b G p`:
    /// `(a, b) = (-dt rho0 c0^2, -dt / rho0)`.
    pub(super) fn step_coefficients(&self) -> (f64, f64) {
        (-self.dt * self.rho0 * self.c2, -self.dt / self.rho0)
    }

    /// A uniform medium's energy density per p^2 and per v^2.
    pub(super) fn energy_weights(&self) -> (f64, f64) {
        (0.5 / (self.rho0 * self.c2), 0.5 * self.rho0)
    }

    /// Acoustic energy of the fluid particles, J/m^2.
    pub(super) fn energy(&self, p: &[f64], v: &[f64]) -> f64 {
        let fl = self.layout.region.clone();
        if let Some(m) = &self.media {
            return fl
                .map(|i| {
                    let (p, v) = (p[i], v[i]);
                    self.layout.vol[i] * (0.5 * p * p / m.k[i] + 0.5 * m.rho[i] * v * v)
                })
                .sum();
        }
        let (kp, kv) = self.energy_weights();
        p[fl.clone()]
            .iter()
            .zip(&v[fl.clone()])
            .zip(&self.layout.vol[fl])
            .map(|((p, v), vol)| vol * (kp * p * p + kv * v * v))
            .sum()
    }

    /// The snapshot at `t`; with `exact`, measured against the exact solution
    /// (else its errors and shift are NaN and it has no `p_exact`).
    pub(super) fn snapshot(
        &self,
        p: &[f64],
        v: &[f64],
        t: f64,
        fields: bool,
        exact: bool,
    ) -> Snapshot {
        let energy = self.energy(p, v);
        let fl = self.layout.region.clone();
        let x = &self.layout.x[fl.clone()];
        let p = &p[fl];
        if !exact {
            return Snapshot::unmeasured(
                t,
                energy,
                [fields.then(|| x.to_vec()), None, None],
                fields.then(|| p.to_vec()),
            );
        }
        let (exact, slope): (Vec<f64>, Vec<f64>) =
            x.iter().map(|&x| self.exact.p_and_slope(x, t)).unzip();
        Snapshot {
            energy,
            t,
            shift: shift(p, &exact, &slope),
            l_error: l_error(p, &exact),
            m_error: m_error(p, &exact),
            x: fields.then(|| x.to_vec()),
            y: None,
            z: None,
            p: fields.then(|| p.to_vec()),
            p_exact: fields.then_some(exact),
        }
    }

    /// Largest |p| over the fluid, or None when any value is not finite.
    pub(super) fn max_abs_p(&self) -> Option<f64> {
        max_abs(&self.p[self.layout.fluid()])
    }
}

#[cfg(test)]
mod tests {
    use super::System;
    use crate::engine::max_abs;
    use crate::scene::{case, resolve, Limits};
    use serde_json::json;

    /// The watch's partial sums are the energy in order to rounding, on a field
    /// of every sign and scale, with a tail past the last eight (5,001 rows).
    #[test]
    fn the_watch_energy_is_the_energy_to_rounding() {
        for dx in [0.04, 0.07] {
            let sets = vec![("numerics.dx".to_string(), json!(dx))];
            let scene =
                resolve(case("pulse").unwrap().to_value(), &sets, &Limits::default()).unwrap();
            let mut sys = System::new(&scene);
            for (i, (p, v)) in sys.p.iter_mut().zip(sys.v.iter_mut()).enumerate() {
                *p = ((i * 7919) % 1000) as f64 - 500.0;
                *v = 1e-3 * ((i * 104_729) % 997) as f64;
            }
            let (plain, watch) = (sys.energy(&sys.p, &sys.v), sys.watch_energy());
            assert!(plain > 0.0);
            assert!(
                ((watch - plain) / plain).abs() < 1e-13,
                "{watch} vs {plain}"
            );
        }
    }

    #[test]
    fn the_vectorised_maximum_is_the_plain_one_and_sees_every_non_finite_value() {
        let p: Vec<f64> = (0..1003)
            .map(|i| ((i * 7919) % 1000) as f64 * if i % 3 == 0 { -1.0 } else { 1e-3 })
            .collect();
        let plain = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert_eq!(max_abs(&p), Some(plain));
        assert_eq!(max_abs(&[]), Some(0.0));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for at in [0, 5, 1000, 1002] {
                let mut q = p.clone();
                q[at] = bad;
                assert_eq!(max_abs(&q), None, "{bad} at {at}");
            }
        }
    }
}
