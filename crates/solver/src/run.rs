//! One solver run: particles, operators, boundaries and the time loop.
//!
//! **Time levels (staggered `leapfrog`).** Pressure p and positions x live at whole
//! steps t_n = n dt; velocity v at half steps t_{n+1/2}. The start is a half kick,
//! `v^{1/2} = v^0 - dt/(2 rho0) Gp^0`; each step is then
//! `p^{n+1} = p^n - dt rho0 c0^2 Dv^{n+1/2}` (eq. 12 with eq. 21: the density
//! perturbation is drho = dp / c0^2 throughout, so only p is stored),
//! `x^{n+1} = x^n + dt v^{n+1/2}` (lagrangian only), and
//! `v^{n+3/2} = v^{n+1/2} - dt/rho0 Gp^{n+1}` (eq. 13). `sph-printed` keeps these
//! time levels with its own right-hand sides (see `printed`).
//!
//! **`liu-leapfrog`.** Liu & Liu's predictor form keeps p and v at half steps,
//! predicts both to the whole step with the previous step's rates, evaluates the
//! rates there and advances from the half step. Snapshots take the predicted
//! whole-step pressure.
//!
//! The solver does no I/O: it takes a validated scene and a [`Control`] (cancel
//! flag and progress callback) and returns a [`RunOutput`].

use std::sync::atomic::{AtomicBool, Ordering};

use crate::boundary::{End, Field, Side, Stage};
use crate::exact::{Exact, FreeWave};
use crate::kernel::CubicSpline;
use crate::metrics::{l_error, m_error};
use crate::operators::{half_bandwidth, odd_weights, Banded, Operator};
use crate::printed::Printed;
use crate::scene::{Integrator, Kinematics, Method, Skips, ValidScene};

/// How often (in steps) the run checks for blow-up.
const CHECK_EVERY: u64 = 32;
/// How often (in steps) the run reports progress and looks at the cancel flag.
const CONTROL_EVERY: u64 = 256;
/// Lagrangian runs size the neighbour band for particles this much closer than dx
/// (a strain far beyond any linear-acoustic pulse; the drift check reports a run
/// that compresses further as diverged rather than silently dropping neighbours).
const LAGRANGIAN_SQUEEZE: f64 = 0.02;
/// Active region: a particle is quiet while |p| (and rho0 c0 |v|) stays below this
/// fraction of the pulse amplitude.
const QUIET: f64 = 1e-30;
/// Rows per block when the p and v updates are interleaved (2 KiB per array).
const BLOCK: usize = 256;
/// Active rows from which a step is split over the current rayon pool: below it a
/// step is too short (tens of microseconds) for the fork-join to pay (BENCHMARKS.md).
const PARALLEL_MIN_ROWS: usize = 200_000;
/// Rows per parallel task.
const PARALLEL_CHUNK: usize = 32_768;
/// Lagrangian weight reuse looks for stale rows every this many steps: offsets
/// change by at most 2.3e-7 dx a step in the Table 1 case (measured), so by a fifth
/// of the tolerance between checks.
const REUSE_CHECK_EVERY: u64 = 8;
/// Rows whose offsets are symmetric to within this share of the reuse tolerance
/// (`|o_k + o_-k| / 2`) take symmetric ones, moved toward where the offsets are
/// heading by what the share leaves; the rest of the tolerance is left for the
/// particles to move before the row is stale again. Half: in the Table 1 case
/// every row then qualifies (its asymmetry stays under 2.8e-6 dx, measured), while
/// at a quarter a tenth of the tiles kept per-row weights.
const SYMMETRIC_SHARE: f64 = 0.5;

/// What a caller may ask of a running solver.
#[derive(Default, Clone, Copy)]
pub struct Control<'a> {
    /// Set it to stop the run early; it is checked every few hundred steps.
    pub cancel: Option<&'a AtomicBool>,
    /// Called every few hundred steps with (step, steps).
    pub progress: Option<&'a (dyn Fn(u64, u64) + Sync)>,
}

impl std::fmt::Debug for Control<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Reached t_end.
    Ok,
    /// Blew up: a non-finite value or pressure beyond the bound.
    Diverged {
        /// First step at which the blow-up was seen.
        step: u64,
        /// Its time, s.
        t: f64,
        /// Observed growth of max |p| per step over the last check interval
        /// (a factor; infinite when a value was not finite).
        growth_per_step: f64,
        /// What was seen.
        reason: String,
    },
    /// Stopped by the cancel flag.
    Cancelled {
        /// Step at which it stopped.
        step: u64,
    },
}

/// Errors and, when asked, fields at one snapshot time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time, s.
    pub t: f64,
    /// eq. 40: relative RMS error of p over the fluid particles.
    pub l_error: f64,
    /// eq. 41: largest absolute error of p, Pa.
    pub m_error: f64,
    /// Fluid particle positions, m (when `output.fields`).
    pub x: Option<Vec<f64>>,
    /// Sound pressure at those particles, Pa (when `output.fields`).
    pub p: Option<Vec<f64>>,
    /// Exact sound pressure there, Pa (when `output.fields`).
    pub p_exact: Option<Vec<f64>>,
    /// Acoustic energy of the fluid particles per unit cross-section,
    /// `sum_i V_i (p_i^2 / (2 rho0 c0^2) + rho0 v_i^2 / 2)`, J/m^2, with v taken at
    /// the same whole step as p.
    pub energy: f64,
}

/// What one run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// How it ended.
    pub status: Status,
    /// Steps planned to t_end.
    pub steps: u64,
    /// Steps taken.
    pub steps_done: u64,
    /// Time step, s.
    pub dt: f64,
    /// Fluid particles.
    pub particles: usize,
    /// Virtual particles (both ends).
    pub virtual_particles: usize,
    /// Smoothing length, m.
    pub h: f64,
    /// Snapshots reached, in time order.
    pub snapshots: Vec<Snapshot>,
    /// Times the Lagrangian run rebuilt kernel weights (rows rebuilt, summed).
    pub rows_rebuilt: u64,
    /// Acoustic energy at t = 0, J/m^2.
    pub energy0: f64,
}

/// The particle system of one run.
pub(crate) struct System<'s> {
    scene: &'s ValidScene,
    pub(crate) kernel: CubicSpline,
    exact: Exact,
    wave: FreeWave,
    /// All particles: left virtual layers, fluid, right virtual layers.
    pub(crate) x: Vec<f64>,
    pub(crate) p: Vec<f64>,
    pub(crate) v: Vec<f64>,
    pub(crate) vol: Vec<f64>,
    /// Index of the first fluid particle and fluid count.
    pub(crate) first: usize,
    pub(crate) n: usize,
    /// Operator for the pressure gradient and for the velocity divergence (the same
    /// matrix for CSPM).
    pub(crate) grad: Banded,
    div: Option<Banded>,
    left: End,
    right: End,
    lagrangian: bool,
    /// Lagrangian: each row's neighbour offsets `x_{i+k} - x_i` when its weights
    /// were last built, column-major like the operator's coefficients.
    built_offsets: Vec<f64>,
    /// Scratch: which rows are stale (1) or not (0).
    stale: Vec<u8>,
    rows_rebuilt: u64,
    /// Lagrangian with weight reuse: what each row's weights are (see [`RowKinds`]).
    kinds: Option<RowKinds>,
    pub(crate) rho0: f64,
    pub(crate) c2: f64,
    pub(crate) dt: f64,
    pub(crate) skips: Skips,
}

