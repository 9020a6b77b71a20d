//! The staggered leap-frog (see the time levels in `run`): p and x at whole steps,
//! v at half steps, after a half kick. Three forms of one step, by what the
//! operators allow: fixed particles on a lattice interleave the p and v updates in
//! cache-sized blocks ([`fused_step`], or across SIMD lanes between two looks at
//! the state, `lanes`, the same numbers); per-row weights (moving or disordered
//! particles) advance v, then p ([`vp_step`]); `sph-printed` takes its own
//! right-hand sides (`printed`).

use std::ops::Range;

use super::boundary::Field;
use super::printed::Printed;
use crate::operators::Banded;
use crate::scene::Method;

use super::lagrangian::apply_rows;
use super::lanes::Lanes;
use super::layout::Layout;
use super::system::scaled;
use super::System;
use crate::engine::{Drifted, Look, Stepper, Watched, CHECK_EVERY};

/// Rows per block when the p and v updates are interleaved (2 KiB per array).
const BLOCK: usize = 256;
/// Active rows from which a step is split over the current rayon pool: below it
/// one thread's SIMD lanes beat the two-pass step on two. `benches/line.py` on
/// this project's 2-core AVX2 host: two threads 6-14 % slower at 100,001 rows,
/// 2-7 % faster at 150,001, 16-18 % faster at 200,001, in two sessions
/// (BENCHMARKS.md "1D: one and two threads").
const PARALLEL_MIN_ROWS: usize = 200_000;
/// Rows per parallel task.
const PARALLEL_CHUNK: usize = 32_768;

/// Which form of the step a run takes.
enum Form {
    /// [`fused_step`]: p then v, one constant stencil each. After it v is half a
    /// step ahead of p.
    Fused,
    /// [`vp_step`]: v then p, per-row weights. After it v is half a step behind p.
    PerRow,
    /// `sph-printed`: p then v, as the fused step.
    Printed(Box<Printed>),
}

/// The staggered leap-frog's own state.
pub(super) struct Leapfrog {
    form: Form,
    /// Whether only the active region is updated (`numerics.skip.active_region`).
    track_active: bool,
    /// Pulse amplitude, Pa: what quiet is measured against.
    amplitude: f64,
    /// The fluid rows updated until the next check.
    active: Range<usize>,
    /// Scratch for the snapshots' whole-step v.
    v_whole: Vec<f64>,
    /// The fused step across SIMD lanes (`lanes`), when it pays; it holds the
    /// active rows from the first step after a look at the state to the next look.
    lanes: Option<Lanes>,
    /// Whether `lanes` holds the rows now (else the state does).
    loaded: bool,
    /// Whether the state's rows equal the lanes' since they were last written back
    /// (nothing but the step writes the state), so that a block built for the
    /// same rows need not be loaded again.
    synced: bool,
    /// Steps between the last two looks at the state, and since the last one: a
    /// block loaded for fewer steps than [`MIN_LANE_STEPS`] would not repay its
    /// load and unload.
    gap: u64,
    since: u64,
    /// Active rows from which a step is split over the rayon pool
    /// ([`PARALLEL_MIN_ROWS`] unless the caller says).
    parallel_from: usize,
    /// Whether the lanes take two steps a pass when nothing reads the state
    /// between them ([`Lanes::two_steps`]).
    pairs: bool,
}

/// Fewest steps between two looks at the state for which the lanes are loaded.
const MIN_LANE_STEPS: u64 = 8;

impl Leapfrog {
    /// The half kick to `v^{1/2}` (Mur ends step their v from t = 0 by half a
    /// step), from the state at t = 0 with the end rules applied.
    pub(super) fn start(sys: &mut System, amplitude: f64) -> Self {
        let mut form = if sys.scene().scene().numerics.method == Method::SphPrinted {
            // Its masses come from the initial density, virtual particles included.
            Form::Printed(Box::new(Printed::new(sys)))
        } else if can_fuse(sys) {
            Form::Fused
        } else {
            Form::PerRow
        };
        match &mut form {
            Form::Printed(pr) => pr.half_kick(sys),
            Form::Fused | Form::PerRow => {
                let dt = sys.dt;
                // A `pml` end's layer rows, damped by the half step.
                let old = sys.layers.is_some().then(|| sys.v.clone());
                kick_v(sys, 0.5 * dt);
                if let (Some(l), Some(old)) = (&sys.layers, old) {
                    l.damp_half(sys.layout.first, &old, &mut sys.v);
                }
                sys.bound_half_step(Field::V, 0.5 * dt);
            }
        }
        let track_active = sys.skips.active_region;
        let active = if track_active {
            sys.active_rows(amplitude)
        } else {
            0..sys.layout.n
        };
        Self {
            form,
            track_active,
            amplitude,
            active,
            v_whole: Vec::new(),
            lanes: None,
            loaded: false,
            synced: false,
            gap: CHECK_EVERY,
            since: 0,
            parallel_from: PARALLEL_MIN_ROWS,
            pairs: true,
        }
    }

