//! The fused leap-frog step across SIMD lanes: the active fluid rows cut into
//! [`LANES`] equal segments that are stepped side by side, one lane each.
//!
//! Why: in the particles' own order a row's stencil reads its field at 2K
//! unaligned offsets (or, paired, at lane shifts of the vector before), and the
//! step runs at about a cycle per row and field. Held segment-major, row `r` of
//! every segment is one aligned `[f64; LANES]`, its neighbours are whole rows
//! before and after it, and the p and v stencils are plain vector arithmetic.
//!
//! Every row takes exactly the operations of the stencils in the particles' order
//! (`Banded::apply_add_rows`, `Banded::apply_add_pair_rows`) on the same values in
//! the same order, so results are bit for bit those of the plain step
//! (`leapfrog::tests::lanes_are_the_plain_step_to_the_bit`, `tests/skips.rs`).
//!
//! What the lanes hold and when (`Leapfrog` drives it): between two looks at the
//! state itself (`run::Look::State`: snapshots, probes, receivers, the last
//! step; or the active rows changing), the rows
//! `lo..lo + LANES * s` live here and the state's arrays keep the rest: virtual
//! particles, the few rows past the last segment, the quiet rows, and an edge
//! strip of each end of the block, copied both ways each step so that the end
//! rules and the rows past the block read and write the state as usual. At each
//! such look the block is written back ([`Lanes::unload`]); the blow-up watch's
//! largest |p| and energy ([`Lanes::watched`]), its roughness
//! ([`Lanes::roughness`]) and the active-rows scan ([`Lanes::value`]) read the
//! block where it is.
//!
//! Two steps a pass ([`Lanes::two_steps`]): when nothing reads the state between
//! two steps (`run::drive` asks the stepper), the second step's p and v trail the
//! first's in the same pass over the block, so the block crosses from L2 to L1
//! once for both; only the few rows at each segment's ends wait for the first
//! step's end rules and halos. Each row still takes the same operations on the
//! same values.

use std::ops::Range;

use wide::f64x4;

use crate::engine::{max_abs, Watched};

/// Lanes side by side: one AVX-512 register of f64 (two AVX2 ones).
pub(super) const LANES: usize = 8;

/// Lanes of one AVX register.
const HALF: usize = LANES / 2;

/// Fewest rows per segment: below it the copies each step (edge strips and halos)
/// and the reloads at each look outweigh the gain.
const MIN_SEGMENT: usize = 64;

/// Rows of the segments per block of the step: p of a block, then v of the rows
/// K + 1 behind it, while both are in L1 (8 KiB a field). Table 1's solve took
/// 2-3 % less at 128 or 256 rows than at 32, in alternating runs (BENCHMARKS.md
/// "Table 1 on a slower host").
const BLOCK: usize = 128;

/// A field of the block, segment-major: element `l` of row `i` at `i * LANES + l`,
/// each row one 64-byte line (so that no load straddles two).
struct Field {
    buf: Vec<f64>,
    /// Where the first row starts in `buf`: the first 64-byte boundary.
    base: usize,
    len: usize,
}

impl Field {
    fn new(rows: usize) -> Self {
        let len = rows * LANES;
        let buf = vec![0.0; len + LANES];
        // Safe alignment: skip to the first element on a 64-byte boundary (the
        // allocation is 8-aligned, so one of the first eight is).
        let addr = buf.as_ptr() as usize;
        let base = ((64 - addr % 64) % 64) / 8;
        Self { buf, base, len }
    }

    fn get(&self) -> &[f64] {
        &self.buf[self.base..self.base + self.len]
    }

    fn get_mut(&mut self) -> &mut [f64] {
        &mut self.buf[self.base..self.base + self.len]
    }
}

