//! Lagrangian kinematics: the drift `x += dt v`, and keeping the kernel weights
//! fresh as the particles move without rebuilding them every step.
//!
//! A row's weights depend only on the offsets `x_j - x_i` to its neighbours, so a
//! row is stale once any offset has changed by more than the reuse tolerance since
//! it was built: a pulse that carries a neighbourhood along without straining it
//! costs nothing. With weight reuse each row is also given a [`RowKind`], so that
//! the step applies the cheapest stencil its rows allow.

use std::ops::Range;

use crate::kernel::CubicSpline;
use crate::operators::{odd_weights, Banded, Operator};
use crate::scene::ValidScene;

use super::layout::{Layout, Operators};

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
/// Rows per tile of [`RowKinds`]: short enough that a few disordered rows cost
/// little, long enough that a call per tile does not show.
const TILE: usize = 64;

/// Why a drift ends a run: the particles moved where the neighbour band cannot
/// follow them. Its text is the run's reported reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub(crate) enum DriftError {
    /// Two particles swapped order, so the band no longer holds the neighbours.
    #[error("particles crossed")]
    Crossed,
    /// A particle outside the band came within the kernel's support.
    #[error("particles compressed beyond the neighbour band")]
    Compressed,
}

/// What a row's weights are, cheapest last: a tile of rows takes the least kind
/// of its rows (the cheapest stencil all of them allow).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum RowKind {
    /// Weights from the row's particles' own offsets: 2K+1 per-row weights.
    General,
    /// A CSPM row whose offsets are, within the reuse tolerance, symmetric
    /// (`-s_k`, `+s_k`): its weights are built from those offsets, so the row is
    /// antisymmetric and K per-row weights do. Not SPH: its gradient of a constant
    /// is `sum_j grad_i W_ij`, which the asymmetry alone makes nonzero and an error
    /// of order `asymmetry / dx` times `wavelength / dx` (measured: 1e-2 relative
    /// in l_error at dx 0.08); CSPM's rows sum to zero whatever the offsets.
    Odd,
    /// Offsets that are, within the reuse tolerance, the lattice's: the constant
    /// stencil, with no weight loads at all.
    Lattice,
}

/// Lagrangian runs with weight reuse build each row's weights from offsets within
/// the reuse tolerance of its particles' (the invariant reuse already keeps), and
/// pick those offsets to make the row cheap: the lattice's where they are close
/// enough, else (CSPM) a symmetric set where the offsets are nearly symmetric (a
/// smooth strain: a linear-acoustic pulse leaves rows symmetric to ~1.4e-7 dx, the
/// median at dx 0.04), else the offsets themselves. Row blocks then take the
/// cheapest stencil all their rows allow, so only disordered rows pay for 2K+1
/// weights.
pub(super) struct RowKinds {
    /// The operator whose antisymmetric rows both operators share.
    odd: Operator,
    /// `c_1..=c_K` of a lattice row (the same for every operator, [`odd_weights`]).
    lattice: Vec<f64>,
    /// Each row's kind.
    kind: Vec<RowKind>,
    /// The least kind of each tile of [`TILE`] rows, kept up to date by every
    /// rebuild: a step reads one per tile, never the rows' kinds.
    tile: Vec<RowKind>,
    /// Scratch for one row: offsets, symmetric offsets, weights.
    offsets: Vec<f64>,
    sym: Vec<f64>,
    weights: Vec<f64>,
}

impl RowKinds {
    /// Brings the tiles over `rows` up to date.
    fn retile(&mut self, rows: Range<usize>) {
        if rows.is_empty() {
            return;
        }
        for t in rows.start / TILE..=(rows.end - 1) / TILE {
            let end = ((t + 1) * TILE).min(self.kind.len());
            self.tile[t] = self.kind[t * TILE..end]
                .iter()
                .copied()
                .min()
                .unwrap_or(RowKind::General);
        }
    }
}

/// `out += alpha A f` over `rows`, each stretch of equal tiles with the cheapest
/// stencil all its rows allow (per-row weights throughout without row kinds).
pub(super) fn apply_rows(
    op: &Banded,
    kinds: Option<&RowKinds>,
    f: &[f64],
    alpha: f64,
    out: &mut [f64],
    rows: Range<usize>,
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
            RowKind::Lattice => op.apply_add_stencil(&k.lattice, f, alpha, out, i..e),
            RowKind::Odd => op.apply_add_odd_rows(f, alpha, out, i..e),
            RowKind::General => op.apply_add_weights(f, alpha, out, i..e),
        }
        i = e;
    }
}