    /// Splits steps over the pool from `rows` active rows (`None`: the default).
    pub(super) fn parallel_from(mut self, rows: Option<usize>) -> Self {
        self.parallel_from = rows.unwrap_or(PARALLEL_MIN_ROWS);
        self
    }

    /// Whether the lanes take two steps a pass ([`Lanes::two_steps`]; the
    /// default) or one.
    pub(super) fn two_step_passes(mut self, on: bool) -> Self {
        self.pairs = on;
        self
    }

    /// Whether a step over `rows` is split over the pool.
    fn parallel(&self, rows: &Range<usize>) -> bool {
        rows.len() >= self.parallel_from && rayon::current_num_threads() > 1
    }

    /// Loads the lanes for `rows` when they pay (enough rows, enough steps to the
    /// next look, one thread's worth of rows); whether they hold the rows now.
    fn lanes_for(&mut self, sys: &System, rows: &Range<usize>) -> bool {
        if self.loaded {
            return true;
        }
        if self.gap < MIN_LANE_STEPS || self.parallel(rows) {
            return false;
        }
        let fits = |l: &Lanes| l.built_for(rows);
        if self.synced && self.lanes.as_ref().is_some_and(fits) {
            self.loaded = true;
            return true;
        }
        if !self.lanes.as_ref().is_some_and(fits) {
            let (grad, div) = (sys.ops.grad(), sys.ops.div());
            let (Some(cd), Some(cg)) = (div.odd_stencil(), grad.odd_stencil()) else {
                return false;
            };
            let (a, b) = sys.step_coefficients();
            self.lanes = Lanes::new(rows, sys.layout.first, (cd, a), (cg, b));
        }
        if let Some(l) = &mut self.lanes {
            l.load(&sys.p, &sys.v, &sys.layout.vol);
            self.loaded = true;
        }
        self.loaded
    }
}