/// The block of rows held segment-major.
pub(super) struct Lanes {
    /// The half width K of both stencils.
    k: usize,
    /// First fluid row held.
    lo: usize,
    /// Rows per segment: lane `j`'s segment is fluid rows `lo + j s..lo + (j + 1) s`.
    s: usize,
    /// Index in the state's arrays of fluid row 0 (the virtual layers before it).
    first: usize,
    /// Rows of each end of the block copied to and from the state each step: the
    /// end rules read and write the boundary particle and the K rows beyond it
    /// (`boundary::End`), and the rows past the block read K rows into it.
    edge: usize,
    /// The antisymmetric stencils `c_1..=c_K`, scaled as the plain step scales them
    /// (`a c_k` for p, `b c_k` for v).
    cp: Vec<f64>,
    cv: Vec<f64>,
    /// Segment row `r` at row `r + K`; K halo rows each side.
    p: Field,
    v: Field,
    /// The rows' volumes (the watch's energy), rows as in `p` without halos.
    vol: Field,
}

impl Lanes {
    /// A block for the active rows `rows` with the stencils `cd` (divergence, times
    /// `a`) and `cg` (gradient, times `b`) of half width `k`, or `None` when the
    /// rows are too few to pay or K is not one the kernels are built for.
    pub(super) fn new(
        rows: &Range<usize>,
        first: usize,
        (cd, a): (&[f64], f64),
        (cg, b): (&[f64], f64),
    ) -> Option<Self> {
        let k = cd.len();
        if !(1..=4).contains(&k) || cg.len() != k {
            return None;
        }
        let s = rows.len() / LANES;
        let edge = 2 * k + 2;
        if s < MIN_SEGMENT.max(2 * (edge + 2 * k)) {
            return None;
        }
        // The coefficients exactly as `Banded::apply_add_odd` scales them.
        let cp = cd.iter().map(|c| a * c).collect();
        let cv = cg.iter().map(|c| b * c).collect();
        Some(Self {
            k,
            lo: rows.start,
            s,
            first,
            edge,
            cp,
            cv,
            p: Field::new(s + 2 * k),
            v: Field::new(s + 2 * k),
            vol: Field::new(s),
        })
    }

    /// Whether [`Lanes::new`] would build this block for `rows` (same rows held).
    pub(super) fn built_for(&self, rows: &Range<usize>) -> bool {
        self.lo == rows.start && self.s == rows.len() / LANES
    }

    /// The fluid rows held.
    pub(super) fn rows(&self) -> Range<usize> {
        self.lo..self.end()
    }

    fn end(&self) -> usize {
        self.lo + LANES * self.s
    }

    /// Index in the state's arrays of segment row `r` of lane `j`.
    fn at(&self, j: usize, r: usize) -> usize {
        self.first + self.lo + j * self.s + r
    }

    /// Takes the block's rows from the state (and the particles' volumes `vol`).
    pub(super) fn load(&mut self, p: &[f64], v: &[f64], vol: &[f64]) {
        let (k, s, start) = (self.k, self.s, self.at(0, 0));
        for (field, state, from) in [
            (&mut self.p, p, k),
            (&mut self.v, v, k),
            (&mut self.vol, vol, 0),
        ] {
            let (rows, _) = field.get_mut().as_chunks_mut::<LANES>();
            let lanes: [&[f64]; LANES] = std::array::from_fn(|j| &state[start + j * s..][..s]);
            for (r, row) in rows[from..from + s].iter_mut().enumerate() {
                *row = std::array::from_fn(|j| lanes[j][r]);
            }
        }
    }

    /// Indices in the state's arrays whose values the block holds and the state
    /// does not (the edge strips are copied both ways each step).
    pub(super) fn stale(&self) -> Range<usize> {
        self.at(0, self.edge)..self.at(LANES - 1, self.s - self.edge)
    }

    /// (p, v) of the particle at index `i` of the state's arrays, one of the
    /// block's rows.
    pub(super) fn value(&self, i: usize) -> (f64, f64) {
        let from = i - self.at(0, 0);
        let (j, r) = (from / self.s, from % self.s);
        let at = (r + self.k) * LANES + j;
        (self.p.get()[at], self.v.get()[at])
    }

