//! Meshfree first-derivative operators as banded matrices over the sorted 1D
//! particle array.
//!
//! In 1D particles keep their order, so the neighbours of particle `i` within the
//! support 2h are a contiguous index window `i-K..=i+K`. Every operator here is
//! stored as `2K+1` coefficient columns over the rows it updates (structure of
//! arrays), so applying it is a fixed-width stencil over plain slices that the
//! compiler unrolls and vectorises. Coefficients are built once per run for fixed
//! particles and rebuilt only when particles have moved (see `run`).
//!
//! All operators use `grad_i W_ij = dW(x_i - x_j)/dx_i` (see `kernel`) and the
//! volume `V_j = m_j / rho0 = dx` of the linearised equations.
//!
//! - CSPM (eq. 29): `f'_i = sum_j V_j (f_j - f_i) grad_i W_ij / sum_j V_j (x_j - x_i) grad_i W_ij`.
//!   Exact for linear f on any particle distribution; the convention cancels.
//! - SPH gradient (eq. 19 linearised): `sum_j V_j (f_i + f_j) grad_i W_ij`.
//! - SPH divergence (eq. 17 with the sign corrected): `sum_j V_j (f_j - f_i) grad_i W_ij`.
//!   The paper prints `Drho_i/Dt = -sum_j m_j v_ij grad_i W_ij`; under this
//!   convention `sum_j V_j (x_j - x_i) grad_i W_ij ~ +1`, so the continuity equation
//!   `Drho/Dt = -rho0 dv/dx` reads `+sum_j m_j v_ij grad_i W_ij`. The test
//!   `sph_divergence_sign` checks this; the printed sign makes the scheme grow.
//! - Plain kernel-gradient sum: `sum_j V_j f_j grad_i W_ij`, with no `f_i` term.
//!   Not a derivative on its own; `sph-printed` (see `printed`) builds eq. 17 and
//!   eq. 19 as printed from it, since their weights `m_j / (rho_i rho_j)` change
//!   with the state and cannot be stored.

use crate::kernel::CubicSpline;

/// Dispatches on a stencil's half width to the kernel monomorphised for it: in
/// `$fast`, `$k` is the width as a constant (1 to 4, the widths the specialised
/// kernels cover: one list of them); any other width runs `$slow`.
macro_rules! by_half_width {
    ($half:expr, $k:ident => $fast:expr, _ => $slow:expr $(,)?) => {
        match $half {
            1 => {
                const $k: usize = 1;
                $fast
            }
            2 => {
                const $k: usize = 2;
                $fast
            }
            3 => {
                const $k: usize = 3;
                $fast
            }
            4 => {
                const $k: usize = 4;
                $fast
            }
            _ => $slow,
        }
    };
}

/// A banded operator: `out[i] = sum_{k=-K..=K} c_k[i] f[first + i + k]` for
/// `i in 0..rows`.
#[derive(Debug, Clone, PartialEq)]
pub struct Banded {
    /// Half bandwidth K.
    half: usize,
    /// Index in the particle array of row 0.
    first: usize,
    /// Number of rows.
    rows: usize,
    /// Column-major coefficients: column k (offset k - K) occupies
    /// `coef[k*rows..(k+1)*rows]`.
    coef: Vec<f64>,
    /// The one row every row equals, when they all do (fixed particles on a
    /// lattice continued by the virtual layers): the stencil then needs no
    /// coefficient loads at all.
    uniform: Option<Vec<f64>>,
    /// `c_1..=c_K` when the uniform row is also antisymmetric (`c_-k = -c_k`,
    /// `c_0 = 0`, as every operator here is on a lattice): K multiplies a row.
    antisymmetric: Option<Vec<f64>>,
}

/// Rows whose coefficients differ from the first row's by less than this (relative
/// to the largest coefficient) count as equal, at the least: rounding of the
/// lattice positions leaves differences of order 1e-15 near the origin. Far from
/// it, or at fine spacings, they grow as `eps max|x| / dx` ([`lattice_tolerance`]).
const UNIFORM_TOLERANCE: f64 = 1e-12;

/// The tolerance for [`Banded::detect_uniform_within`] on a lattice of spacing
/// `dx` whose largest |x| is `x_max`: the positions `x_min + i dx` are each
/// rounded by up to `eps |x|`, so neighbour offsets differ from `dx` by a few
/// `eps max|x| / dx` relative, and the weights (smooth in the offsets) by a small
/// multiple of that: 64 times it, or [`UNIFORM_TOLERANCE`] if larger. On 200 m at
/// dx 0.01 the rows differ by 5.7e-12 (h/dx 1.0) and this is 7.1e-11.
pub fn lattice_tolerance(x_max: f64, dx: f64) -> f64 {
    UNIFORM_TOLERANCE.max(64.0 * f64::EPSILON * x_max / dx)
}