impl Stepper<System<'_>> for Leapfrog {
    fn step(&mut self, sys: &mut System, n: u64) -> Result<(), Drifted> {
        let dt = sys.dt;
        let t1 = (n + 1) as f64 * dt;
        let rows = self.active.clone();
        match &mut self.form {
            Form::Printed(pr) => {
                pr.step(sys, t1, rows);
                sys.bound(Field::V, t1 + 0.5 * dt);
            }
            Form::Fused => {
                if self.lanes_for(sys, &rows) {
                    let lanes = self.lanes.as_mut().expect("loaded");
                    lanes_steps(sys, lanes, n, rows, false);
                    sys.bound(Field::V, t1 + 0.5 * dt);
                    lanes.after_v_rules(&sys.v);
                } else {
                    self.synced = false;
                    let parallel = self.parallel(&rows);
                    fused_step(sys, t1, rows, parallel);
                    sys.bound(Field::V, t1 + 0.5 * dt);
                }
            }
            Form::PerRow => {
                // The first step only advances p: the half kick already brought v
                // to t_{1/2}.
                if n == 0 {
                    advance_p(sys, dt);
                    sys.bound(Field::P, t1);
                } else {
                    vp_step(sys, t1 - 0.5 * dt, t1, rows.clone());
                }
                sys.drift(n + 1, rows).map_err(|error| Drifted {
                    t: t1,
                    reason: error.to_string(),
                })?;
            }
        }
        Ok(())
    }

    fn two_steps(&mut self, sys: &mut System, n: u64) -> bool {
        let rows = self.active.clone();
        if !self.pairs || !matches!(self.form, Form::Fused) || !self.lanes_for(sys, &rows) {
            return false;
        }
        let dt = sys.dt;
        let lanes = self.lanes.as_mut().expect("loaded");
        lanes_steps(sys, lanes, n, rows, true);
        sys.bound(Field::V, (n + 2) as f64 * dt + 0.5 * dt);
        lanes.after_v_rules(&sys.v);
        true
    }

    fn settle(&mut self, sys: &mut System, done: u64, look: Look) {
        self.since += 1;
        let checks_active = self.track_active && done.is_multiple_of(CHECK_EVERY);
        // The active rows are found with the lanes' rows read where they are;
        // the lanes are written back only if the rows they should hold change.
        let held = self.lanes.as_ref().filter(|_| self.loaded);
        let active = match held {
            Some(lanes) if checks_active && look != Look::State => {
                Some(sys.active_rows_with(self.amplitude, lanes.stale(), |i| lanes.value(i)))
                    .filter(|rows| lanes.built_for(rows))
            }
            _ => None,
        };
        if look == Look::State || (checks_active && active.is_none()) {
            if let Some(lanes) = held {
                lanes.unload(&mut sys.p, &mut sys.v);
                self.loaded = false;
                self.synced = true;
            }
            self.gap = self.since;
            self.since = 0;
        }
        if checks_active {
            self.active = active.unwrap_or_else(|| sys.active_rows(self.amplitude));
        }
    }

    fn watched(&self, sys: &System, rough: bool) -> Option<Watched> {
        let lanes = self.lanes.as_ref().filter(|_| self.loaded)?;
        let state = (&sys.p[..], &sys.v[..], &sys.layout.vol[..]);
        let fluid = sys.layout.fluid();
        Some(Watched {
            roughness: rough.then(|| lanes.roughness(&sys.p, fluid.clone())),
            ..lanes.watched(state, fluid, sys.energy_weights())
        })
    }

    fn whole_step_v(&mut self, sys: &System) -> &[f64] {
        match &mut self.form {
            Form::Printed(pr) => pr.whole_step_v(sys, &mut self.v_whole),
            Form::Fused => sys.whole_step_v(true, &mut self.v_whole),
            Form::PerRow => sys.whole_step_v(false, &mut self.v_whole),
        }
        &self.v_whole
    }
}

/// `v += -dt (1/rho0) G p` over every fluid row (the half kick, with half a step).
fn kick_v(sys: &mut System, dt: f64) {
    let System {
        ops,
        p,
        v,
        media,
        scratch,
        rho0,
        layout,
        ..
    } = sys;
    let grad = ops.grad();
    match media {
        None => grad.apply_add(p, -dt / *rho0, v),
        Some(m) => scaled(
            |f, a, out| grad.apply_add(f, a, out),
            p,
            -dt,
            Some(&m.inv_rho),
            scratch,
            v,
            layout.fluid(),
        ),
    }
}

/// `p += -dt rho0 c0^2 D v` over every fluid row.
fn advance_p(sys: &mut System, dt: f64) {
    let System {
        ops,
        p,
        v,
        media,
        scratch,
        rho0,
        c2,
        layout,
        ..
    } = sys;
    let div = ops.div();
    match media {
        None => div.apply_add(v, -dt * *rho0 * *c2, p),
        Some(m) => scaled(
            |f, a, out| div.apply_add(f, a, out),
            v,
            -dt,
            Some(&m.k),
            scratch,
            p,
            layout.fluid(),
        ),
    }
}

/// Whether the interleaved constant-stencil step applies (not in a layered
/// medium, whose per-particle scales take [`vp_step`]).
fn can_fuse(sys: &System) -> bool {
    let (grad, div) = (sys.ops.grad(), sys.ops.div());
    sys.skips.uniform_stencil
        && sys.media.is_none()
        && sys.lagrangian.is_none()
        && grad.has_fast_rows()
        && div.has_fast_rows()
        && div.half() == grad.half()
}