    /// The watch's largest |p| over the fluid particles `fluid` and their energy
    /// (`kp p^2 + kv v^2` times the volume, as `System::watch_energy` takes it, in
    /// other partial sums: the same to rounding), the block's rows read here and
    /// the rest from the state `p`, `v`, `vol`.
    pub(super) fn watched(
        &self,
        (p, v, vol): (&[f64], &[f64], &[f64]),
        fluid: Range<usize>,
        (kp, kv): (f64, f64),
    ) -> Watched {
        let (k, s) = (self.k, self.s);
        let block = self.at(0, 0)..self.at(0, 0) + LANES * s;
        let outside = [fluid.start..block.start, block.end..fluid.end];
        let rows = k * LANES..(k + s) * LANES;
        let (hp, hv) = (&self.p.get()[rows.clone()], &self.v.get()[rows]);
        let max_abs_p = outside
            .iter()
            .map(|r| max_abs(&p[r.clone()]))
            .chain([max_abs(hp)])
            .try_fold(0.0f64, |m, x| x.map(|x| m.max(x)));
        let (bp, _) = hp.as_chunks::<LANES>();
        let (bv, _) = hv.as_chunks::<LANES>();
        let (bvol, _) = self.vol.get().as_chunks::<LANES>();
        let mut acc = [0.0; LANES];
        for ((p, v), vol) in bp.iter().zip(bv).zip(bvol) {
            for l in 0..LANES {
                acc[l] += vol[l] * (kp * p[l] * p[l] + kv * v[l] * v[l]);
            }
        }
        let rest: f64 = outside
            .into_iter()
            .flatten()
            .map(|i| vol[i] * (kp * p[i] * p[i] + kv * v[i] * v[i]))
            .sum();
        Watched {
            max_abs_p,
            energy: acc.iter().sum::<f64>() + rest,
            roughness: None,
        }
    }

    /// The watch's roughness over the fluid particles `fluid`: `sum p^2` and
    /// `sum (p_{i+1} - 2 p_i + p_{i-1})^2` as `Layout::roughness` takes them, in
    /// other partial sums (the same to rounding), the block's rows read here
    /// (their neighbours across segments and past the block in the halos, which
    /// the step leaves current for p) and the rest from the state `p` (whose
    /// copies of the block's edge strips are current).
    pub(super) fn roughness(&self, p: &[f64], fluid: Range<usize>) -> (f64, f64) {
        let (k, s) = (self.k, self.s);
        let block = self.at(0, 0)..self.at(0, 0) + LANES * s;
        let (rows, _) = self.p.get().as_chunks::<LANES>();
        let (mut square, mut rough) = ([0.0; LANES], [0.0; LANES]);
        for w in rows[k - 1..k + s + 1].windows(3) {
            for l in 0..LANES {
                let d = w[2][l] - 2.0 * w[1][l] + w[0][l];
                square[l] += w[1][l] * w[1][l];
                rough[l] += d * d;
            }
        }
        let (mut sq, mut ro) = (square.iter().sum::<f64>(), rough.iter().sum::<f64>());
        for i in [fluid.start..block.start, block.end..fluid.end]
            .into_iter()
            .flatten()
        {
            let d = p[i + 1] - 2.0 * p[i] + p[i - 1];
            sq += p[i] * p[i];
            ro += d * d;
        }
        (sq, ro)
    }