/// The state moving particles keep between steps.
pub(super) struct Lagrangian {
    kernel: CubicSpline,
    /// Time step, s.
    dt: f64,
    /// Particle spacing on the lattice, m.
    dx: f64,
    /// Whether weights are reused (`numerics.skip.weight_reuse`); without, every
    /// row is rebuilt every step.
    reuse: bool,
    /// The reuse tolerance, m.
    tolerance: f64,
    /// Each row's neighbour offsets `x_{i+k} - x_i` when its weights were last
    /// built, column-major like the operators' coefficients.
    built_offsets: Vec<f64>,
    /// Scratch: which rows are stale (1) or not (0); bytes, so the scan vectorises.
    stale: Vec<u8>,
    /// Scratch: the runs of stale rows to rebuild.
    dirty: Vec<(usize, usize)>,
    rows_rebuilt: u64,
    /// With weight reuse (never for the adjoint, see
    /// [`Operators::odd_operator`]): what each row's weights are.
    kinds: Option<RowKinds>,
}

impl Lagrangian {
    /// Records the offsets `ops` were just built from and, with weight reuse,
    /// picks each row's kind (with `v` the particles' velocities, which say where
    /// the offsets are heading).
    pub(super) fn new(
        scene: &ValidScene,
        kernel: CubicSpline,
        layout: &Layout,
        ops: &mut Operators,
        v: &[f64],
    ) -> Self {
        let s = scene.scene();
        let (half, n) = (ops.half(), layout.n);
        let dx = scene.dx();
        let reuse = s.numerics.skip.resolve().weight_reuse;
        let kinds = ops.odd_operator().filter(|_| reuse).map(|odd| {
            let mut lattice = vec![0.0; half];
            let offsets: Vec<f64> = (1..=half).map(|k| k as f64 * dx).collect();
            odd_weights(odd, &kernel, &offsets, dx, &mut lattice);
            RowKinds {
                odd,
                lattice,
                kind: vec![RowKind::General; n],
                tile: vec![RowKind::General; n.div_ceil(TILE)],
                offsets: vec![0.0; 2 * half + 1],
                sym: vec![0.0; half],
                weights: vec![0.0; half],
            }
        });
        let mut built_offsets = vec![0.0; (2 * half + 1) * n];
        record_offsets(&mut built_offsets, layout, half, 0..n);
        let mut lag = Self {
            kernel,
            dt: scene.dt(),
            dx,
            reuse,
            tolerance: s.numerics.reuse_tolerance * dx,
            built_offsets,
            stale: Vec::new(),
            dirty: Vec::new(),
            rows_rebuilt: 0,
            kinds,
        };
        if lag.kinds.is_some() {
            // The rows are freshly built; this picks their kinds (not a rebuild).
            lag.build_rows(0..n, layout, ops, v);
        }
        lag
    }

    pub(super) fn row_kinds(&self) -> Option<&RowKinds> {
        self.kinds.as_ref()
    }

    pub(super) fn rows_rebuilt(&self) -> u64 {
        self.rows_rebuilt
    }

    /// Drift `x += dt v` for every particle (fluid rows outside `rows` are quiet),
    /// mirrored virtual positions, then a rebuild of the rows whose weights are
    /// stale (every [`REUSE_CHECK_EVERY`] steps with reuse, every step without).
    pub(super) fn drift(
        &mut self,
        step: u64,
        rows: Range<usize>,
        layout: &mut Layout,
        ops: &mut Operators,
        v: &[f64],
    ) -> Result<(), DriftError> {
        let dt = self.dt;
        let (first, n) = (layout.first, layout.n);
        let (lo, hi) = (rows.start, rows.end.min(n));
        // The virtual particles and the active rows: a quiet particle's dt v is
        // below the rounding of its position.
        let total = layout.x.len();
        for r in [0..first, first + lo..first + hi, first + n..total] {
            for (x, v) in layout.x[r.clone()].iter_mut().zip(&v[r]) {
                *x += dt * v;
            }
        }
        layout.mirror();
        // Without reuse every row counts as stale: all rebuilt every step.
        if self.reuse && !step.is_multiple_of(REUSE_CHECK_EVERY) {
            return Ok(());
        }
        let tol = if self.reuse { self.tolerance } else { -1.0 };
        let half = ops.half();
        // Staleness of the active rows column by column (vectorises), then rows to
        // ranges.
        let stale = &mut self.stale;
        stale.clear();
        stale.resize(n, 0);
        let x = &layout.x;
        let base = &x[first + lo..first + hi];
        for k in 0..=2 * half {
            if k == half {
                continue;
            }
            let nb = &x[first + lo + k - half..first + hi + k - half];
            let built = &self.built_offsets[k * n + lo..k * n + hi];
            for (((st, xn), xb), o) in stale[lo..hi].iter_mut().zip(nb).zip(base).zip(built) {
                *st |= u8::from(((xn - xb) - o).abs() > tol);
            }
        }
        // Row ranges [a, b) to rebuild: runs of stale rows, clean tiles skipped
        // with one vectorised search each.
        let dirty = &mut self.dirty;
        dirty.clear();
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
        let support = self.kernel.support();
        for d in 0..self.dirty.len() {
            let (a, b) = self.dirty[d];
            let x = &layout.x;
            // Two particles can only cross where offsets changed by dx or more,
            // inside stale rows: only their neighbourhoods need looking at.
            let around = &x[first + a - half..first + b + half];
            if around.windows(2).any(|w| !(w[1] > w[0])) {
                return Err(DriftError::Crossed);
            }
            // A particle outside the band must stay outside the support.
            for g in first + a..first + b {
                let right_ok = x.get(g + half + 1).is_none_or(|&xr| xr - x[g] >= support);
                let left_ok = g < half + 1 || x[g] - x[g - half - 1] >= support;
                if !(right_ok && left_ok) {
                    return Err(DriftError::Compressed);
                }
            }
            self.rows_rebuilt += self.build_rows(a..b, layout, ops, v);
        }
        Ok(())
    }