/// One staggered step over the active rows `lo..hi` with both operators applied
/// block by block: p of a block, then v of the block K rows behind it, whose
/// pressures are all new by then. The ends get their p rule as soon as their
/// rows are final, before the v rows that read the virtual pressures.
fn fused_step(sys: &mut System, t1: f64, rows: Range<usize>, parallel: bool) {
    let (a, b) = sys.step_coefficients();
    let System {
        p,
        v,
        layout,
        ops,
        exact,
        ..
    } = sys;
    let Layout {
        x,
        first,
        left,
        right,
        ..
    } = layout;
    let (x, wave) = (&x[..], exact.free());
    let (grad, div) = (ops.grad(), ops.div());
    let k = grad.half();
    let (lo, hi) = (rows.start, rows.end);
    if parallel {
        // Two passes, each row computed exactly as in the serial path: results
        // are bit-for-bit the same whatever the pool size.
        use rayon::prelude::*;
        let g = *first;
        p[g + lo..g + hi]
            .par_chunks_mut(PARALLEL_CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                div.apply_add_rows_into(v, a, out, lo + c * PARALLEL_CHUNK);
            });
        left.apply(Field::P, p, None, x, t1, wave);
        right.apply(Field::P, p, None, x, t1, wave);
        let p = &*p;
        v[g + lo..g + hi]
            .par_chunks_mut(PARALLEL_CHUNK)
            .enumerate()
            .for_each(|(c, out)| {
                grad.apply_add_rows_into(p, b, out, lo + c * PARALLEL_CHUNK);
            });
        return;
    }
    if hi - lo < 3 * k + 1 {
        div.apply_add_rows(v, a, p, lo..hi);
        left.apply(Field::P, p, None, x, t1, wave);
        right.apply(Field::P, p, None, x, t1, wave);
        grad.apply_add_rows(p, b, v, lo..hi);
        return;
    }
    div.apply_add_rows(v, a, p, lo..lo + 2 * k);
    left.apply(Field::P, p, None, x, t1, wave);
    grad.apply_add_rows(p, b, v, lo..lo + k);
    // The last p row is left to the end: a source's rule sets it, and the K + 1
    // v rows that read it follow the rule.
    let last = hi - 1;
    if div.pairs_with(grad) {
        // Both in one loop, v row i - K right after p row i (BENCHMARKS.md, "The
        // paired kernel").
        div.apply_add_pair_rows(a, grad, b, v, p, lo + 2 * k..last);
    } else {
        let mut i = lo + 2 * k;
        while i < last {
            let e = (i + BLOCK).min(last);
            div.apply_add_rows(v, a, p, i..e);
            grad.apply_add_rows(p, b, v, i - k..e - k);
            i = e;
        }
    }
    div.apply_add_rows(v, a, p, last..hi);
    right.apply(Field::P, p, None, x, t1, wave);
    grad.apply_add_rows(p, b, v, last - k..hi);
}

/// [`fused_step`] with the rows the lanes hold stepped there (`lanes`), and the
/// rest of `rows` (the few past the lanes' block) and the ends' p rules on the
/// state, in the order `fused_step` takes them: step `n`, or steps `n` and
/// `n + 1` when `two` ([`Lanes::two_steps`], with the first one's v rules as
/// [`System::bound`] takes them, at the same times to the bit).
fn lanes_steps(sys: &mut System, lanes: &mut Lanes, n: u64, rows: Range<usize>, two: bool) {
    let (a, b) = sys.step_coefficients();
    let dt = sys.dt;
    let System {
        p,
        v,
        layout,
        ops,
        exact,
        ..
    } = sys;
    let Layout { x, left, right, .. } = layout;
    let (x, wave) = (&x[..], exact.free());
    let (grad, div) = (ops.grad(), ops.div());
    let rest = lanes.rows().end..rows.end;
    let ends = std::cell::RefCell::new((left, right));
    let rest_p = |p: &mut [f64], v: &[f64]| div.apply_add_rows(v, a, p, rest.clone());
    let rest_v = |v: &mut [f64], p: &[f64]| grad.apply_add_rows(p, b, v, rest.clone());
    let ends_p = |p: &mut [f64], step: usize| {
        let t = (n + 1 + step as u64) as f64 * dt;
        let (left, right) = &mut *ends.borrow_mut();
        left.apply(Field::P, p, None, x, t, wave);
        right.apply(Field::P, p, None, x, t, wave);
    };
    if !two {
        lanes.step(p, v, rest_p, |p| ends_p(p, 0), rest_v);
        return;
    }
    let rules_v = |v: &mut [f64], p: &[f64]| {
        let (left, right) = &mut *ends.borrow_mut();
        let t = (n + 1) as f64 * dt + 0.5 * dt;
        left.apply(Field::V, v, Some(p), x, t, wave);
        right.apply(Field::V, v, Some(p), x, t, wave);
    };
    lanes.two_steps(p, v, rest_p, ends_p, rest_v, rules_v);
}