/// A row whose weights come from its particles' own offsets: 2K+1 per-row weights.
const GENERAL: u8 = 0;
/// A CSPM row whose offsets are, within the reuse tolerance, symmetric (`-s_k`,
/// `+s_k`): its weights are built from those offsets, so the row is antisymmetric
/// and K per-row weights do. Not SPH: its gradient of a constant is
/// `sum_j grad_i W_ij`, which the asymmetry alone makes nonzero and an error of
/// order `asymmetry / dx` times `wavelength / dx` (measured: 1e-2 relative in
/// l_error at dx 0.08); CSPM's rows sum to zero whatever the offsets.
const ODD: u8 = 1;
/// A row whose offsets are, within the reuse tolerance, the lattice's: the constant
/// stencil, with no weight loads at all.
const LATTICE: u8 = 2;

/// Lagrangian runs with weight reuse build each row's weights from offsets within
/// the reuse tolerance of its particles' (the invariant reuse already keeps), and
/// pick those offsets to make the row cheap: the lattice's where they are close
/// enough, else (CSPM) a symmetric set where the offsets are nearly symmetric (a
/// smooth strain: a linear-acoustic pulse leaves rows symmetric to ~1.4e-7 dx, the
/// median at dx 0.04), else the offsets themselves. Row blocks then take the cheapest stencil all their rows
/// allow, so only disordered rows pay for 2K+1 weights.
struct RowKinds {
    /// `c_1..=c_K` of a lattice row (the same for every operator, [`odd_weights`]).
    lattice: Vec<f64>,
    /// [`GENERAL`], [`ODD`] or [`LATTICE`] per row (bytes: a block's kind is one
    /// vectorised min).
    kind: Vec<u8>,
    /// The least kind of each tile of [`TILE`] rows, kept up to date by every
    /// rebuild: a step reads a byte per tile, never the rows' kinds.
    tile: Vec<u8>,
    /// Scratch for one row: offsets, symmetric offsets, weights.
    offsets: Vec<f64>,
    sym: Vec<f64>,
    weights: Vec<f64>,
}

/// Rows per tile of [`RowKinds`]: short enough that a few disordered rows cost
/// little, long enough that a call per tile does not show.
const TILE: usize = 64;

impl RowKinds {
    /// Brings the tiles over `rows` up to date.
    fn retile(&mut self, rows: std::ops::Range<usize>) {
        if rows.is_empty() {
            return;
        }
        for t in rows.start / TILE..=(rows.end - 1) / TILE {
            let end = ((t + 1) * TILE).min(self.kind.len());
            self.tile[t] = self.kind[t * TILE..end]
                .iter()
                .copied()
                .min()
                .unwrap_or(GENERAL);
        }
    }
}

/// `out += alpha A f` over `rows`, each stretch of equal tiles with the cheapest
/// stencil all its rows allow.
fn apply_rows(
    op: &Banded,
    kinds: Option<&RowKinds>,
    f: &[f64],
    alpha: f64,
    out: &mut [f64],
    rows: std::ops::Range<usize>,
) {
    let Some(k) = kinds else {
        return op.apply_add_weights(f, alpha, out, rows);
    };
    let mut i = rows.start;
    while i < rows.end {
        let kind = k.tile[i / TILE];
        let mut e = ((i / TILE + 1) * TILE).min(rows.end);
        while e < rows.end && k.tile[e / TILE] == kind {
            e = (e + TILE).min(rows.end);
        }
        match kind {
            LATTICE => op.apply_add_stencil(&k.lattice, f, alpha, out, i..e),
            ODD => op.apply_add_odd_rows(f, alpha, out, i..e),
            _ => op.apply_add_weights(f, alpha, out, i..e),
        }
        i = e;
    }
}

impl<'s> System<'s> {
    fn new(scene: &'s ValidScene) -> Self {
        let s = scene.scene();
        let dx = scene.dx();
        let kernel = CubicSpline::new(scene.h());
        let lagrangian = s.numerics.kinematics == Kinematics::Lagrangian;
        // Jittered neighbours can be 2 * jitter * dx closer than dx.
        let squeeze = 2.0 * s.numerics.jitter + if lagrangian { LAGRANGIAN_SQUEEZE } else { 0.0 };
        let min_gap = dx * (1.0 - squeeze);
        let half = half_bandwidth(kernel.support(), min_gap);
        let n = scene.particles();
        let first = half;
        let total = n + 2 * half;
        let mut x = vec![0.0; total];
        for i in 0..n {
            x[first + i] = s.domain.x_min + i as f64 * dx;
        }
        // The boundary particles sit on the walls exactly (dx divides the domain).
        x[first + n - 1] = s.domain.x_max;
        if s.numerics.jitter > 0.0 {
            use rand_core::{Rng, SeedableRng};
            let mut rng = rand_xorshift::XorShiftRng::seed_from_u64(s.numerics.seed);
            for xi in &mut x[first + 1..first + n - 1] {
                // 53 random bits to a uniform number in [-1, 1).
                let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
                *xi += s.numerics.jitter * dx * u;
            }
        }
        let left = End::new(Side::Left, &s.boundary.left, scene, first, half);
        let right = End::new(Side::Right, &s.boundary.right, scene, first + n - 1, half);
        left.place_lattice(&mut x, dx);
        right.place_lattice(&mut x, dx);
        if left.mirrors() {
            left.mirror_positions(&mut x);
        }
        if right.mirrors() {
            right.mirror_positions(&mut x);
        }
        let mut vol = vec![dx; total];
        if s.numerics.method == Method::CspmAdjoint {
            // The adjoint is a consistent derivative only with the particles' own
            // volumes: half the distance between their neighbours.
            for j in 1..total - 1 {
                vol[j] = 0.5 * (x[j + 1] - x[j - 1]);
            }
        }
        let skips = s.numerics.skip.resolve();
        let (grad, div) = build_operators(
            s.numerics.method,
            &kernel,
            &x,
            &vol,
            half,
            first,
            n,
            skips.uniform_stencil && !lagrangian,
        );
        let exact = Exact::of(scene);
        let wave = *exact.free_wave();
        // The adjoint's rows depend on its neighbours' gradient rows and on
        // volumes: it keeps per-row weights everywhere.
        let s_method = s.numerics.method;
        let kinds =
            (lagrangian && skips.weight_reuse && s_method != Method::CspmAdjoint).then(|| {
                let mut lattice = vec![0.0; half];
                let offsets: Vec<f64> = (1..=half).map(|k| k as f64 * dx).collect();
                odd_weights(odd_op(s_method), &kernel, &offsets, dx, &mut lattice);
                RowKinds {
                    lattice,
                    kind: vec![GENERAL; n],
                    tile: vec![GENERAL; n.div_ceil(TILE)],
                    offsets: vec![0.0; 2 * half + 1],
                    sym: vec![0.0; half],
                    weights: vec![0.0; half],
                }
            });
        let mut sys = Self {
            kinds,
            scene,
            kernel,
            wave,
            built_offsets: if lagrangian {
                let mut o = vec![0.0; (2 * half + 1) * n];
                record_offsets(&mut o, &x, first, n, half, 0..n);
                o
            } else {
                Vec::new()
            },
            p: x.iter().map(|&x| exact.p(x, 0.0)).collect(),
            v: x.iter().map(|&x| exact.v(x, 0.0)).collect(),
            exact,
            x,
            vol,
            first,
            n,
            grad,
            div,
            left,
            right,
            lagrangian,
            rows_rebuilt: 0,
            stale: Vec::new(),
            rho0: s.medium.rho0,
            c2: s.medium.c0 * s.medium.c0,
            dt: scene.dt(),
            skips,
        };
        if sys.kinds.is_some() {
            // The rows are freshly built; this picks their kinds (not a rebuild).
            sys.build_rows(0..n);
        }
        sys
    }