    /// Rebuilds the weights of `rows` from the current positions and records the
    /// offsets they were built from; returns the number of rows. With row kinds,
    /// the offsets each row is built from are chosen within the reuse tolerance of
    /// its particles' (see [`RowKinds`]).
    fn build_rows(
        &mut self,
        rows: Range<usize>,
        layout: &Layout,
        ops: &mut Operators,
        v: &[f64],
    ) -> u64 {
        let count = rows.len() as u64;
        let Self {
            kernel,
            dx,
            tolerance,
            built_offsets,
            kinds,
            ..
        } = self;
        let (half, n, first) = (ops.half(), layout.n, layout.first);
        let Some(kinds) = kinds else {
            build_from_positions(built_offsets, kernel, layout, ops, rows);
            return count;
        };
        let (dx, tol) = (*dx, *tolerance);
        let (x, vol) = (&layout.x, &layout.vol);
        let takes_odd = ops.takes_odd_rows();
        let rows_all = rows.clone();
        for i in rows {
            let g = first + i;
            let RowKinds {
                odd,
                lattice,
                offsets: o,
                sym,
                weights: c,
                ..
            } = kinds;
            for (k, ok) in o.iter_mut().enumerate() {
                *ok = x[g + k - half] - x[g];
            }
            let kind = if o
                .iter()
                .enumerate()
                .all(|(k, ok)| (ok - (k as f64 - half as f64) * dx).abs() <= tol)
            {
                RowKind::Lattice
            } else if takes_odd
                && (1..=half)
                    .all(|k| (o[half + k] + o[half - k]).abs() <= 2.0 * SYMMETRIC_SHARE * tol)
                && vol[g - half..=g + half].iter().all(|&v| v == vol[g])
            {
                RowKind::Odd
            } else {
                RowKind::General
            };
            let c: &[f64] = match kind {
                RowKind::General => {
                    build_from_positions(built_offsets, kernel, layout, ops, i..i + 1);
                    kinds.kind[i] = kind;
                    continue;
                }
                RowKind::Lattice => {
                    for k in 1..=half {
                        sym[k - 1] = k as f64 * dx;
                    }
                    lattice
                }
                RowKind::Odd => {
                    for k in 1..=half {
                        // Ahead of the particles by what the share leaves: the
                        // row then lasts until its offsets have moved past the
                        // built ones by the whole tolerance.
                        let asym = 0.5 * (o[half + k] + o[half - k]).abs();
                        let rate = v[g + k] - v[g - k];
                        let lead = if rate == 0.0 {
                            0.0
                        } else {
                            (SYMMETRIC_SHARE * tol - asym).max(0.0).copysign(rate)
                        };
                        sym[k - 1] = 0.5 * (o[half + k] - o[half - k]) + lead;
                    }
                    odd_weights(*odd, kernel, sym, vol[g], c);
                    c
                }
            };
            ops.set_row(i, c);
            built_offsets[half * n + i] = 0.0;
            for k in 1..=half {
                built_offsets[(half + k) * n + i] = sym[k - 1];
                built_offsets[(half - k) * n + i] = -sym[k - 1];
            }
            kinds.kind[i] = kind;
        }
        kinds.retile(rows_all);
        count
    }
}