/// One staggered step with per-row weights, v first: `v^{n+1/2}` from `p^n`,
/// then `p^{n+1}` from `v^{n+1/2}`, both with the operators at `x^n`, block by
/// block (p of a block trails v by K rows, so its velocities are all new). The
/// ends get their v rule once their rows are final and before the p rows that
/// read the virtual velocities, their p rule at the end.
pub(super) fn vp_step(sys: &mut System, t_half: f64, t1: f64, rows: Range<usize>) {
    let uniform = sys.step_coefficients();
    let System {
        p,
        v,
        layout,
        ops,
        exact,
        lagrangian,
        dt,
        skips,
        media,
        scratch,
        layers,
        ..
    } = sys;
    let Layout {
        x,
        n,
        first,
        left,
        right,
        ..
    } = layout;
    let (x, wave, first) = (&x[..], exact.free(), *first);
    let (grad, div) = (ops.grad(), ops.div());
    let k = grad.half();
    let (lo, hi) = (rows.start, rows.end.min(*n));
    // A layered medium scales each row by its own K and 1/rho0 (`scaled`).
    let (a, b, sp, sv) = match media {
        None => (uniform.0, uniform.1, None, None),
        Some(m) => (-*dt, -*dt, Some(&m.k[..]), Some(&m.inv_rho[..])),
    };
    let fast = lagrangian
        .as_ref()
        .and_then(|l| l.row_kinds())
        .filter(|_| skips.uniform_stencil);
    // The constant stencil where the operator has one (fixed particles on a
    // lattice in a layered medium: uniform ones take the fused step instead).
    let rows_of = move |op: &Banded, f: &[f64], alpha: f64, out: &mut [f64], r: Range<usize>| {
        if op.has_fast_rows() {
            op.apply_add_rows(f, alpha, out, r)
        } else {
            apply_rows(op, fast, f, alpha, out, r)
        }
    };
    let grad_rows = |p: &[f64], v: &mut [f64], s: &mut [f64], r: Range<usize>| {
        let at = first + r.start..first + r.end;
        scaled(
            |f, al, out| rows_of(grad, f, al, out, r),
            p,
            b,
            sv,
            s,
            v,
            at,
        )
    };
    let div_rows = |v: &[f64], p: &mut [f64], s: &mut [f64], r: Range<usize>| {
        let at = first + r.start..first + r.end;
        scaled(|f, al, out| rows_of(div, f, al, out, r), v, a, sp, s, p, at)
    };
    let s = &mut scratch[..];
    // A `pml` end's layer rows are damped right after each run's update.
    use super::layers::Layers;
    let grad_rows =
        |p: &[f64], v: &mut [f64], s: &mut [f64], r: Range<usize>, l: &mut Option<Layers>| {
            Layers::around(l.as_mut(), r.clone(), first, v, |v| grad_rows(p, v, s, r))
        };
    let div_rows =
        |v: &[f64], p: &mut [f64], s: &mut [f64], r: Range<usize>, l: &mut Option<Layers>| {
            Layers::around(l.as_mut(), r.clone(), first, p, |p| div_rows(v, p, s, r))
        };
    let l = layers;
    // Rows outside lo..hi are quiet and stay as they are, so the end rules may
    // read them at any point.
    if hi < lo + 3 * k + 1 {
        grad_rows(p, v, s, lo..hi, l);
        left.apply(Field::V, v, Some(p), x, t_half, wave);
        right.apply(Field::V, v, Some(p), x, t_half, wave);
        div_rows(v, p, s, lo..hi, l);
    } else {
        grad_rows(p, v, s, lo..lo + 2 * k, l);
        left.apply(Field::V, v, Some(p), x, t_half, wave);
        div_rows(v, p, s, lo..lo + k, l);
        let mut i = lo + 2 * k;
        while i < hi {
            let e = (i + BLOCK).min(hi);
            grad_rows(p, v, s, i..e, l);
            div_rows(v, p, s, i - k..e - k, l);
            i = e;
        }
        right.apply(Field::V, v, Some(p), x, t_half, wave);
        div_rows(v, p, s, hi - k..hi, l);
    }
    left.apply(Field::P, p, None, x, t1, wave);
    right.apply(Field::P, p, None, x, t1, wave);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{case, resolve, Limits, ValidScene};
    use serde_json::{json, Value};

    fn scene(name: &str, sets: &[(&str, Value)]) -> ValidScene {
        let sets: Vec<(String, Value)> = sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        resolve(case(name).unwrap().to_value(), &sets, &Limits::default()).unwrap()
    }

    /// p and v after `steps` steps, the state looked at every `every` steps, with
    /// or without the lanes; and whether the lanes held the rows at some step.
    fn state_after(
        scene: &ValidScene,
        lanes: bool,
        pairs: bool,
        steps: u64,
        every: u64,
    ) -> (Vec<f64>, Vec<f64>, bool, u64) {
        let mut sys = System::new(scene);
        let amplitude = sys.max_abs_p().unwrap_or(0.0).max(sys.exact.amplitude());
        sys.initial();
        let mut lf = Leapfrog::start(&mut sys, amplitude).two_step_passes(pairs);
        let mut used = false;
        let mut paired = 0;
        let look = |done: u64| {
            if done.is_multiple_of(every) || done == steps {
                Look::State
            } else if done.is_multiple_of(CHECK_EVERY) {
                Look::Watch
            } else {
                Look::None
            }
        };
        let mut n = 0;
        while n < steps {
            if !lanes {
                lf.gap = 0;
            }
            // As `run::drive` pairs steps.
            if n + 1 < steps && look(n + 1) == Look::None && lf.two_steps(&mut sys, n) {
                lf.settle(&mut sys, n + 1, Look::None);
                paired += 1;
                n += 1;
            } else {
                assert!(lf.step(&mut sys, n).is_ok());
            }
            used |= lf.loaded;
            n += 1;
            lf.settle(&mut sys, n, look(n));
        }
        assert!(!lf.loaded, "the last step is a look");
        (sys.p, sys.v, used, paired)
    }

    /// With the lanes loaded, the watch's largest |p| is the state's exactly and its
    /// energy the state's to rounding, and the active rows found without writing
    /// the lanes back are those found after: pulse (one end quiet, so the scan
    /// reads into the lanes), soft walls, and the pulse on a long domain (its
    /// active rows grow, so the lanes are written back).
    #[test]
    fn the_watch_reads_the_lanes() {
        let dx = ("numerics.dx", json!(0.08));
        let long = [
            ("domain.x_min", json!(-200.0)),
            ("domain.x_max", json!(200.0)),
        ];
        let cases = [
            ("pulse", vec![dx.clone()]),
            ("soft", vec![dx.clone()]),
            ("pulse", [vec![dx.clone()], long.to_vec()].concat()),
        ];
        let mut without_write_back = 0;
        for (name, sets) in &cases {
            let scene = scene(name, sets);
            let mut sys = System::new(&scene);
            let amplitude = sys.max_abs_p().unwrap_or(0.0).max(sys.exact.amplitude());
            sys.initial();
            let mut lf = Leapfrog::start(&mut sys, amplitude);
            let mut held = 0;
            for n in 0..320 {
                assert!(lf.step(&mut sys, n).is_ok());
                let done = n + 1;
                let look = if done.is_multiple_of(CHECK_EVERY) {
                    Look::Watch
                } else {
                    Look::None
                };
                lf.settle(&mut sys, done, look);
                if look == Look::None {
                    continue;
                }
                let Some(w) = lf.watched(&sys, true) else {
                    continue;
                };
                held += 1;
                let active = lf.active.clone();
                let lanes = lf.lanes.as_ref().expect("loaded");
                lanes.unload(&mut sys.p, &mut sys.v);
                assert_eq!(w.max_abs_p, sys.max_abs_p(), "{name} step {done}");
                let e = sys.energy(&sys.p, &sys.v);
                assert!(
                    (w.energy - e).abs() <= 1e-13 * e,
                    "{name} step {done}: {} {e}",
                    w.energy
                );
                assert_eq!(active, sys.active_rows(amplitude), "{name} step {done}");
                let ((ws, wr), (s, r)) =
                    (w.roughness.expect("asked"), sys.layout.roughness(&sys.p));
                assert!((ws - s).abs() <= 1e-13 * s, "{name} step {done}: {ws} {s}");
                assert!((wr - r).abs() <= 1e-13 * r, "{name} step {done}: {wr} {r}");
            }
            if held > 0 {
                without_write_back += 1;
            }
        }
        assert!(
            without_write_back >= 2,
            "the lanes stayed loaded in {without_write_back} cases"
        );
    }

    /// Rounding of the positions grows with |x| / dx: fine spacings, h/dx 1.0 and
    /// long domains still take the constant stencil (the per-row weights differ
    /// by 1e-12 to 6e-12 there), jittered particles do not.
    #[test]
    fn fine_far_and_narrow_lattices_take_the_constant_stencil() {
        let fast = |sets: &[(&str, Value)]| {
            let scene = scene("pulse", sets);
            let sys = System::new(&scene);
            sys.ops.grad().has_fast_rows() && sys.ops.div().has_fast_rows()
        };
        let h1 = ("numerics.h_ratio", json!(1.0));
        assert!(fast(&[("numerics.dx", json!(0.01))]));
        assert!(fast(&[("numerics.dx", json!(0.04)), h1.clone()]));
        assert!(fast(&[("numerics.dx", json!(0.05167)), h1.clone()]));
        assert!(fast(&[
            ("numerics.dx", json!(0.08)),
            ("domain.x_max", json!(600.0))
        ]));
        assert!(!fast(&[
            ("numerics.dx", json!(0.08)),
            ("numerics.jitter", json!(1e-6))
        ]));
    }

    /// The lanes are the plain fused step to the bit: every end rule (images, Mur,
    /// an incident end, a source), K = 1 to 4, the active region growing over a
    /// long domain, looks at the state every 32 steps and at odd intervals.
    #[test]
    fn lanes_are_the_plain_step_to_the_bit() {
        let dx = ("numerics.dx", json!(0.08));
        let cases: Vec<(&str, Vec<(&str, Value)>)> = vec![
            ("pulse", vec![dx.clone()]),
            ("soft", vec![dx.clone()]),
            ("rigid", vec![dx.clone()]),
            ("absorbing", vec![dx.clone()]),
            // From rest, its active region is too short for the lanes in 400 steps.
            (
                "source",
                vec![
                    dx.clone(),
                    ("numerics.skip", json!({"active_region": false})),
                ],
            ),
            ("pulse", vec![dx.clone(), ("numerics.h_ratio", json!(1.0))]),
            ("pulse", vec![dx.clone(), ("numerics.h_ratio", json!(2.0))]),
            // K = 4 with a nonzero last weight (the one K whose sum takes a
            // multiply-add inside it, `lanes::odd_rows`).
            ("pulse", vec![dx.clone(), ("numerics.h_ratio", json!(2.2))]),
            ("pulse", vec![dx.clone(), ("numerics.method", json!("sph"))]),
            // The active region grows from the middle (5,001 rows; at 600 m the
            // rows' weights differ by more than the constant stencil's 1e-12).
            (
                "pulse",
                vec![
                    dx.clone(),
                    ("domain.x_min", json!(-200.0)),
                    ("domain.x_max", json!(200.0)),
                ],
            ),
            (
                "pulse",
                vec![
                    dx.clone(),
                    ("numerics.skip", json!({"active_region": false})),
                ],
            ),
        ];
        for (name, sets) in &cases {
            let scene = scene(name, sets);
            for every in [32, 13] {
                let (p0, v0, used0, _) = state_after(&scene, false, true, 400, every);
                assert!(!used0);
                for pairs in [false, true] {
                    let (p1, v1, used1, paired) = state_after(&scene, true, pairs, 400, every);
                    assert!(used1, "{name} {sets:?}: the lanes were never used");
                    assert_eq!(
                        paired > 0,
                        pairs,
                        "{name} {sets:?}: {paired} two-step passes"
                    );
                    let same = |a: &[f64], b: &[f64]| {
                        a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
                    };
                    let first_diff = p0
                        .iter()
                        .zip(&p1)
                        .position(|(x, y)| x.to_bits() != y.to_bits());
                    assert!(
                        same(&p0, &p1),
                        "{name} {sets:?} every {every} pairs {pairs}: p differs at {first_diff:?} of {}",
                        p0.len()
                    );
                    assert!(
                        same(&v0, &v1),
                        "{name} {sets:?} every {every} pairs {pairs}: v differs"
                    );
                    assert!(p0.iter().any(|&x| x != 0.0), "{name}: a field to compare");
                }
            }
        }
    }
}