    fn div(&self) -> &Banded {
        self.div.as_ref().unwrap_or(&self.grad)
    }

    fn fluid(&self) -> std::ops::Range<usize> {
        self.first..self.first + self.n
    }

    /// Sets the virtual particles of `field` at time t on both ends.
    pub(crate) fn bound(&mut self, field: Field, t: f64) {
        self.ends(Stage::Step, field, t);
    }

    /// Sets the virtual particles of `field` at t = 0 (see [`End::apply_at`]).
    fn initial(&mut self, field: Field, t: f64) {
        self.ends(Stage::Initial, field, t);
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
        for end in [&mut self.left, &mut self.right] {
            end.apply_at(stage, field, f, p, &self.x, t, &self.wave);
        }
    }

    /// Lagrangian drift `x += dt v` for every particle, mirrored virtual positions,
    /// then a rebuild of the rows whose weights are stale. A row's weights depend
    /// only on the offsets `x_j - x_i` to its neighbours, so a row is stale once any
    /// offset has changed by more than the reuse tolerance since it was built: a
    /// pulse that carries a neighbourhood along without straining it costs nothing.
    fn drift(&mut self, step: u64, rows: std::ops::Range<usize>) -> Result<(), String> {
        let dt = self.dt;
        let (first, n) = (self.first, self.n);
        let (lo, hi) = (rows.start, rows.end.min(n));
        // The virtual particles and the active rows: a quiet particle's dt v is
        // below the rounding of its position.
        for r in [0..first, first + lo..first + hi, first + n..self.x.len()] {
            for (x, v) in self.x[r.clone()].iter_mut().zip(&self.v[r]) {
                *x += dt * v;
            }
        }
        if self.left.mirrors() {
            self.left.mirror_positions(&mut self.x);
        }
        if self.right.mirrors() {
            self.right.mirror_positions(&mut self.x);
        }
        let s = self.scene.scene();
        // Without reuse every row counts as stale: all rebuilt every step.
        let reuse = self.skips.weight_reuse;
        if reuse && step % REUSE_CHECK_EVERY != 0 {
            return Ok(());
        }
        let tol = if reuse {
            s.numerics.reuse_tolerance * self.scene.dx()
        } else {
            -1.0
        };
        let half = self.grad.half();
        // Staleness of the active rows column by column (vectorises), then rows to
        // ranges.
        let stale = &mut self.stale;
        stale.clear();
        stale.resize(n, 0);
        let base = &self.x[first + lo..first + hi];
        for k in 0..=2 * half {
            if k == half {
                continue;
            }
            let nb = &self.x[first + lo + k - half..first + hi + k - half];
            let built = &self.built_offsets[k * n + lo..k * n + hi];
            for (((st, xn), xb), o) in stale[lo..hi].iter_mut().zip(nb).zip(base).zip(built) {
                *st |= u8::from(((xn - xb) - o).abs() > tol);
            }
        }
        // Row ranges [a, b) to rebuild: runs of stale rows, clean tiles skipped
        // with one vectorised search each.
        let mut dirty: Vec<(usize, usize)> = Vec::new();
        let stale = &self.stale;
        let mut i = lo;
        while i < hi {
            let tile_end = ((i / TILE + 1) * TILE).min(hi);
            if !stale[i..tile_end].contains(&1) {
                i = tile_end;
                continue;
            }
            while i < tile_end {
                if stale[i] == 0 {
                    i += 1;
                    continue;
                }
                let a = i;
                while i < hi && stale[i] == 1 {
                    i += 1;
                }
                dirty.push((a, i));
            }
        }
        if dirty.is_empty() {
            return Ok(());
        }
        let support = self.kernel.support();
        for (a, b) in dirty {
            // Two particles can only cross where offsets changed by dx or more,
            // inside stale rows: only their neighbourhoods need looking at.
            let around = &self.x[self.first + a - half..self.first + b + half];
            if around.windows(2).any(|w| !(w[1] > w[0])) {
                return Err("particles crossed".into());
            }
            // A particle outside the band must stay outside the support.
            for g in self.first + a..self.first + b {
                let right_ok = self
                    .x
                    .get(g + half + 1)
                    .is_none_or(|&xr| xr - self.x[g] >= support);
                let left_ok = g < half + 1 || self.x[g] - self.x[g - half - 1] >= support;
                if !(right_ok && left_ok) {
                    return Err("particles compressed beyond the neighbour band".into());
                }
            }
            self.rows_rebuilt += self.build_rows(a..b);
        }
        Ok(())
    }

    /// Weights of `rows` from the particles' own offsets, and those offsets.
    fn build_from_positions(&mut self, rows: std::ops::Range<usize>) {
        let method = self.scene.scene().numerics.method;
        let (half, n, first) = (self.grad.half(), self.n, self.first);
        rebuild(
            method,
            &self.kernel,
            &self.x,
            &self.vol,
            &mut self.grad,
            self.div.as_mut(),
            rows.clone(),
        );
        record_offsets(&mut self.built_offsets, &self.x, first, n, half, rows);
    }