/// Which operator to build.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Operator {
    /// CSPM corrected first derivative (eq. 29).
    Cspm,
    /// SPH symmetric gradient (eq. 19): `sum V_j (f_i + f_j) grad_i W_ij`.
    SphGradient,
    /// SPH divergence (eq. 17, sign corrected): `sum V_j (f_j - f_i) grad_i W_ij`.
    SphDivergence,
    /// The plain sum `sum V_j f_j grad_i W_ij` (no diagonal).
    KernelSum,
}

impl Banded {
    /// An operator with all coefficients zero.
    pub fn zeros(half: usize, first: usize, rows: usize) -> Self {
        assert!(first >= half, "rows need K particles to their left");
        Self {
            half,
            first,
            rows,
            coef: vec![0.0; (2 * half + 1) * rows],
            uniform: None,
            antisymmetric: None,
        }
    }

    /// Half bandwidth K.
    pub fn half(&self) -> usize {
        self.half
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Index of row 0 in the particle array.
    pub fn first(&self) -> usize {
        self.first
    }

    /// Coefficient of row `i` on particle `first + i + k` (`k` in -K..=K).
    pub fn coef(&self, i: usize, k: isize) -> f64 {
        self.coef[(k + self.half as isize) as usize * self.rows + i]
    }

    /// (Re)builds the coefficients of `rows` from particle positions `x` (sorted,
    /// all particles) and volumes `vol`.
    pub fn build(
        &mut self,
        op: Operator,
        kernel: &CubicSpline,
        x: &[f64],
        vol: &[f64],
        rows: std::ops::Range<usize>,
    ) {
        assert!(self.first + self.rows + self.half <= x.len());
        let (half, n) = (self.half as isize, self.rows);
        for i in rows {
            let g = self.first + i;
            let xi = x[g];
            let mut diag = 0.0;
            let mut denom = 0.0;
            for k in -half..=half {
                if k == 0 {
                    continue;
                }
                let j = (g as isize + k) as usize;
                let w = vol[j] * kernel.grad(xi - x[j]);
                denom += w * (x[j] - xi);
                diag += w;
                self.coef[(k + half) as usize * n + i] = w;
            }
            let c0 = match op {
                Operator::Cspm => {
                    // eq. 29: scale by the corrective denominator; the f_i term makes
                    // each row sum to zero (derivative of a constant is zero).
                    let inv = 1.0 / denom;
                    for k in -half..=half {
                        if k != 0 {
                            self.coef[(k + half) as usize * n + i] *= inv;
                        }
                    }
                    -diag * inv
                }
                Operator::SphGradient => diag,
                Operator::SphDivergence => -diag,
                Operator::KernelSum => 0.0,
            };
            self.coef[half as usize * n + i] = c0;
        }
        self.uniform = None;
        self.antisymmetric = None;
    }

    /// Switches to the constant stencil when every row has the same coefficients
    /// (within [`UNIFORM_TOLERANCE`]); returns whether it did.
    pub fn detect_uniform(&mut self) -> bool {
        self.detect_uniform_within(UNIFORM_TOLERANCE)
    }

    /// [`Banded::detect_uniform`] with rows equal within `tol` relative to the
    /// largest coefficient ([`lattice_tolerance`]).
    pub fn detect_uniform_within(&mut self, tol: f64) -> bool {
        let (b, n) = (2 * self.half + 1, self.rows);
        let row0: Vec<f64> = (0..b).map(|k| self.coef[k * n]).collect();
        let scale = row0.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let same = (0..b).all(|k| {
            self.coef[k * n..(k + 1) * n]
                .iter()
                .all(|c| (c - row0[k]).abs() <= tol * scale)
        });
        let h = self.half;
        let odd = same
            && row0[h].abs() <= tol * scale
            && (1..=h).all(|k| (row0[h + k] + row0[h - k]).abs() <= tol * scale);
        self.antisymmetric = odd.then(|| (1..=h).map(|k| row0[h + k]).collect());
        self.uniform = same.then_some(row0);
        same
    }

    /// Sets `rows` of `self` to the negative adjoint of `grad` (same shape):
    /// `D_ij = -(V_j / V_i) G_ji` where particle j has a row of `grad`, plain
    /// `G_ij` where j is a virtual particle.
    pub fn build_negative_adjoint(
        &mut self,
        grad: &Banded,
        vol: &[f64],
        rows: std::ops::Range<usize>,
    ) {
        assert_eq!(
            (self.half, self.first, self.rows),
            (grad.half, grad.first, grad.rows)
        );
        let (half, n) = (self.half as isize, self.rows);
        for i in rows {
            let g = self.first + i;
            for k in -half..=half {
                let r = i as isize + k;
                let c = if (0..n as isize).contains(&r) {
                    -(vol[(g as isize + k) as usize] / vol[g]) * grad.coef(r as usize, -k)
                } else {
                    grad.coef(i, k)
                };
                self.coef[(k + half) as usize * n + i] = c;
            }
        }
        self.uniform = None;
        self.antisymmetric = None;
    }

    /// `out[first + i] += alpha * (A f)_i` for every row.
    pub fn apply_add(&self, f: &[f64], alpha: f64, out: &mut [f64]) {
        if self.has_fast_rows() {
            return self.apply_add_rows(f, alpha, out, 0..self.rows);
        }
        by_half_width! {
            self.half,
            K => self.apply_add_k::<{ 2 * K + 1 }>(f, alpha, out),
            _ => self.apply_add_any(f, alpha, out),
        }
    }

    /// The constant antisymmetric stencil `sum_k c_k (f[i+k] - f[i-k])` over `rows`.
    /// `out` holds exactly the rows' outputs; `g` is the particle index of its first.
    fn apply_add_odd<const K: usize>(c: &[f64], f: &[f64], alpha: f64, out: &mut [f64], g: usize) {
        let n = out.len();
        let c: [f64; K] = std::array::from_fn(|k| alpha * c[k]);
        let plus: [&[f64]; K] = std::array::from_fn(|k| &f[g + k + 1..g + k + 1 + n]);
        let minus: [&[f64]; K] = std::array::from_fn(|k| &f[g - k - 1..g - k - 1 + n]);
        for i in 0..n {
            // Starting from the first term rather than 0.0 saves an add a row.
            let mut s = c[0] * (plus[0][i] - minus[0][i]);
            for k in 1..K {
                s += c[k] * (plus[k][i] - minus[k][i]);
            }
            out[i] += s;
        }
    }

    /// `c_1..=c_K` of the constant antisymmetric stencil every row is, if it is one
    /// of a half width [`Banded::apply_add_rows`] is specialised for.
    pub fn odd_stencil(&self) -> Option<&[f64]> {
        self.antisymmetric
            .as_deref()
            .filter(|_| self.has_fast_rows())
    }

    /// Whether [`Banded::apply_add_rows`] can be used (a constant antisymmetric
    /// stencil of a half width it is specialised for).
    pub fn has_fast_rows(&self) -> bool {
        self.antisymmetric.is_some() && (1..=4).contains(&self.half)
    }

    /// `out[first + i] += alpha * (A f)_i` for `i` in `rows` only; needs
    /// [`Banded::has_fast_rows`]. Lets a caller interleave two operators row block
    /// by row block while the data is in L1.
    pub fn apply_add_rows(
        &self,
        f: &[f64],
        alpha: f64,
        out: &mut [f64],
        rows: std::ops::Range<usize>,
    ) {
        let g = self.first + rows.start;
        self.apply_add_rows_into(f, alpha, &mut out[g..g + rows.len()], rows.start);
    }

    /// As [`Banded::apply_add_rows`] for the rows `start..start + out.len()`, where
    /// `out` is exactly those rows' outputs (so disjoint chunks can run in parallel).
    pub fn apply_add_rows_into(&self, f: &[f64], alpha: f64, out: &mut [f64], start: usize) {
        let c = self
            .antisymmetric
            .as_deref()
            .expect("apply_add_rows needs a constant antisymmetric stencil");
        let g = self.first + start;
        by_half_width! {
            self.half,
            K => Self::apply_add_odd::<K>(c, f, alpha, out, g),
            _ => unreachable!("has_fast_rows checks the half width"),
        }
    }

    /// The staggered pair in one pass, for the leap-frog's fused step: `div` (`self`)
    /// advances p rows `rows` by `a (D v)` and `grad` advances v rows `rows.start -
    /// K..rows.end - K` by `b (G p)`, row by row, v row `i - K` right after p row
    /// `i`, whose new value is the last its stencil needs. Each row takes exactly
    /// the operations of [`Banded::apply_add_rows`] on the same values, so the
    /// results are those of the two stencils block by block to the bit. p rows
    /// `rows.start - 2K..rows.start` must already be new, and v rows from
    /// `rows.start - K` on not yet. Needs [`Banded::pairs_with`].
    ///
    /// Why it is faster than the two stencils block by block: the new pressures
    /// the v rows read are the last 2K values of the loop itself, which LLVM keeps
    /// in registers (fixed-order recurrences: lane shifts of the vector before),
    /// and the old velocity a v row starts from is one the p row loaded, so a row
    /// of both fields loads v at 2K offsets and p once, where the block-by-block
    /// kernel loads both fields at 2K offsets each (BENCHMARKS.md).
    pub fn apply_add_pair_rows(
        &self,
        a: f64,
        grad: &Banded,
        b: f64,
        v: &mut [f64],
        p: &mut [f64],
        rows: std::ops::Range<usize>,
    ) {
        assert!(
            self.pairs_with(grad),
            "apply_add_pair_rows needs pairs_with"
        );
        let (cd, cg) = (
            self.antisymmetric.as_deref().unwrap_or_default(),
            grad.antisymmetric.as_deref().unwrap_or_default(),
        );
        let g = self.first + rows.start;
        by_half_width! {
            self.half,
            K => pair_odd::<K>(cd, a, cg, b, v, p, g, rows.len()),
            _ => unreachable!("pairs_with checks the half width"),
        }
    }

    /// Whether [`Banded::apply_add_pair_rows`] applies to `self` (the divergence)
    /// and `grad`: both constant antisymmetric stencils of one half width, over the
    /// same rows.
    pub fn pairs_with(&self, grad: &Banded) -> bool {
        self.has_fast_rows()
            && grad.has_fast_rows()
            && self.half == grad.half
            && self.first == grad.first
            && self.rows == grad.rows
    }

    /// Sets row `i` to the antisymmetric stencil `c` (`c_1..=c_K`).
    pub fn set_row(&mut self, i: usize, c: &[f64]) {
        let (h, n) = (self.half, self.rows);
        self.coef[h * n + i] = 0.0;
        for k in 1..=h {
            self.coef[(h + k) * n + i] = c[k - 1];
            self.coef[(h - k) * n + i] = -c[k - 1];
        }
        self.uniform = None;
        self.antisymmetric = None;
    }

    /// `out[first + i] += alpha * (A f)_i` for `i` in `rows`, every one of which the
    /// caller knows to be the antisymmetric stencil `c` ([`Banded::set_row`]): K
    /// multiplies a row and no coefficient loads.
    pub fn apply_add_stencil(
        &self,
        c: &[f64],
        f: &[f64],
        alpha: f64,
        out: &mut [f64],
        rows: std::ops::Range<usize>,
    ) {
        let g = self.first + rows.start;
        let out = &mut out[g..g + rows.len()];
        by_half_width! {
            self.half,
            K => Self::apply_add_odd::<K>(c, f, alpha, out, g),
            _ => {
                let out_all_rows = rows.clone();
                for (o, i) in out.iter_mut().zip(out_all_rows) {
                    let j = self.first + i;
                    *o += alpha
                        * (1..=self.half)
                            .map(|k| c[k - 1] * (f[j + k] - f[j - k]))
                            .sum::<f64>();
                }
            }
        }
    }

    /// `out[first + i] += alpha * (A f)_i` for `i` in `rows`, every one of which the
    /// caller knows to be antisymmetric (`c_-k = -c_k`, `c_0 = 0`; see
    /// [`odd_weights`]): K coefficient loads and multiplies a row instead of 2K+1.
    pub fn apply_add_odd_rows(
        &self,
        f: &[f64],
        alpha: f64,
        out: &mut [f64],
        rows: std::ops::Range<usize>,
    ) {
        by_half_width! {
            self.half,
            K => self.apply_add_odd_rows_k::<K>(f, alpha, out, rows),
            _ => self.apply_add_weights(f, alpha, out, rows),
        }
    }

    fn apply_add_odd_rows_k<const K: usize>(
        &self,
        f: &[f64],
        alpha: f64,
        out: &mut [f64],
        rows: std::ops::Range<usize>,
    ) {
        let (n, m) = (self.rows, rows.len());
        let g = self.first + rows.start;
        let cols: [&[f64]; K] = std::array::from_fn(|k| {
            let col = (K + k + 1) * n;
            &self.coef[col + rows.start..col + rows.end]
        });
        let plus: [&[f64]; K] = std::array::from_fn(|k| &f[g + k + 1..g + k + 1 + m]);
        let minus: [&[f64]; K] = std::array::from_fn(|k| &f[g - k - 1..g - k - 1 + m]);
        let out = &mut out[g..g + m];
        for i in 0..m {
            let mut s = cols[0][i] * (plus[0][i] - minus[0][i]);
            for k in 1..K {
                s += cols[k][i] * (plus[k][i] - minus[k][i]);
            }
            out[i] += alpha * s;
        }
    }

    /// The stencil with its width `B = 2K+1` known at compile time, so the k-loop
    /// unrolls and the i-loop vectorises over contiguous columns.
    fn apply_add_k<const B: usize>(&self, f: &[f64], alpha: f64, out: &mut [f64]) {
        let n = self.rows;
        let lo = self.first - self.half;
        if let Some(row) = &self.uniform {
            let c: [f64; B] = std::array::from_fn(|k| alpha * row[k]);
            let f = &f[lo..lo + n + B - 1];
            let out = &mut out[self.first..self.first + n];
            for (o, w) in out.iter_mut().zip(f.windows(B)) {
                let mut s = 0.0;
                for k in 0..B {
                    s += c[k] * w[k];
                }
                *o += s;
            }
            return;
        }
        self.apply_add_rows_k::<B>(f, alpha, out, 0..n);
    }

    /// Per-row weights over `rows` only.
    fn apply_add_rows_k<const B: usize>(
        &self,
        f: &[f64],
        alpha: f64,
        out: &mut [f64],
        rows: std::ops::Range<usize>,
    ) {
        let (n, m) = (self.rows, rows.len());
        let lo = self.first - self.half + rows.start;
        let cols: [&[f64]; B] =
            std::array::from_fn(|k| &self.coef[k * n + rows.start..k * n + rows.end]);
        let taps: [&[f64]; B] = std::array::from_fn(|k| &f[lo + k..lo + k + m]);
        let out = &mut out[self.first + rows.start..self.first + rows.end];
        for i in 0..m {
            let mut s = cols[0][i] * taps[0][i];
            for k in 1..B {
                s += cols[k][i] * taps[k][i];
            }
            out[i] += alpha * s;
        }
    }

    /// `out[first + i] += alpha * (A f)_i` for `i` in `rows`, with per-row weights
    /// (any operator). Lets a caller interleave two operators block by block.
    pub fn apply_add_weights(
        &self,
        f: &[f64],
        alpha: f64,
        out: &mut [f64],
        rows: std::ops::Range<usize>,
    ) {
        by_half_width! {
            self.half,
            K => self.apply_add_rows_k::<{ 2 * K + 1 }>(f, alpha, out, rows),
            _ => {
                let n = self.rows;
                let lo = self.first - self.half;
                for i in rows {
                    let mut s = 0.0;
                    for k in 0..(2 * self.half + 1) {
                        s += self.coef[k * n + i] * f[lo + i + k];
                    }
                    out[self.first + i] += alpha * s;
                }
            }
        }
    }

    fn apply_add_any(&self, f: &[f64], alpha: f64, out: &mut [f64]) {
        let n = self.rows;
        // The generic path always reads the per-row coefficients (equal to the
        // uniform row when there is one).
        let lo = self.first - self.half;
        for i in 0..n {
            let mut s = 0.0;
            for k in 0..(2 * self.half + 1) {
                s += self.coef[k * n + i] * f[lo + i + k];
            }
            out[self.first + i] += alpha * s;
        }
    }

    /// `(A f)_i` for every row, into a fresh vector (tests and diagnostics).
    pub fn apply(&self, f: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; f.len()];
        self.apply_add(f, 1.0, &mut out);
        out[self.first..self.first + self.rows].to_vec()
    }
}