/// Weights of `rows` from the particles' own offsets, and those offsets.
fn build_from_positions(
    built_offsets: &mut [f64],
    kernel: &CubicSpline,
    layout: &Layout,
    ops: &mut Operators,
    rows: Range<usize>,
) {
    ops.rebuild(kernel, &layout.x, &layout.vol, rows.clone());
    record_offsets(built_offsets, layout, ops.half(), rows);
}

/// Stores the neighbour offsets of `rows` (see [`Lagrangian::built_offsets`]).
fn record_offsets(out: &mut [f64], layout: &Layout, half: usize, rows: Range<usize>) {
    let (x, first, n) = (&layout.x, layout.first, layout.n);
    for i in rows {
        let g = first + i;
        for k in 0..=2 * half {
            out[k * n + i] = x[g + k - half] - x[g];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::leapfrog::vp_step;
    use super::super::System;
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
            sys.ops
                .grad()
                .apply_add(&sys.p, -0.5 * dt / rho0, &mut sys.v);
            let steps = 40 * REUSE_CHECK_EVERY;
            let n = sys.layout.n;
            for step in 1..=steps {
                let t1 = step as f64 * dt;
                vp_step(&mut sys, t1 - 0.5 * dt, t1, 0..n);
                sys.drift(step, 0..n).unwrap();
            }
            let s = scene.scene();
            let tol = s.numerics.reuse_tolerance * scene.dx();
            let (half, first) = (sys.ops.half(), sys.layout.first);
            let lag = sys.lagrangian.as_ref().expect("lagrangian kinematics");
            let kinds = lag.kinds.as_ref().expect("row kinds with weight reuse");
            let mut odd = 0;
            for i in 0..n {
                let g = first + i;
                for k in 0..=2 * half {
                    let now = sys.layout.x[g + k - half] - sys.layout.x[g];
                    let built = lag.built_offsets[k * n + i];
                    assert!((now - built).abs() <= tol, "{method} row {i} k {k}");
                }
                if kinds.kind[i] == RowKind::General {
                    continue;
                }
                odd += usize::from(kinds.kind[i] == RowKind::Odd);
                let sym: Vec<f64> = (1..=half)
                    .map(|k| lag.built_offsets[(half + k) * n + i])
                    .collect();
                let mut c = vec![0.0; half];
                odd_weights(
                    sys.ops.odd_operator().unwrap(),
                    &sys.kernel,
                    &sym,
                    sys.layout.vol[g],
                    &mut c,
                );
                for op in sys.ops.each() {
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
            let general = kinds
                .kind
                .iter()
                .filter(|&&c| c == RowKind::General)
                .count();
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

    /// A tile takes the least kind of its rows, so the order of the kinds is the
    /// order of what their stencils need: per-row weights serve every row, the
    /// lattice stencil only lattice rows.
    #[test]
    fn a_tile_takes_the_cheapest_stencil_all_its_rows_allow() {
        assert!(RowKind::General < RowKind::Odd && RowKind::Odd < RowKind::Lattice);
        let n = 3 * TILE - 5;
        let mut kinds = RowKinds {
            odd: Operator::Cspm,
            lattice: Vec::new(),
            kind: vec![RowKind::Lattice; n],
            tile: vec![RowKind::General; n.div_ceil(TILE)],
            offsets: Vec::new(),
            sym: Vec::new(),
            weights: Vec::new(),
        };
        kinds.kind[TILE + 3] = RowKind::Odd;
        kinds.kind[2 * TILE + 7] = RowKind::General;
        kinds.retile(0..n);
        assert_eq!(
            kinds.tile,
            [RowKind::Lattice, RowKind::Odd, RowKind::General]
        );
        // A rebuild retiles only the tiles its rows touch.
        kinds.kind[2 * TILE + 7] = RowKind::Lattice;
        kinds.kind[TILE + 3] = RowKind::Lattice;
        kinds.retile(2 * TILE + 7..2 * TILE + 8);
        assert_eq!(
            kinds.tile,
            [RowKind::Lattice, RowKind::Odd, RowKind::Lattice]
        );
    }

    /// The drift's errors are the reasons a report gives: their text is part of
    /// the output.
    #[test]
    fn drift_errors_read_as_the_reported_reasons() {
        assert_eq!(DriftError::Crossed.to_string(), "particles crossed");
        assert_eq!(
            DriftError::Compressed.to_string(),
            "particles compressed beyond the neighbour band"
        );
    }
}