    /// Rebuilds the weights of `rows` from the current positions and records the
    /// offsets they were built from; returns the number of rows. With row kinds,
    /// the offsets each row is built from are chosen within the reuse tolerance of
    /// its particles' (see [`RowKinds`]).
    fn build_rows(&mut self, rows: std::ops::Range<usize>) -> u64 {
        let count = rows.len() as u64;
        let s = self.scene.scene();
        let (method, half, n, first) = (s.numerics.method, self.grad.half(), self.n, self.first);
        let Some(mut kinds) = self.kinds.take() else {
            self.build_from_positions(rows);
            return count;
        };
        let dx = self.scene.dx();
        let tol = s.numerics.reuse_tolerance * dx;
        let op = odd_op(method);
        let rows_all = rows.clone();
        for i in rows {
            let g = first + i;
            let RowKinds {
                lattice,
                offsets: o,
                sym,
                weights: c,
                ..
            } = &mut kinds;
            for (k, ok) in o.iter_mut().enumerate() {
                *ok = self.x[g + k - half] - self.x[g];
            }
            let kind = if o
                .iter()
                .enumerate()
                .all(|(k, ok)| (ok - (k as f64 - half as f64) * dx).abs() <= tol)
            {
                LATTICE
            } else if method == Method::Cspm
                && (1..=half)
                    .all(|k| (o[half + k] + o[half - k]).abs() <= 2.0 * SYMMETRIC_SHARE * tol)
                && self.vol[g - half..=g + half]
                    .iter()
                    .all(|&v| v == self.vol[g])
            {
                ODD
            } else {
                GENERAL
            };
            match kind {
                GENERAL => self.build_from_positions(i..i + 1),
                _ => {
                    let c: &[f64] = if kind == LATTICE {
                        for k in 1..=half {
                            sym[k - 1] = k as f64 * dx;
                        }
                        lattice
                    } else {
                        for k in 1..=half {
                            // Ahead of the particles by what the share leaves: the
                            // row then lasts until its offsets have moved past the
                            // built ones by the whole tolerance.
                            let asym = 0.5 * (o[half + k] + o[half - k]).abs();
                            let rate = self.v[g + k] - self.v[g - k];
                            let lead = if rate == 0.0 {
                                0.0
                            } else {
                                (SYMMETRIC_SHARE * tol - asym).max(0.0).copysign(rate)
                            };
                            sym[k - 1] = 0.5 * (o[half + k] - o[half - k]) + lead;
                        }
                        odd_weights(op, &self.kernel, sym, self.vol[g], c);
                        c
                    };
                    self.grad.set_row(i, c);
                    if let Some(d) = self.div.as_mut() {
                        d.set_row(i, c);
                    }
                    self.built_offsets[half * n + i] = 0.0;
                    for k in 1..=half {
                        self.built_offsets[(half + k) * n + i] = sym[k - 1];
                        self.built_offsets[(half - k) * n + i] = -sym[k - 1];
                    }
                }
            }
            kinds.kind[i] = kind;
        }
        kinds.retile(rows_all);
        self.kinds = Some(kinds);
        count
    }

    /// Whether the interleaved constant-stencil step applies.
    fn can_fuse(&self) -> bool {
        let k = self.grad.half();
        self.skips.uniform_stencil
            && !self.lagrangian
            && self.grad.has_fast_rows()
            && self.div().has_fast_rows()
            && self.div().half() == k
    }

    /// One staggered step over the active rows `lo..hi` with both operators applied
    /// block by block: p of a block, then v of the block K rows behind it, whose
    /// pressures are all new by then. The ends get their p rule as soon as their
    /// rows are final, before the v rows that read the virtual pressures.
    fn fused_step(&mut self, t1: f64, rows: std::ops::Range<usize>) {
        let k = self.grad.half();
        let (a, b) = (-self.dt * self.rho0 * self.c2, -self.dt / self.rho0);
        let (lo, hi) = (rows.start, rows.end);
        let div = self.div.as_ref().unwrap_or(&self.grad);
        let grad = &self.grad;
        let (p, v) = (&mut self.p, &mut self.v);
        if hi - lo >= PARALLEL_MIN_ROWS && rayon::current_num_threads() > 1 {
            // Two passes, each row computed exactly as in the serial path: results
            // are bit-for-bit the same whatever the pool size.
            use rayon::prelude::*;
            let g = self.first;
            p[g + lo..g + hi]
                .par_chunks_mut(PARALLEL_CHUNK)
                .enumerate()
                .for_each(|(c, out)| {
                    div.apply_add_rows_into(v, a, out, lo + c * PARALLEL_CHUNK);
                });
            self.left.apply(Field::P, p, None, &self.x, t1, &self.wave);
            self.right.apply(Field::P, p, None, &self.x, t1, &self.wave);
            let p = &*p;
            v[g + lo..g + hi]
                .par_chunks_mut(PARALLEL_CHUNK)
                .enumerate()
                .for_each(|(c, out)| {
                    grad.apply_add_rows_into(p, b, out, lo + c * PARALLEL_CHUNK);
                });
            return;
        }
        if hi - lo < 3 * k {
            div.apply_add_rows(v, a, p, lo..hi);
            self.left.apply(Field::P, p, None, &self.x, t1, &self.wave);
            self.right.apply(Field::P, p, None, &self.x, t1, &self.wave);
            grad.apply_add_rows(p, b, v, lo..hi);
            return;
        }
        div.apply_add_rows(v, a, p, lo..lo + 2 * k);
        self.left.apply(Field::P, p, None, &self.x, t1, &self.wave);
        grad.apply_add_rows(p, b, v, lo..lo + k);
        let mut i = lo + 2 * k;
        while i < hi {
            let e = (i + BLOCK).min(hi);
            div.apply_add_rows(v, a, p, i..e);
            grad.apply_add_rows(p, b, v, i - k..e - k);
            i = e;
        }
        self.right.apply(Field::P, p, None, &self.x, t1, &self.wave);
        grad.apply_add_rows(p, b, v, hi - k..hi);
    }

    /// One staggered step with per-row weights, v first: `v^{n+1/2}` from `p^n`,
    /// then `p^{n+1}` from `v^{n+1/2}`, both with the operators at `x^n`, block by
    /// block (p of a block trails v by K rows, so its velocities are all new). The
    /// ends get their v rule once their rows are final and before the p rows that
    /// read the virtual velocities, their p rule at the end.
    fn vp_step(&mut self, t_half: f64, t1: f64, rows: std::ops::Range<usize>) {
        let System {
            p,
            v,
            x,
            wave,
            grad,
            div,
            left,
            right,
            n,
            dt,
            rho0,
            c2,
            kinds,
            skips,
            ..
        } = self;
        let k = grad.half();
        let (lo, hi) = (rows.start, rows.end.min(*n));
        let (a, b) = (-*dt * *rho0 * *c2, -*dt / *rho0);
        let fast = kinds.as_ref().filter(|_| skips.uniform_stencil);
        let div = div.as_ref().unwrap_or(grad);
        let grad_rows = |p: &[f64], v: &mut [f64], r| apply_rows(grad, fast, p, b, v, r);
        let div_rows = |v: &[f64], p: &mut [f64], r| apply_rows(div, fast, v, a, p, r);
        // Rows outside lo..hi are quiet and stay as they are, so the end rules may
        // read them at any point.
        if hi < lo + 3 * k + 1 {
            grad_rows(p, v, lo..hi);
            left.apply(Field::V, v, Some(p), x, t_half, wave);
            right.apply(Field::V, v, Some(p), x, t_half, wave);
            div_rows(v, p, lo..hi);
        } else {
            grad_rows(p, v, lo..lo + 2 * k);
            left.apply(Field::V, v, Some(p), x, t_half, wave);
            div_rows(v, p, lo..lo + k);
            let mut i = lo + 2 * k;
            while i < hi {
                let e = (i + BLOCK).min(hi);
                grad_rows(p, v, i..e);
                div_rows(v, p, i - k..e - k);
                i = e;
            }
            right.apply(Field::V, v, Some(p), x, t_half, wave);
            div_rows(v, p, hi - k..hi);
        }
        left.apply(Field::P, p, None, x, t1, wave);
        right.apply(Field::P, p, None, x, t1, wave);
    }