    /// Writes the block's rows back to the state.
    pub(super) fn unload(&self, p: &mut [f64], v: &mut [f64]) {
        let (k, s, start) = (self.k, self.s, self.at(0, 0));
        for (field, state) in [(&self.p, p), (&self.v, v)] {
            let (rows, _) = field.get().as_chunks::<LANES>();
            let block = &mut state[start..start + LANES * s];
            let mut lanes: [&mut [f64]; LANES] = {
                let mut rest = block;
                std::array::from_fn(|_| {
                    let (lane, tail) = std::mem::take(&mut rest).split_at_mut(s);
                    rest = tail;
                    lane
                })
            };
            // Tiles of LANES rows, a lane's run of each stored at once (LLVM gathers
            // a tile's columns). Row by row LLVM scatters instead; measured, the
            // two cost about the same (BENCHMARKS.md), and this runs only at the
            // state's looks.
            let (tiles, tail) = rows[k..k + s].as_chunks::<LANES>();
            for (c, tile) in tiles.iter().enumerate() {
                for (j, lane) in lanes.iter_mut().enumerate() {
                    let column: [f64; LANES] = std::array::from_fn(|i| tile[i][j]);
                    lane[c * LANES..(c + 1) * LANES].copy_from_slice(&column);
                }
            }
            let r0 = tiles.len() * LANES;
            for (r, row) in tail.iter().enumerate() {
                for (lane, &x) in lanes.iter_mut().zip(row) {
                    lane[r0 + r] = x;
                }
            }
        }
    }

    /// The edge strips of `which` from the block to the state.
    fn strips_out(&self, which: Which, state: &mut [f64]) {
        let (k, s, e) = (self.k, self.s, self.edge);
        let (a, b) = (self.at(0, 0), self.at(LANES - 1, s - e));
        let rows = self.field(which).get();
        for r in 0..e {
            state[a + r] = rows[(r + k) * LANES];
            state[b + r] = rows[(s - e + r + k) * LANES + LANES - 1];
        }
    }

    /// The edge strips of `which` from the state to the block (an end rule may
    /// have set its boundary particle).
    fn strips_in(&mut self, which: Which, state: &[f64]) {
        let (k, s, e) = (self.k, self.s, self.edge);
        let (a, b) = (self.at(0, 0), self.at(LANES - 1, s - e));
        let rows = self.field_mut(which).get_mut();
        for r in 0..e {
            rows[(r + k) * LANES] = state[a + r];
            rows[(s - e + r + k) * LANES + LANES - 1] = state[b + r];
        }
    }

    /// The halo rows of `which`: each lane's K rows either side from the lanes
    /// beside it, the outer lanes' from the state (virtual particles, quiet rows or
    /// the rows past the block).
    fn halos(&mut self, which: Which, state: &[f64]) {
        let (k, s) = (self.k, self.s);
        let (before, after) = (self.at(0, 0) - k, self.at(LANES - 1, s));
        let rows = self.field_mut(which).get_mut();
        let at = |i: usize, l: usize| i * LANES + l;
        for h in 0..k {
            rows[at(h, 0)] = state[before + h];
            rows[at(s + k + h, LANES - 1)] = state[after + h];
            for j in 1..LANES {
                // Lane j's row -K + h is lane j - 1's row s - K + h; lane j - 1's
                // row s + h is lane j's row h.
                rows[at(h, j)] = rows[at(s + h, j - 1)];
                rows[at(s + k + h, j - 1)] = rows[at(k + h, j)];
            }
        }
    }

    fn field(&self, which: Which) -> &Field {
        match which {
            Which::P => &self.p,
            Which::V => &self.v,
        }
    }

    fn field_mut(&mut self, which: Which) -> &mut Field {
        match which {
            Which::P => &mut self.p,
            Which::V => &mut self.v,
        }
    }