/// [`Banded::apply_add_pair_rows`] for half width `K`: `g` is the particle index of
/// the first p row, `n` the rows. In the loop, `prev[m - 1]` is the new p of the
/// row `m` before the current one (m = 1..=2K), the current row's new p being
/// `pn`; v row `i - K` reads rows `i - 2K..=i`.
#[allow(clippy::too_many_arguments)]
fn pair_odd<const K: usize>(
    cd: &[f64],
    a: f64,
    cg: &[f64],
    b: f64,
    v: &mut [f64],
    p: &mut [f64],
    g: usize,
    n: usize,
) {
    // The coefficients exactly as apply_add_odd scales them.
    let mut c = [0.0; K];
    let mut d = [0.0; K];
    for k in 0..K {
        c[k] = a * cd[k];
        d[k] = b * cg[k];
    }
    // 2K <= 8: the widths by_half_width covers.
    let mut prev = [0.0; 8];
    for (m, slot) in prev.iter_mut().enumerate().take(2 * K) {
        *slot = p[g - 1 - m];
    }
    // v row g + i + o is vv[i + K + o]; p row g + i is pp[i].
    let vv = &mut v[g - K..g + n + K];
    let pp = &mut p[g..g + n];
    for i in 0..n {
        let mut s = c[0] * (vv[i + K + 1] - vv[i + K - 1]);
        for k in 1..K {
            s += c[k] * (vv[i + K + k + 1] - vv[i + K - k - 1]);
        }
        let pn = pp[i] + s;
        pp[i] = pn;
        // The new p of the row m before this one (m = 0: this row).
        let back = |m: usize| if m == 0 { pn } else { prev[m - 1] };
        // v row i - K: its +(k+1) neighbour is m = K - k - 1 rows back, its -(k+1)
        // one m = K + k + 1.
        let mut t = d[0] * (back(K - 1) - back(K + 1));
        #[allow(clippy::needless_range_loop)] // k picks the coefficient and both rows
        for k in 1..K {
            t += d[k] * (back(K - k - 1) - back(K + k + 1));
        }
        vv[i] += t;
        for m in (1..2 * K).rev() {
            prev[m] = prev[m - 1];
        }
        prev[0] = pn;
    }
}