    /// Rows that need updating over the next `CHECK_EVERY` steps: those within the
    /// stencil's reach (2K rows a step) of any particle, fluid or virtual, that is
    /// not quiet.
    fn active_rows(&self, amplitude: f64) -> std::ops::Range<usize> {
        let thr = QUIET * amplitude;
        let zv = self.rho0 * self.c2.sqrt();
        let loud = |j: &usize| self.p[*j].abs() > thr || zv * self.v[*j].abs() > thr;
        let total = self.x.len();
        let (Some(first_loud), Some(last_loud)) =
            ((0..total).find(loud), (0..total).rev().find(loud))
        else {
            return 0..0;
        };
        let reach = 2 * self.grad.half() * CHECK_EVERY as usize;
        let lo = first_loud.saturating_sub(reach).saturating_sub(self.first);
        let hi = (last_loud + reach + 1)
            .saturating_sub(self.first)
            .min(self.n);
        lo..hi.max(lo)
    }

    /// Staggered form: v at the whole step of p, from the v half a step `ahead`
    /// (`v^{n+1/2} + dt/(2 rho0) Gp^n`) or behind (`v^{n-1/2} - dt/(2 rho0) Gp^n`).
    fn whole_step_v(&self, ahead: bool) -> Vec<f64> {
        let mut v = self.v.clone();
        let half = if ahead { 0.5 } else { -0.5 };
        self.grad
            .apply_add(&self.p, half * self.dt / self.rho0, &mut v);
        v
    }

    /// Acoustic energy of the fluid particles, J/m^2.
    fn energy(&self, p: &[f64], v: &[f64]) -> f64 {
        let fl = self.fluid();
        let (kp, kv) = (0.5 / (self.rho0 * self.c2), 0.5 * self.rho0);
        p[fl.clone()]
            .iter()
            .zip(&v[fl.clone()])
            .zip(&self.vol[fl])
            .map(|((p, v), vol)| vol * (kp * p * p + kv * v * v))
            .sum()
    }

    fn snapshot(&self, p: &[f64], v: &[f64], t: f64, fields: bool) -> Snapshot {
        let energy = self.energy(p, v);
        let fl = self.fluid();
        let x = &self.x[fl.clone()];
        let p = &p[fl];
        let exact: Vec<f64> = x.iter().map(|&x| self.exact.p(x, t)).collect();
        Snapshot {
            energy,
            t,
            l_error: l_error(p, &exact),
            m_error: m_error(p, &exact),
            x: fields.then(|| x.to_vec()),
            p: fields.then(|| p.to_vec()),
            p_exact: fields.then_some(exact),
        }
    }

    /// `(sum_i p_i^2, sum_i (p_{i+1} - 2 p_i + p_{i-1})^2)` over the fluid particles
    /// (the second differences reach one particle beyond the ends), for the blow-up
    /// watch.
    fn roughness(&self) -> (f64, f64) {
        let fl = self.fluid();
        let p = &self.p[fl.start - 1..fl.end + 1];
        let square: f64 = p[1..p.len() - 1].iter().map(|p| p * p).sum();
        let rough: f64 = p
            .windows(3)
            .map(|w| {
                let d = w[2] - 2.0 * w[1] + w[0];
                d * d
            })
            .sum();
        (square, rough)
    }

    /// Largest |p| over the fluid, or None when any value is not finite.
    fn max_abs_p(&self) -> Option<f64> {
        let mut m = 0.0f64;
        let mut finite = true;
        for &p in &self.p[self.fluid()] {
            finite &= p.is_finite();
            m = m.max(p.abs());
        }
        finite.then_some(m)
    }
}

/// The operator whose antisymmetric rows both of `method`'s operators share.
fn odd_op(method: Method) -> Operator {
    match method {
        Method::Cspm => Operator::Cspm,
        // The adjoint never takes odd rows (see `System::new`); sph-printed is
        // never Lagrangian (`ValidScene::new`).
        Method::Sph | Method::SphPrinted | Method::CspmAdjoint => Operator::SphGradient,
    }
}