    /// One step of the block, as `leapfrog::fused_step` takes it over the same rows:
    /// `p += a D v` on every row, the state's part by `rest_p` (the rows past the
    /// block) and `ends_p` (the end rules for p), then `v += b G p` likewise with
    /// `rest_v`. The caller then applies the v rules to the state and calls
    /// [`Lanes::after_v_rules`].
    pub(super) fn step(
        &mut self,
        p: &mut [f64],
        v: &mut [f64],
        mut rest_p: impl FnMut(&mut [f64], &[f64]),
        ends_p: impl FnOnce(&mut [f64]),
        mut rest_v: impl FnMut(&mut [f64], &[f64]),
    ) {
        self.halos(Which::V, v);
        // p of every row, and v of most, K + 1 rows behind.
        self.pass(1);
        self.finish_p(p, v, &mut rest_p, ends_p);
        self.finish_v(p, v, self.k + 1, &mut rest_v);
    }

    /// Two steps of the block in one pass over it, each row of each step taking
    /// the operations of [`Lanes::step`] on the same values: the same bits.
    ///
    /// The pass takes p and v of the first step and then, trailing, p and v of
    /// the second on the rows whose stencils lie inside the pass's own results
    /// (every row but [`Lanes::two_steps_edge`]'s at each end of each segment):
    /// the block crosses from L2 to L1 once for the two steps. Then the first
    /// step is finished as [`Lanes::step`] finishes it (its p rules by `ends`
    /// with 0, its v rules by `rules_v` on the state), and the second step's rows
    /// left out are taken with its own (`ends` with 1). Rows the second step
    /// takes in the pass are none that the first step's finish reads or copies:
    /// they start past the edge strips and K rows past the rows the first step's
    /// finish reads. The caller then applies the second step's v rules and calls
    /// [`Lanes::after_v_rules`].
    pub(super) fn two_steps(
        &mut self,
        p: &mut [f64],
        v: &mut [f64],
        mut rest_p: impl FnMut(&mut [f64], &[f64]),
        mut ends_p: impl FnMut(&mut [f64], usize),
        mut rest_v: impl FnMut(&mut [f64], &[f64]),
        rules_v: impl FnOnce(&mut [f64], &[f64]),
    ) {
        let (k, s) = (self.k, self.s);
        self.halos(Which::V, v);
        self.pass(3);
        self.finish_p(p, v, &mut rest_p, |p| ends_p(p, 0));
        self.finish_v(p, v, k + 1, &mut rest_v);
        rules_v(v, p);
        self.after_v_rules(v);
        let (wp, wv) = Self::two_steps_edge(k);
        self.halos(Which::V, v);
        for rows in [0..wp, s - wp..s] {
            self.rows_of(Which::P, rows);
        }
        self.finish_p(p, v, &mut rest_p, |p| ends_p(p, 1));
        self.finish_v(p, v, wv, &mut rest_v);
    }

    /// Rows at each end of each segment that the second of [`Lanes::two_steps`]
    /// takes after the pass: (p, v). p of the second step reads v of the first
    /// at K rows either side, and the first's v is K + 1 rows short of each end
    /// in the pass (2K + 1); the edge strips, 2K + 2 rows, are copied by the
    /// first step's finish. v reads the second step's p at K rows either side.
    /// `Lanes::new` makes segments of at least 8K + 4 rows: the pass's rows of
    /// every level are never empty.
    fn two_steps_edge(k: usize) -> (usize, usize) {
        let wp = 2 * k + 2;
        (wp, wp + k)
    }

    /// The p part of a step past the pass: the state's rows past the block
    /// (`rest_p`, reading the old v of the block's last K rows, which the strip
    /// copied last step), then the ends' p rules (`ends_p`) on the state, their
    /// boundary particles back, and the p halos.
    fn finish_p(
        &mut self,
        p: &mut [f64],
        v: &[f64],
        rest_p: &mut impl FnMut(&mut [f64], &[f64]),
        ends_p: impl FnOnce(&mut [f64]),
    ) {
        rest_p(p, v);
        self.strips_out(Which::P, p);
        ends_p(p);
        self.strips_in(Which::P, p);
        self.halos(Which::P, p);
    }