/// `c_1..=c_K` of a row whose neighbours sit at the symmetric offsets `±s_k`, all
/// with volume `vol`: since `grad W` is odd the row is antisymmetric (`c_-k = -c_k`,
/// `c_0 = 0`) for every operator here, and SPH's gradient, divergence and plain
/// sum are the same row. Equal, up to rounding, to what [`Banded::build`] makes of such offsets.
pub fn odd_weights(op: Operator, kernel: &CubicSpline, s: &[f64], vol: f64, c: &mut [f64]) {
    let mut denom = 0.0;
    for (ck, &sk) in c.iter_mut().zip(s) {
        // The neighbour at +s_k: grad_i W_ij with x_i - x_j = -s_k.
        let w = vol * kernel.grad(-sk);
        *ck = w;
        denom += 2.0 * w * sk;
    }
    if op == Operator::Cspm {
        let inv = 1.0 / denom;
        for ck in c {
            *ck *= inv;
        }
    }
}

/// Half bandwidth needed for support `2h` on particles at least `min_gap` apart.
pub fn half_bandwidth(support: f64, min_gap: f64) -> usize {
    // Particles at distance >= 2h contribute nothing: the largest useful offset is
    // the largest k with k * min_gap < 2h.
    let k = (support / min_gap).ceil() as usize;
    k.saturating_sub(if (k as f64) * min_gap >= support {
        1
    } else {
        0
    })
    .max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Particles on [0, 1] at spacing dx with K extra on each side, optionally
    /// jittered by a deterministic pattern of up to `jitter * dx`.
    fn lattice(dx: f64, h_ratio: f64, jitter: f64) -> (Vec<f64>, usize, usize, CubicSpline) {
        let kernel = CubicSpline::new(h_ratio * dx);
        let half = half_bandwidth(kernel.support(), dx * (1.0 - 2.0 * jitter)) + 1;
        let n = (1.0 / dx).round() as usize + 1;
        let x: Vec<f64> = (0..n + 2 * half)
            .map(|i| {
                let wobble = ((i as f64 * 12.9898).sin() * 43758.5453).fract();
                (i as f64 - half as f64) * dx + jitter * dx * wobble
            })
            .collect();
        (x, half, n, kernel)
    }

    fn build(op: Operator, dx: f64, h_ratio: f64, jitter: f64) -> (Banded, Vec<f64>) {
        let (x, half, n, kernel) = lattice(dx, h_ratio, jitter);
        let vol = vec![dx; x.len()];
        let mut a = Banded::zeros(half, half, n);
        a.build(op, &kernel, &x, &vol, 0..n);
        (a, x)
    }

    #[test]
    fn bandwidth_counts_neighbours_strictly_inside_the_support() {
        assert_eq!(half_bandwidth(2.9, 1.0), 2);
        assert_eq!(half_bandwidth(3.0, 1.0), 2);
        assert_eq!(half_bandwidth(3.01, 1.0), 3);
        assert_eq!(half_bandwidth(4.0, 1.0), 3);
        assert_eq!(half_bandwidth(0.5, 1.0), 1);
    }

    #[test]
    fn cspm_is_exact_for_linear_functions_even_on_irregular_particles() {
        for jitter in [0.0, 0.2] {
            let (a, x) = build(Operator::Cspm, 0.01, 1.45, jitter);
            let f: Vec<f64> = x.iter().map(|x| 3.0 - 2.5 * x).collect();
            for d in a.apply(&f) {
                assert!((d + 2.5).abs() < 1e-10, "jitter {jitter}: {d}");
            }
        }
    }

    #[test]
    fn cspm_is_second_order_for_smooth_functions() {
        for jitter in [0.0, 0.15] {
            let err = |dx: f64| {
                let (a, x) = build(Operator::Cspm, dx, 1.45, jitter);
                let f: Vec<f64> = x.iter().map(|x| (3.0 * x).sin()).collect();
                let d = a.apply(&f);
                (0..a.rows())
                    .map(|i| (d[i] - 3.0 * (3.0 * x[a.first() + i]).cos()).abs())
                    .fold(0.0, f64::max)
            };
            let (e1, e2) = (err(0.02), err(0.01));
            let order = (e1 / e2).log2();
            // On a uniform lattice the odd terms cancel: order 2. Irregular spacing
            // keeps CSPM's first-order consistency only in the worst case, but the
            // error still falls at least linearly.
            let lower = if jitter == 0.0 { 1.9 } else { 0.9 };
            assert!(
                order > lower,
                "jitter {jitter}: order {order} ({e1} -> {e2})"
            );
        }
    }

    #[test]
    fn sph_gradient_approximates_the_derivative_on_a_lattice() {
        let (a, x) = build(Operator::SphGradient, 0.01, 1.45, 0.0);
        let f: Vec<f64> = x.iter().map(|x| (2.0 * x).sin()).collect();
        for (i, d) in a.apply(&f).iter().enumerate() {
            let exact = 2.0 * (2.0 * x[a.first() + i]).cos();
            assert!((d - exact).abs() < 2e-3, "{d} vs {exact}");
        }
    }

    #[test]
    fn sph_divergence_sign() {
        // With grad_i W_ij = dW(x_i - x_j)/dx_i the SPH sum of (v_j - v_i) gives +dv/dx;
        // eq. 17's printed minus sign would give -dv/dx.
        let (a, x) = build(Operator::SphDivergence, 0.01, 1.45, 0.0);
        let v: Vec<f64> = x.iter().map(|x| 0.7 * x).collect();
        for d in a.apply(&v) {
            assert!((d - 0.7).abs() < 1e-3, "{d}");
        }
        let (a, _) = build(Operator::SphGradient, 0.01, 1.45, 0.0);
        for d in a.apply(&v) {
            assert!((d - 0.7).abs() < 1e-3, "{d}");
        }
    }

    #[test]
    fn kernel_sum_is_the_mean_of_sph_gradient_and_divergence() {
        // (f_i + f_j) and (f_j - f_i) average to f_j, on any particles.
        let (sum, x) = build(Operator::KernelSum, 0.05, 1.45, 0.2);
        let (grad, _) = build(Operator::SphGradient, 0.05, 1.45, 0.2);
        let (div, _) = build(Operator::SphDivergence, 0.05, 1.45, 0.2);
        let f: Vec<f64> = x.iter().map(|x| (3.0 * x).cos() + 2.0).collect();
        let (s, g, d) = (sum.apply(&f), grad.apply(&f), div.apply(&f));
        for i in 0..s.len() {
            let mean = 0.5 * (g[i] + d[i]);
            assert!((s[i] - mean).abs() <= 1e-12 * mean.abs().max(1.0), "{i}");
        }
    }

    #[test]
    fn lattice_operators_are_uniform_and_the_constant_stencil_agrees() {
        for op in [
            Operator::Cspm,
            Operator::SphGradient,
            Operator::SphDivergence,
            Operator::KernelSum,
        ] {
            let (mut a, x) = build(op, 0.04, 1.45, 0.0);
            let f: Vec<f64> = x.iter().map(|x| (5.0 * x).sin()).collect();
            let general = a.apply(&f);
            assert!(a.detect_uniform(), "{op:?}");
            assert!(a.antisymmetric.is_some(), "{op:?}");
            let constant = a.apply(&f);
            for (p, q) in general.iter().zip(&constant) {
                assert!(
                    (p - q).abs() <= 1e-11 * p.abs().max(1.0),
                    "{op:?}: {p} vs {q}"
                );
            }
        }
        let (mut a, _) = build(Operator::Cspm, 0.04, 1.45, 0.1);
        assert!(!a.detect_uniform(), "jittered particles are not uniform");
    }

    #[test]
    fn specialised_stencil_matches_the_generic_one() {
        let (a, x) = build(Operator::Cspm, 0.05, 1.45, 0.1);
        let f: Vec<f64> = x.iter().map(|x| x * x * x).collect();
        let mut fast = vec![0.0; f.len()];
        let mut slow = vec![0.0; f.len()];
        a.apply_add(&f, 0.5, &mut fast);
        a.apply_add_any(&f, 0.5, &mut slow);
        for (p, q) in fast.iter().zip(&slow) {
            assert!((p - q).abs() <= 1e-15 * p.abs().max(1.0));
        }
    }
    /// A row whose neighbours sit at strained but symmetric offsets `±s_k`: the
    /// weights `odd_weights` makes of `s` are those `build` makes of the positions.
    #[test]
    fn odd_weights_are_what_build_makes_of_symmetric_offsets() {
        let dx = 0.04;
        let kernel = CubicSpline::new(1.45 * dx);
        // Five particles, the middle one's offsets symmetric and strained.
        let s = [dx * (1.0 + 3e-5), 2.0 * dx * (1.0 - 2e-5)];
        let x = [-s[1], -s[0], 0.0, s[0], s[1]];
        let vol = [dx; 5];
        for op in [
            Operator::Cspm,
            Operator::SphGradient,
            Operator::SphDivergence,
            Operator::KernelSum,
        ] {
            let mut a = Banded::zeros(2, 2, 1);
            a.build(op, &kernel, &x, &vol, 0..1);
            let mut c = [0.0; 2];
            odd_weights(op, &kernel, &s, dx, &mut c);
            let scale = c[1].abs().max(c[0].abs());
            assert!(
                a.coef(0, 0).abs() <= 1e-12 * scale,
                "{op:?}: c_0 {}",
                a.coef(0, 0)
            );
            for k in 1..=2 {
                let (plus, minus) = (a.coef(0, k as isize), a.coef(0, -(k as isize)));
                assert!(
                    (plus - c[k - 1]).abs() <= 1e-13 * scale,
                    "{op:?} k {k}: {plus} vs {}",
                    c[k - 1]
                );
                assert!(
                    (minus + c[k - 1]).abs() <= 1e-13 * scale,
                    "{op:?} k {k}: {minus}"
                );
            }
        }
    }

    /// The paired kernel gives the two stencils' results block by block to the bit,
    /// for every half width it covers and for row ranges that start and end
    /// anywhere (the active region).
    #[test]
    fn paired_kernel_is_the_two_stencils_to_the_bit() {
        for k in 1..=4 {
            let (rows, first) = (61, k);
            let stencil = |scale: f64| -> Banded {
                let mut op = Banded::zeros(k, first, rows);
                let c: Vec<f64> = (1..=k).map(|m| scale / (m * m) as f64 + 0.1).collect();
                for i in 0..rows {
                    op.set_row(i, &c);
                }
                assert!(op.detect_uniform());
                op
            };
            let (div, grad) = (stencil(0.7), stencil(-1.3));
            assert!(div.pairs_with(&grad), "K {k}");
            let x: Vec<f64> = (0..rows + 2 * k).map(|i| i as f64 * 0.05).collect();
            let v0: Vec<f64> = x.iter().map(|x| (7.0 * x).sin() + 0.1 * x).collect();
            let p0: Vec<f64> = x.iter().map(|x| (5.0 * x).cos() * x).collect();
            let (a, b) = (-0.37, 0.61);
            for (lo, hi) in [(0, div.rows()), (3, div.rows() - 5), (0, 2 * k + 1)] {
                // The fused step's order: p rows lo..lo + 2K, v rows lo..lo + K, then
                // the rest, v trailing p by K rows.
                let (mut p1, mut v1) = (p0.clone(), v0.clone());
                div.apply_add_rows(&v1, a, &mut p1, lo..lo + 2 * k);
                grad.apply_add_rows(&p1, b, &mut v1, lo..lo + k);
                let (mut p2, mut v2) = (p1.clone(), v1.clone());
                div.apply_add_pair_rows(a, &grad, b, &mut v1, &mut p1, lo + 2 * k..hi);
                let mut i = lo + 2 * k;
                while i < hi {
                    let e = (i + 7).min(hi);
                    div.apply_add_rows(&v2, a, &mut p2, i..e);
                    grad.apply_add_rows(&p2, b, &mut v2, i - k..e - k);
                    i = e;
                }
                let bits = |f: &[f64]| f.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&p1), bits(&p2), "K {k} rows {lo}..{hi}: p");
                assert_eq!(bits(&v1), bits(&v2), "K {k} rows {lo}..{hi}: v");
            }
        }
    }

    #[test]
    fn odd_rows_stencil_matches_the_per_row_weights() {
        // Rows set to different antisymmetric stencils: the K-coefficient path and
        // the 2K+1 one agree to rounding.
        let (mut a, x) = build(Operator::Cspm, 0.05, 1.45, 0.0);
        let k = a.half();
        for i in 0..a.rows() {
            let c: Vec<f64> = (1..=k)
                .map(|m| (i * 7 + m) as f64 * 0.01 + 1.0 / m as f64)
                .collect();
            a.set_row(i, &c);
        }
        let f: Vec<f64> = x.iter().map(|x| (4.0 * x).sin() + x * x).collect();
        let mut odd = vec![0.0; f.len()];
        let mut full = vec![0.0; f.len()];
        a.apply_add_odd_rows(&f, -0.7, &mut odd, 3..a.rows() - 2);
        a.apply_add_weights(&f, -0.7, &mut full, 3..a.rows() - 2);
        for (j, (p, q)) in odd.iter().zip(&full).enumerate() {
            assert!((p - q).abs() <= 1e-13 * p.abs().max(1.0), "{j}: {p} vs {q}");
        }
        assert!(odd.iter().filter(|&&v| v != 0.0).count() == a.rows() - 5);
    }
}