/// Stores the neighbour offsets of `rows` (see `System::built_offsets`).
fn record_offsets(
    out: &mut [f64],
    x: &[f64],
    first: usize,
    n: usize,
    half: usize,
    rows: std::ops::Range<usize>,
) {
    for i in rows {
        let g = first + i;
        for k in 0..=2 * half {
            out[k * n + i] = x[g + k - half] - x[g];
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn build_operators(
    method: Method,
    kernel: &CubicSpline,
    x: &[f64],
    vol: &[f64],
    half: usize,
    first: usize,
    n: usize,
    uniform: bool,
) -> (Banded, Option<Banded>) {
    let mut grad = Banded::zeros(half, first, n);
    let mut div = match method {
        Method::Cspm => None,
        Method::Sph | Method::SphPrinted | Method::CspmAdjoint => {
            Some(Banded::zeros(half, first, n))
        }
    };
    rebuild(method, kernel, x, vol, &mut grad, div.as_mut(), 0..n);
    if uniform {
        grad.detect_uniform();
        if let Some(d) = div.as_mut() {
            d.detect_uniform();
        }
    }
    (grad, div)
}

fn rebuild(
    method: Method,
    kernel: &CubicSpline,
    x: &[f64],
    vol: &[f64],
    grad: &mut Banded,
    div: Option<&mut Banded>,
    rows: std::ops::Range<usize>,
) {
    match method {
        Method::Cspm => grad.build(Operator::Cspm, kernel, x, vol, rows),
        Method::CspmAdjoint => {
            grad.build(Operator::Cspm, kernel, x, vol, rows.clone());
            // Row i of the adjoint reads rows i-K..=i+K of the gradient.
            let k = grad.half();
            let wider = rows.start.saturating_sub(k)..(rows.end + k).min(grad.rows());
            div.expect("cspm-adjoint has a divergence operator")
                .build_negative_adjoint(grad, vol, wider);
        }
        // sph-printed's step builds its own operator (`printed`); the linear ones
        // serve the active region's reach and the checks of the shared loop.
        Method::Sph | Method::SphPrinted => {
            grad.build(Operator::SphGradient, kernel, x, vol, rows.clone());
            div.expect("sph has a divergence operator").build(
                Operator::SphDivergence,
                kernel,
                x,
                vol,
                rows,
            );
        }
    }
}

/// Watches a run for blow-up, by three signs (any one is a divergence):
///
/// - a value that is not finite, or |p| beyond [`BLOWUP_FACTOR`] times the pulse
///   amplitude (a blow-up already under way);
/// - acoustic energy beyond [`ENERGY_FACTOR`] times the most the scene holds (the
///   larger of the initial energy and the free pulse's: nothing in these scenes
///   adds energy), which needs no exact solution;
/// - sustained growth of the grid-scale content: the roughness
///   `R = sum_i (p_{i+1} - 2 p_i + p_{i-1})^2` over the largest `sum_i p_i^2` seen
///   so far, sampled [`GROWTH_SAMPLES`] times per window of an eighth of the
///   run, rising at every sample of the last [`GROWTH_WINDOWS`] windows, by more
///   than [`GROWTH_FACTOR`] in each, at a steady rate (the fastest window at most
///   [`GROWTH_STEADY`] times the slowest, in log). A stable linear scheme keeps
///   each mode's amplitude, so the ratio stays near its start (`(k dx)^4` for a
///   resolved wave) whatever the pulse does; the modes that go unstable in
///   particle methods (a wavelength of 2-3 dx, measured) raise it exponentially,
///   at one rate, long before they reach the amplitude bound. Grid-scale content
///   made by a pulse (a literal wall reading: 20,000-fold in 0.2 s as the pulse
///   arrives, then flat; disordered particles: 30-fold over a run, ever slower)
///   rises at a changing rate, and a ratio growing as a power of time up to t^2
///   cannot keep one. Normalising by the largest energy seen keeps a pulse that
///   leaves the domain from looking like growth.
struct Watch {
    bound: f64,
    energy_bound: f64,
    last: f64,
    last_step: u64,
    /// Steps between roughness samples (a multiple of [`CHECK_EVERY`]).
    every: u64,
    /// The last `GROWTH_WINDOWS * GROWTH_SAMPLES + 1` roughness ratios, oldest first.
    rough: std::collections::VecDeque<f64>,
    /// Largest `sum p^2` over the fluid seen so far.
    peak_square: f64,
}

/// Pressure beyond this many times the initial amplitude means blow-up: walls can
/// at most double a pulse, nothing physical in these scenes gets near it.
const BLOWUP_FACTOR: f64 = 100.0;
/// Energy beyond this many times the most the scene holds means blow-up (twice
/// the amplitude everywhere).
const ENERGY_FACTOR: f64 = 4.0;
/// Roughness samples the watch keeps.
const SAMPLES_KEPT: usize = GROWTH_WINDOWS * GROWTH_SAMPLES + 1;
/// Roughness samples per window.
const GROWTH_SAMPLES: usize = 8;
/// Consecutive windows of growth that make a divergence.
const GROWTH_WINDOWS: usize = 3;
/// Growth of the roughness ratio in each window (1.4x in amplitude).
const GROWTH_FACTOR: f64 = 2.0;
/// Fastest over slowest window's log-growth that still counts as one rate. With
/// the factor of 2, a ratio growing as t^2 from its start cannot pass (at best
/// 1.34, measured over its possible starts), an exponential always does.
const GROWTH_STEADY: f64 = 1.3;

impl Watch {
    fn new(steps: u64, amplitude: f64, energy_ref: f64) -> Self {
        // The growth window is an eighth of the run, between 256 and 16384 steps:
        // a mode that does not double its ratio in an eighth of the run cannot
        // grow more than about 2.8-fold in amplitude in the three windows left.
        let window = (steps / 8).clamp(256, 16_384);
        let every = (window / GROWTH_SAMPLES as u64 / CHECK_EVERY).max(1) * CHECK_EVERY;
        Self {
            bound: BLOWUP_FACTOR * amplitude,
            energy_bound: ENERGY_FACTOR * energy_ref,
            last: amplitude,
            last_step: 0,
            every,
            rough: std::collections::VecDeque::with_capacity(SAMPLES_KEPT),
            peak_square: 0.0,
        }
    }

    fn growth(&self, m: f64, step: u64) -> f64 {
        (m / self.last.max(f64::MIN_POSITIVE)).powf(1.0 / (step - self.last_step).max(1) as f64)
    }

    fn check(&mut self, sys: &System, step: u64) -> Option<Status> {
        let t = step as f64 * sys.dt;
        let diverged = |growth_per_step: f64, reason: String| {
            Some(Status::Diverged {
                step,
                t,
                growth_per_step,
                reason,
            })
        };
        let Some(m) = sys.max_abs_p() else {
            return diverged(f64::INFINITY, "non-finite pressure".to_string());
        };
        if m > self.bound {
            return diverged(
                self.growth(m, step),
                format!(
                    "|p| reached {m:.3e} Pa, over the bound {:.3e} Pa",
                    self.bound
                ),
            );
        }
        let e = sys.energy(&sys.p, &sys.v);
        if !(e <= self.energy_bound) {
            return diverged(
                self.growth(m, step),
                format!(
                    "acoustic energy reached {e:.3e} J/m^2, over {ENERGY_FACTOR} times the \
                     most the scene holds ({:.3e} J/m^2)",
                    self.energy_bound / ENERGY_FACTOR
                ),
            );
        }
        if step % self.every == 0 {
            if let Some(st) = self.sample_roughness(sys, step, t) {
                return Some(st);
            }
        }
        self.last = m;
        self.last_step = step;
        None
    }

    fn sample_roughness(&mut self, sys: &System, step: u64, t: f64) -> Option<Status> {
        let (square, rough) = sys.roughness();
        self.peak_square = self.peak_square.max(square);
        if !(self.peak_square > 0.0) {
            return None;
        }
        if self.rough.len() == SAMPLES_KEPT {
            self.rough.pop_front();
        }
        self.rough.push_back(rough / self.peak_square);
        if self.rough.len() < SAMPLES_KEPT {
            return None;
        }
        let r = &self.rough;
        if !(r[0] > 0.0 && r.iter().zip(r.iter().skip(1)).all(|(a, b)| b > a)) {
            return None;
        }
        let logs: Vec<f64> = (0..GROWTH_WINDOWS)
            .map(|w| (r[(w + 1) * GROWTH_SAMPLES] / r[w * GROWTH_SAMPLES]).ln())
            .collect();
        let (slow, fast) = logs.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &l| {
            (lo.min(l), hi.max(l))
        });
        if !(slow > GROWTH_FACTOR.ln() && fast <= GROWTH_STEADY * slow) {
            return None;
        }
        let window = self.every * GROWTH_SAMPLES as u64;
        let (first, last) = (
            r[(GROWTH_WINDOWS - 1) * GROWTH_SAMPLES],
            r[SAMPLES_KEPT - 1],
        );
        Some(Status::Diverged {
            step,
            t,
            // The ratio is quadratic in the growing mode's amplitude.
            growth_per_step: (last / first).powf(0.5 / window as f64),
            reason: format!(
                "grid-scale content (roughness over energy) grew {:.1}-fold over the last \
                 {window} steps, at one rate for {GROWTH_WINDOWS} such windows: an \
                 unstable mode, now {:.2e} of the field",
                last / first,
                last.sqrt()
            ),
        })
    }
}

/// Energy of the whole free pulse, J/m^2: a travelling wave carries equal
/// potential and kinetic parts, `int p^2 / (rho0 c0^2) dx`.
/// The sum runs at the particle spacing, or at most [`ENERGY_SAMPLES`] points over
/// the envelope: a pulse that smooth is resolved many times over by them, and a
/// wide pulse (small k) costs no more than a narrow one.
fn free_pulse_energy(wave: &FreeWave, dx: f64, rho0: f64) -> f64 {
    let reach = wave.reach();
    let n = ((2.0 * reach / dx).ceil() as usize).clamp(1, ENERGY_SAMPLES);
    let step = 2.0 * reach / n as f64;
    let scale = step / (rho0 * wave.c0 * wave.c0);
    (0..=n)
        .map(|i| wave.p(wave.x0 - reach + i as f64 * step, 0.0).powi(2))
        .sum::<f64>()
        * scale
}

/// Most points the free pulse's energy is summed over (see [`free_pulse_energy`]).
const ENERGY_SAMPLES: usize = 1 << 16;

/// Runs a scene to t_end (or blow-up, or cancellation).
pub fn run(scene: &ValidScene, control: &Control) -> RunOutput {
    let mut sys = System::new(scene);
    let s = scene.scene();
    let steps = scene.steps();
    let dt = scene.dt();
    let fields = s.output.fields;
    let snaps = scene.snapshot_steps();
    let mut snapshots = Vec::with_capacity(snaps.len());
    let mut next_snap = 0;
    let amplitude = sys
        .max_abs_p()
        .unwrap_or(0.0)
        .max(sys.wave.p(sys.wave.x0, 0.0).abs());
    let energy0 = sys.energy(&sys.p, &sys.v);
    // An incident end may bring the whole pulse in later, so the energy scale is
    // the larger of the initial energy and the free pulse's own.
    let energy_ref = energy0.max(free_pulse_energy(&sys.wave, scene.dx(), sys.rho0));
    let mut watch = Watch::new(steps, amplitude, energy_ref);
    let (rho0, c2) = (sys.rho0, sys.c2);
    let liu = s.numerics.integrator == Integrator::LiuLeapfrog;

    // Boundary values at t = 0: the rules that follow the fluid set their virtual
    // particles; Mur ends keep the initial field they were given and start their
    // history from it (eq. 38 needs the previous level, which at t = 0 is none).
    sys.initial(Field::P, 0.0);
    sys.initial(Field::V, 0.0);
    // Its masses come from the initial density, virtual particles included.
    let mut printed = (s.numerics.method == Method::SphPrinted).then(|| Printed::new(&sys));
    let mut status = Status::Ok;
    let mut done = 0;
    if snaps.first() == Some(&0) {
        snapshots.push(sys.snapshot(&sys.p, &sys.v, 0.0, fields));
        next_snap = 1;
    }

    if !liu {
        // Half kick to v^{1/2}; Mur ends step their v from t = 0 by half a step.
        if let Some(pr) = printed.as_mut() {
            pr.half_kick(&mut sys);
        } else {
            sys.grad.apply_add(&sys.p, -0.5 * dt / rho0, &mut sys.v);
            sys.bound_half_step(Field::V, 0.5 * dt);
        }
        let fused = printed.is_none() && sys.can_fuse();
        let track_active = sys.skips.active_region;
        let mut active = if track_active {
            sys.active_rows(amplitude)
        } else {
            0..sys.n
        };
        for n in 0..steps {
            let t1 = (n + 1) as f64 * dt;
            // sph-printed advances p then v like the fused step.
            if fused || printed.is_some() {
                match printed.as_mut() {
                    Some(pr) => pr.step(&mut sys, t1, active.clone()),
                    None => sys.fused_step(t1, active.clone()),
                }
                sys.bound(Field::V, t1 + 0.5 * dt);
                done = n + 1;
                if track_active && done % CHECK_EVERY == 0 {
                    active = sys.active_rows(amplitude);
                }
                if let Some(st) = step_checks(&mut sys, &mut watch, done, steps, control) {
                    status = st;
                    break;
                }
                while next_snap < snaps.len() && snaps[next_snap] == done {
                    let v = match printed.as_mut() {
                        Some(pr) => pr.whole_step_v(&sys),
                        None => sys.whole_step_v(true),
                    };
                    snapshots.push(sys.snapshot(&sys.p, &v, t1, fields));
                    next_snap += 1;
                }
                continue;
            }
            // Per-row weights: each step advances v, then p (see `vp_step`); the
            // first only p, since the half kick already brought v to t_{1/2}.
            if n == 0 {
                let div = sys.div.as_ref().unwrap_or(&sys.grad);
                div.apply_add(&sys.v, -dt * rho0 * c2, &mut sys.p);
                sys.bound(Field::P, t1);
            } else {
                sys.vp_step(t1 - 0.5 * dt, t1, active.clone());
            }
            if sys.lagrangian {
                if let Err(reason) = sys.drift(n + 1, active.clone()) {
                    status = Status::Diverged {
                        step: n + 1,
                        t: t1,
                        growth_per_step: f64::NAN,
                        reason,
                    };
                    done = n + 1;
                    break;
                }
            }
            done = n + 1;
            if track_active && done % CHECK_EVERY == 0 {
                active = sys.active_rows(amplitude);
            }
            if let Some(st) = step_checks(&mut sys, &mut watch, done, steps, control) {
                status = st;
                break;
            }
            while next_snap < snaps.len() && snaps[next_snap] == done {
                snapshots.push(sys.snapshot(&sys.p, &sys.whole_step_v(false), t1, fields));
                next_snap += 1;
            }
        }
    } else {
        let total = sys.x.len();
        let (mut dp, mut dv) = (vec![0.0; total], vec![0.0; total]);
        let mut p_half = sys.p.clone();
        let mut v_half = sys.v.clone();
        for n in 0..steps {
            let t = n as f64 * dt;
            if n > 0 {
                // Predict p, v at t_n from the half step with the last rates.
                for i in sys.fluid() {
                    sys.p[i] = p_half[i] + 0.5 * dt * dp[i];
                    sys.v[i] = v_half[i] + 0.5 * dt * dv[i];
                }
                sys.bound(Field::P, t);
                sys.bound(Field::V, t);
            }
            dp.fill(0.0);
            dv.fill(0.0);
            sys.div().apply_add(&sys.v, -rho0 * c2, &mut dp);
            sys.grad.apply_add(&sys.p, -1.0 / rho0, &mut dv);
            let k = if n == 0 { 0.5 } else { 1.0 };
            let base_p = if n == 0 { &sys.p } else { &p_half };
            let base_v = if n == 0 { &sys.v } else { &v_half };
            let new_p: Vec<f64> = sys.fluid().map(|i| base_p[i] + k * dt * dp[i]).collect();
            let new_v: Vec<f64> = sys.fluid().map(|i| base_v[i] + k * dt * dv[i]).collect();
            let first = sys.first;
            p_half[first..first + sys.n].copy_from_slice(&new_p);
            v_half[first..first + sys.n].copy_from_slice(&new_v);
            if sys.lagrangian {
                // Liu's form drifts with the new half-step velocity.
                std::mem::swap(&mut sys.v, &mut v_half);
                let r = sys.drift(n + 1, 0..sys.n);
                std::mem::swap(&mut sys.v, &mut v_half);
                if let Err(reason) = r {
                    status = Status::Diverged {
                        step: n + 1,
                        t: t + dt,
                        growth_per_step: f64::NAN,
                        reason,
                    };
                    done = n + 1;
                    break;
                }
            }
            done = n + 1;
            // The snapshot at t_{n+1} wants the predicted whole-step pressure.
            let pending_snap = next_snap < snaps.len() && snaps[next_snap] == done;
            let check_now = done % CHECK_EVERY == 0 || done == steps || pending_snap;
            if check_now || done % CONTROL_EVERY == 0 {
                for i in sys.fluid() {
                    sys.p[i] = p_half[i] + 0.5 * dt * dp[i];
                }
            }
            if let Some(st) = step_checks(&mut sys, &mut watch, done, steps, control) {
                status = st;
                break;
            }
            while next_snap < snaps.len() && snaps[next_snap] == done {
                // Predicted whole-step v, as for p.
                let v: Vec<f64> = (0..total).map(|i| v_half[i] + 0.5 * dt * dv[i]).collect();
                snapshots.push(sys.snapshot(&sys.p, &v, done as f64 * dt, fields));
                next_snap += 1;
            }
        }
    }

    RunOutput {
        status,
        steps,
        steps_done: done,
        dt,
        particles: sys.n,
        virtual_particles: sys.x.len() - sys.n,
        h: scene.h(),
        snapshots,
        rows_rebuilt: sys.rows_rebuilt,
        energy0,
    }
}

/// Blow-up check, progress and cancellation at their intervals.
fn step_checks(
    sys: &mut System,
    watch: &mut Watch,
    done: u64,
    steps: u64,
    control: &Control,
) -> Option<Status> {
    if done % CHECK_EVERY == 0 || done == steps {
        if let Some(st) = watch.check(sys, done) {
            return Some(st);
        }
    }
    if done % CONTROL_EVERY == 0 || done == steps {
        if let Some(progress) = control.progress {
            progress(done, steps);
        }
        if control.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) && done < steps {
            return Some(Status::Cancelled { step: done });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{case, resolve, Limits};
    use serde_json::json;

    fn lagrangian(method: &str) -> ValidScene {
        // Table 1's spacing: at twice it the asymmetry of a strained row doubles
        // (relative to dx) and a tenth of the rows keep general weights.
        let sets = [
            ("numerics.dx", json!(0.04)),
            ("numerics.kinematics", json!("lagrangian")),
            ("numerics.method", json!(method)),
        ];
        let sets: Vec<(String, serde_json::Value)> = sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        resolve(case("pulse").unwrap().to_value(), &sets, &Limits::default()).unwrap()
    }

    /// The invariant weight reuse rests on, with the offsets the row kinds choose:
    /// right after a check every row's weights are built from offsets within the
    /// tolerance of its particles', and a lattice or odd row's weights are exactly
    /// those of its recorded offsets.
    #[test]
    fn row_kinds_keep_every_row_within_the_reuse_tolerance() {
        for method in ["cspm", "sph"] {
            let scene = lagrangian(method);
            let mut sys = System::new(&scene);
            let (dt, rho0) = (sys.dt, sys.rho0);
            sys.grad.apply_add(&sys.p, -0.5 * dt / rho0, &mut sys.v);
            let steps = 40 * REUSE_CHECK_EVERY;
            for n in 1..=steps {
                let t1 = n as f64 * dt;
                sys.vp_step(t1 - 0.5 * dt, t1, 0..sys.n);
                sys.drift(n, 0..sys.n).unwrap();
            }
            let s = scene.scene();
            let tol = s.numerics.reuse_tolerance * scene.dx();
            let (half, n, first) = (sys.grad.half(), sys.n, sys.first);
            let kinds = sys.kinds.as_ref().expect("row kinds with weight reuse");
            let mut odd = 0;
            for i in 0..n {
                let g = first + i;
                for k in 0..=2 * half {
                    let now = sys.x[g + k - half] - sys.x[g];
                    let built = sys.built_offsets[k * n + i];
                    assert!((now - built).abs() <= tol, "{method} row {i} k {k}");
                }
                if kinds.kind[i] == GENERAL {
                    continue;
                }
                odd += usize::from(kinds.kind[i] == ODD);
                let sym: Vec<f64> = (1..=half)
                    .map(|k| sys.built_offsets[(half + k) * n + i])
                    .collect();
                let mut c = vec![0.0; half];
                odd_weights(
                    odd_op(s.numerics.method),
                    &sys.kernel,
                    &sym,
                    sys.vol[g],
                    &mut c,
                );
                for op in [Some(&sys.grad), sys.div.as_ref()].into_iter().flatten() {
                    assert_eq!(op.coef(i, 0), 0.0);
                    for k in 1..=half {
                        let scale = c.iter().fold(0.0f64, |m, c| m.max(c.abs()));
                        assert!((op.coef(i, k as isize) - c[k - 1]).abs() <= 1e-13 * scale);
                        assert_eq!(op.coef(i, -(k as isize)), -op.coef(i, k as isize));
                    }
                }
            }
            // The pulse strains CSPM's rows (odd ones) without disordering them;
            // SPH's strained rows keep their own weights.
            let general = kinds.kind.iter().filter(|&&c| c == GENERAL).count();
            if method == "cspm" {
                assert!(odd > n / 10, "{method}: {odd} odd rows of {n}");
                assert!(general < n / 100, "{method}: {general} general rows of {n}");
            } else {
                assert_eq!(odd, 0);
                assert!(general > n / 10, "{method}: {general} general rows of {n}");
            }
            // Tiles are the least kind of their rows.
            for (t, &kind) in kinds.tile.iter().enumerate() {
                let rows = &kinds.kind[t * TILE..((t + 1) * TILE).min(n)];
                assert_eq!(kind, *rows.iter().min().unwrap());
            }
        }
    }
}