    /// The v part of a step past the pass: v of the `w` rows at each segment's
    /// ends (they read the halos, and the boundary particle an end rule may have
    /// set), the state's rows past the block (`rest_v`) and the v strips out.
    fn finish_v(
        &mut self,
        p: &[f64],
        v: &mut [f64],
        w: usize,
        rest_v: &mut impl FnMut(&mut [f64], &[f64]),
    ) {
        let s = self.s;
        for rows in [0..w, s - w..s] {
            self.rows_of(Which::V, rows);
        }
        rest_v(v, p);
        self.strips_out(Which::V, v);
    }

    /// After the caller's v rules on the state: their boundary particles back into
    /// the block.
    pub(super) fn after_v_rules(&mut self, v: &[f64]) {
        self.strips_in(Which::V, v);
    }

    /// One pass over the block: p of segment rows `0..s`, and trailing it the
    /// `levels` after it, block by block (1: v of the same step on rows
    /// `K + 1..s - K - 1`; 3: also p and v of the next step on the rows
    /// `wp..s - wp` and `wv..s - wv`, [`Lanes::two_steps_edge`]). Each row is
    /// taken once every row its stencil reads holds the level it needs, and
    /// before any row still to come reads its old value: row i reads rows up to
    /// i + K of the level before, so each level trails that one by K rows (the
    /// first v by K + 1). The rows left out read a halo or a row an end rule may
    /// set after the pass.
    fn pass(&mut self, levels: usize) {
        match self.k {
            1 => self.pass_k::<1, 3>(levels),
            2 => self.pass_k::<2, 5>(levels),
            3 => self.pass_k::<3, 7>(levels),
            _ => self.pass_k::<4, 9>(levels),
        }
    }

    fn pass_k<const K: usize, const W: usize>(&mut self, levels: usize) {
        let s = self.s;
        let (cp, cv): ([f64; K], [f64; K]) = (
            std::array::from_fn(|k| self.cp[k]),
            std::array::from_fn(|k| self.cv[k]),
        );
        let (wp, wv) = Self::two_steps_edge(K);
        let (p, v) = (self.p.get_mut(), self.v.get_mut());
        let his = &[s - K - 1, s - wp, s - wv][..levels];
        let mut done = [K + 1, wp, wv];
        let done = &mut done[..levels];
        let mut r = 0;
        while r < s {
            let e = (r + BLOCK).min(s);
            odd_rows::<K, W>(&cp, v, p, r + K..e + K);
            let mut ahead = e.saturating_sub(1);
            for (level, (done, &hi)) in done.iter_mut().zip(his).enumerate() {
                let to = ahead.saturating_sub(K).min(hi);
                if to > *done {
                    let (c, f, out) = if level == 1 {
                        (&cp, &*v, &mut *p)
                    } else {
                        (&cv, &*p, &mut *v)
                    };
                    odd_rows::<K, W>(c, f, out, *done + K..to + K);
                    *done = to;
                }
                ahead = *done;
            }
            r = e;
        }
        debug_assert_eq!(done, his);
    }

    /// `which` of segment rows `rows` (one stencil, from the other field).
    fn rows_of(&mut self, which: Which, rows: Range<usize>) {
        let k = self.k;
        let (p, v) = (self.p.get_mut(), self.v.get_mut());
        let (c, f, out) = match which {
            Which::P => (&self.cp, &*v, p),
            Which::V => (&self.cv, &*p, v),
        };
        let at = rows.start + k..rows.end + k;
        match k {
            1 => odd_rows::<1, 3>(&std::array::from_fn(|i| c[i]), f, out, at),
            2 => odd_rows::<2, 5>(&std::array::from_fn(|i| c[i]), f, out, at),
            3 => odd_rows::<3, 7>(&std::array::from_fn(|i| c[i]), f, out, at),
            _ => odd_rows::<4, 9>(&std::array::from_fn(|i| c[i]), f, out, at),
        }
    }
}

#[derive(Clone, Copy)]
enum Which {
    P,
    V,
}

/// `out[i] += sum_k c_k (f[i + k] - f[i - k])` for the rows `rows` (indices of
/// the field, halos included), every lane: the first term first, as
/// `Banded::apply_add_odd` sums a row.
///
/// The 2K + 1 rows a row reads are a ring of SIMD values, so that each row of
/// `f` is loaded once. Read from memory at each use (LLVM shared the loads of two
/// rows at most, and its SLP pass shuffles lanes when asked to keep a window of
/// plain arrays), a row took about 2K loads of `f` where it needs one, and the
/// load ports, not the arithmetic, bounded the step (BENCHMARKS.md "The lanes'
/// window in registers").
#[inline(always)]
fn odd_rows<const K: usize, const W: usize>(
    c: &[f64; K],
    f: &[f64],
    out: &mut [f64],
    rows: Range<usize>,
) {
    debug_assert_eq!(W, 2 * K + 1);
    // A row takes K subtracts, K multiplies and K adds: two thirds of its work on
    // the add ports, one third on the multiply ports. `x * 1 + y` is `y + x` to
    // the bit (one rounding of the exact sum, fused or not: `wide` multiplies
    // and adds where the target has no FMA), so about K / 2 of the adds move to
    // the multiply-add ports unchanged: the last one and the first K / 2 - 1 of
    // the sum. The 1 is opaque, or LLVM folds the multiply-add back into an add.
    if rows.is_empty() {
        return;
    }
    let one = f64x4::splat(std::hint::black_box(1.0));
    let c: [f64x4; K] = std::array::from_fn(|k| f64x4::splat(c[k]));
    let (f, _) = f.as_chunks::<LANES>();
    let (out, _) = out.as_chunks_mut::<LANES>();
    let f = &f[rows.start - K..rows.end + K];
    let out = &mut out[rows];
    // The 2K + 1 rows `r - K..=r + K` in a ring, row `r - K + j` at
    // `ring[(u + j) % W]` for the `u`-th row of a turn of W rows: unrolled, every
    // index is a constant, and no value moves between registers. Half a row at a
    // time (four lanes, one AVX register), or the ring and the weights outgrow
    // the 16 registers and spill. Sized for the widest K.
    for h in [0, HALF] {
        let load = |x: &[f64; LANES]| f64x4::from([x[h], x[h + 1], x[h + 2], x[h + 3]]);
        let mut ring = [f64x4::ZERO; 9];
        for j in 0..2 * K {
            ring[j] = load(&f[j]);
        }
        let row = |ring: &mut [f64x4; 9], u: usize, new: &[f64; LANES], o: &mut [f64; LANES]| {
            let at = |j: usize| (u + j) % W;
            ring[at(2 * K)] = load(new);
            let mut s = c[0] * (ring[at(K + 1)] - ring[at(K - 1)]);
            for k in 1..K {
                let t = c[k] * (ring[at(K + 1 + k)] - ring[at(K - 1 - k)]);
                s = if k < K / 2 { t.mul_add(one, s) } else { s + t };
            }
            let s = s.mul_add(one, load(o)).to_array();
            o[h..h + HALF].copy_from_slice(&s);
        };
        let (turns, tail) = out.as_chunks_mut::<W>();
        let (new, _) = f[2 * K..].as_chunks::<W>();
        for (o, new) in turns.iter_mut().zip(new) {
            for u in 0..W {
                row(&mut ring, u, &new[u], &mut o[u]);
            }
        }
        // The last rows as a turn cut short, so that `u` stays a constant: with a
        // variable one the ring lives in memory, and the few rows at the
        // segments' ends that the step takes alone ran at a third of the speed.
        let new = &f[2 * K + W * turns.len()..];
        for u in 0..W {
            if let (Some(o), Some(new)) = (tail.get_mut(u), new.get(u)) {
                row(&mut ring, u, new, o);
            }
        }
    }
}
