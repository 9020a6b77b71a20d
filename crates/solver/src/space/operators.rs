//! First derivatives over a cloud of particles in `D` dimensions, written once:
//! neighbours from cell lists (never all pairs), each row's weights in
//! compressed rows, and the constant stencil in opposite pairs that every row of
//! an undisturbed lattice shares.
//!
//! Under `grad_i W_ij = dW(r_i - r_j)/dr_i` (see `kernel`), with volumes `V_j`:
//!
//! - `cspm` (eq. 29 per direction, the diagonal correction): `f_d,i = sum_j V_j
//!   (f_j - f_i) W_d / sum_j V_j (x_d,j - x_d,i) W_d`; exact for linear f on a
//!   lattice.
//! - `cspm-full`: `grad f = A^-1 sum_j V_j (f_j - f_i) grad W` with the corrective
//!   matrix `A = sum_j V_j grad W (r_j - r_i)^T`: exact for linear f on any
//!   cloud, one D x D inverse per row.
//! - `sph`: the gradient `sum_j V_j (f_i + f_j) grad W` (eq. 19 linearised) and
//!   the divergence `sum_j V_j (v_j - v_i) . grad W` (eq. 17).
//!
//! The plane's operators (`crate::plane::operators`) are these at D = 2, with
//! the plane's own row kernels and lattice stencil; in the plane the sums run in
//! the order and the inverse is the closed form the 2D operators always had, so
//! every 2D result kept its bits.

// An axis indexes several arrays at once (positions, weights, sums): index
// loops over `0..D` say so more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

use crate::kernel::CubicSpline;

/// The derivative a method takes (in any dimension).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Derivative {
    /// CSPM per direction (diagonal correction).
    Cspm,
    /// CSPM with the full D x D corrective matrix.
    CspmFull,
    /// SPH's symmetric gradient.
    SphGradient,
    /// SPH's divergence (difference form).
    SphDivergence,
}

impl Derivative {
    /// The gradient a run of `method` takes, and its divergence where that is
    /// another operator (`None`: the gradient's weights serve).
    pub fn of(method: crate::scene::Method) -> (Self, Option<Self>) {
        use crate::scene::Method;
        match method {
            Method::Cspm => (Self::Cspm, None),
            Method::CspmFull | Method::CspmStable => (Self::CspmFull, None),
            _ => (Self::SphGradient, Some(Self::SphDivergence)),
        }
    }
}

/// Particles: positions by axis, m, and volumes, m^D.
#[derive(Debug, Clone, PartialEq)]
pub struct Cloud<const D: usize> {
    /// Coordinate `d` of every particle, m.
    pub pos: [Vec<f64>; D],
    /// Volume of every particle, m^D.
    pub vol: Vec<f64>,
}

impl<const D: usize> Default for Cloud<D> {
    fn default() -> Self {
        Self {
            pos: std::array::from_fn(|_| Vec::new()),
            vol: Vec::new(),
        }
    }
}

impl<const D: usize> Cloud<D> {
    /// Particles.
    pub fn len(&self) -> usize {
        self.vol.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.vol.is_empty()
    }

    /// Particle `i`'s position.
    pub fn at(&self, i: usize) -> [f64; D] {
        std::array::from_fn(|d| self.pos[d][i])
    }

    /// Appends a particle.
    pub fn push(&mut self, x: [f64; D], vol: f64) {
        for (d, x) in x.into_iter().enumerate() {
            self.pos[d].push(x);
        }
        self.vol.push(vol);
    }
}

/// A uniform grid of cubic cells over a cloud: the particles within a radius of
/// a point are in the 3^D cells around it when the cell is at least that radius.
pub struct CellList<const D: usize> {
    cell: f64,
    lo: [f64; D],
    n: [usize; D],
    /// Particles by cell, the first axis fastest.
    start: Vec<usize>,
    items: Vec<usize>,
}

impl<const D: usize> CellList<D> {
    /// Bins the cloud's particles in cells of side `cell`.
    pub fn new(cloud: &Cloud<D>, cell: f64) -> Self {
        let lo: [f64; D] =
            std::array::from_fn(|d| cloud.pos[d].iter().copied().fold(f64::INFINITY, f64::min));
        let hi: [f64; D] = std::array::from_fn(|d| {
            cloud.pos[d]
                .iter()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
        });
        let n: [usize; D] = std::array::from_fn(|d| ((hi[d] - lo[d]) / cell).floor() as usize + 1);
        let cells: usize = n.iter().product();
        let at = |i: usize| {
            let mut c = 0;
            for d in (0..D).rev() {
                let k = (((cloud.pos[d][i] - lo[d]) / cell).floor() as usize).min(n[d] - 1);
                c = c * n[d] + k;
            }
            c
        };
        let mut count = vec![0usize; cells + 1];
        for i in 0..cloud.len() {
            count[at(i) + 1] += 1;
        }
        for c in 1..count.len() {
            count[c] += count[c - 1];
        }
        let start = count.clone();
        let mut fill = count;
        let mut items = vec![0; cloud.len()];
        for i in 0..cloud.len() {
            let c = at(i);
            items[fill[c]] = i;
            fill[c] += 1;
        }
        Self {
            cell,
            lo,
            n,
            start,
            items,
        }
    }

    /// Every particle in the cells around `x` (a superset of those within one
    /// cell side), in index order.
    pub fn around(&self, x: [f64; D], out: &mut Vec<usize>) {
        out.clear();
        let centre: [isize; D] =
            std::array::from_fn(|d| ((x[d] - self.lo[d]) / self.cell).floor() as isize);
        let mut step = [-1isize; D];
        'cells: loop {
            let mut c = 0usize;
            let mut inside = true;
            for d in (0..D).rev() {
                let k = centre[d] + step[d];
                if k < 0 || k as usize >= self.n[d] {
                    inside = false;
                    break;
                }
                c = c * self.n[d] + k as usize;
            }
            if inside {
                out.extend_from_slice(&self.items[self.start[c]..self.start[c + 1]]);
            }
            for s in step.iter_mut() {
                if *s < 1 {
                    *s += 1;
                    continue 'cells;
                }
                *s = -1;
            }
            break;
        }
        out.sort_unstable();
    }
}

/// The weights of one derivative over a set of rows, in compressed rows:
/// `(D_d f)_r = sum_k w[d][k] f[col[k]]` for k in `start[r]..start[r+1]`. Row r
/// is particle `rows[r]`; the diagonal is an entry like any.
#[derive(Debug, Clone, PartialEq)]
pub struct Weights<const D: usize> {
    /// The particle of each row.
    pub rows: Vec<usize>,
    pub(crate) start: Vec<usize>,
    pub(crate) col: Vec<usize>,
    pub(crate) w: [Vec<f64>; D],
}

/// The inverse of a D x D matrix in closed form (D <= 3): in the plane
/// `[[d, -b], [-c, a]] / (ad - bc)`, the arithmetic of the 2D operators.
fn inverse<const D: usize>(a: &[[f64; D]; D]) -> [[f64; D]; D] {
    let mut out = [[0.0; D]; D];
    match D {
        1 => out[0][0] = 1.0 / a[0][0],
        2 => {
            let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
            out[0][0] = a[1][1] / det;
            out[0][1] = -a[0][1] / det;
            out[1][0] = -a[1][0] / det;
            out[1][1] = a[0][0] / det;
        }
        3 => {
            // The adjugate over the determinant.
            let m = |r: usize, c: usize| a[r % 3][c % 3];
            let cof = |r: usize, c: usize| {
                m(r + 1, c + 1) * m(r + 2, c + 2) - m(r + 1, c + 2) * m(r + 2, c + 1)
            };
            let det = a[0][0] * cof(0, 0) + a[0][1] * cof(0, 1) + a[0][2] * cof(0, 2);
            for (r, row) in out.iter_mut().enumerate() {
                for (c, x) in row.iter_mut().enumerate() {
                    *x = cof(c, r) / det;
                }
            }
        }
        _ => panic!("the corrective matrix is inverted for 1, 2 and 3 dimensions"),
    }
    out
}

/// `sum_b m[a][b] g[b]`, from the first term (no `0 +`, so a zero keeps its sign).
fn times<const D: usize>(m: &[f64; D], g: &[f64; D]) -> f64 {
    let mut s = m[0] * g[0];
    for b in 1..D {
        s += m[b] * g[b];
    }
    s
}

impl<const D: usize> Weights<D> {
    /// The weights of `op` for the particles `rows` of `cloud`, with neighbours
    /// from `cells` (cells at least the kernel's support wide).
    pub fn build(
        op: Derivative,
        kernel: &CubicSpline,
        cloud: &Cloud<D>,
        cells: &CellList<D>,
        rows: &[usize],
    ) -> Self {
        let support = kernel.support();
        let mut out = Self {
            rows: rows.to_vec(),
            start: Vec::with_capacity(rows.len() + 1),
            col: Vec::new(),
            w: std::array::from_fn(|_| Vec::new()),
        };
        let mut near = Vec::new();
        out.start.push(0);
        for &i in rows {
            let xi = cloud.at(i);
            cells.around(xi, &mut near);
            // Raw kernel gradients, their sums and the corrective matrix's moments.
            let first = out.col.len();
            let mut a = [[0.0; D]; D];
            let mut s = [0.0; D];
            let mut diag_at = None;
            for &j in &near {
                if j == i {
                    diag_at = Some(out.col.len());
                    out.col.push(i);
                    for w in out.w.iter_mut() {
                        w.push(0.0);
                    }
                    continue;
                }
                let e: [f64; D] = std::array::from_fn(|d| cloud.pos[d][j] - xi[d]);
                if crate::kernel::distance(e) >= support {
                    continue;
                }
                let g = kernel.grad_d(e.map(|x| -x)).map(|g| cloud.vol[j] * g);
                for r in 0..D {
                    for c in 0..D {
                        a[r][c] += g[r] * e[c];
                    }
                    s[r] += g[r];
                    out.w[r].push(g[r]);
                }
                out.col.push(j);
            }
            let diag_at = diag_at.expect("a row's own particle is among its neighbours");
            let range = first..out.col.len();
            match op {
                Derivative::Cspm => {
                    for d in 0..D {
                        let inv = 1.0 / a[d][d];
                        for k in range.clone() {
                            out.w[d][k] *= inv;
                        }
                        out.w[d][diag_at] = -s[d] * inv;
                    }
                }
                Derivative::CspmFull => {
                    // grad f = A^-1 b, b the raw sums: each neighbour's weights
                    // are A^-1 times its raw gradient.
                    let inv = inverse(&a);
                    for k in range.clone() {
                        let g: [f64; D] = std::array::from_fn(|d| out.w[d][k]);
                        for d in 0..D {
                            out.w[d][k] = times(&inv[d], &g);
                        }
                    }
                    for d in 0..D {
                        out.w[d][diag_at] = -times(&inv[d], &s);
                    }
                }
                Derivative::SphGradient => {
                    for d in 0..D {
                        out.w[d][diag_at] = s[d];
                    }
                }
                Derivative::SphDivergence => {
                    for d in 0..D {
                        out.w[d][diag_at] = -s[d];
                    }
                }
            }
            out.start.push(out.col.len());
        }
        out
    }

    /// Rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Row `r`'s entries: `(column, weights by axis)`.
    pub fn row(&self, r: usize) -> impl Iterator<Item = (usize, [f64; D])> + '_ {
        (self.start[r]..self.start[r + 1])
            .map(move |k| (self.col[k], std::array::from_fn(|d| self.w[d][k])))
    }

    /// `(D f)_r` for row `r`: the gradient of `f` there.
    pub fn grad_at(&self, r: usize, f: &[f64]) -> [f64; D] {
        let mut g = [0.0; D];
        for k in self.start[r]..self.start[r + 1] {
            let v = f[self.col[k]];
            for (d, g) in g.iter_mut().enumerate() {
                *g += self.w[d][k] * v;
            }
        }
        g
    }

    /// The stencil in opposite pairs of row `r`, its neighbours' offsets on a
    /// lattice of spacing `dx` (`offset(j)` gives column `j`'s), if every weight's
    /// opposite is its negative and the diagonal zero, each within `tol` of the
    /// largest weight. Pairs whose weights are all within `tol` of zero drop.
    pub fn pairs(
        &self,
        r: usize,
        offset: impl Fn(usize) -> [isize; D],
        tol: f64,
    ) -> Option<Pairs<D>> {
        let entries: Vec<([isize; D], [f64; D])> =
            self.row(r).map(|(j, w)| (offset(j), w)).collect();
        let scale = entries
            .iter()
            .flat_map(|(_, w)| w.iter())
            .fold(0.0f64, |m, w| m.max(w.abs()));
        let zero = |w: &[f64; D]| w.iter().all(|w| w.abs() <= tol * scale);
        let mut out = Pairs {
            offsets: Vec::new(),
            w: std::array::from_fn(|_| Vec::new()),
        };
        for (o, w) in &entries {
            let neg = o.map(|x| -x);
            if *o == [0; D] || o < &neg {
                // The diagonal, or the second of a pair (its first is `neg`).
                if (*o == [0; D] || !entries.iter().any(|(q, _)| *q == neg)) && !zero(w) {
                    return None;
                }
                continue;
            }
            let Some((_, wn)) = entries.iter().find(|(q, _)| *q == neg) else {
                if zero(w) {
                    continue;
                }
                return None;
            };
            if (0..D).any(|d| (w[d] + wn[d]).abs() > tol * scale) {
                return None;
            }
            if zero(w) {
                continue;
            }
            out.offsets.push(*o);
            for d in 0..D {
                out.w[d].push(w[d]);
            }
        }
        Some(out)
    }
}

/// A constant antisymmetric stencil, half its neighbours: `(D_d f)_i = sum_k
/// w[d][k] (f[i + o_k] - f[i - o_k])`, each `o_k` the greater of its pair.
#[derive(Debug, Clone, PartialEq)]
pub struct Pairs<const D: usize> {
    /// Lattice offsets `o_k`, in the row's order.
    pub offsets: Vec<[isize; D]>,
    /// Weights by axis at `o_k` (`-o_k` has their negatives).
    pub w: [Vec<f64>; D],
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn jittered<const D: usize>(n: usize, dx: f64, jitter: f64) -> Cloud<D> {
        let mut c = Cloud::default();
        let total = n.pow(D as u32);
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut u = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for i in 0..total {
            let mut rest = i;
            let x: [f64; D] = std::array::from_fn(|_| {
                let k = rest % n;
                rest /= n;
                k as f64 * dx
            });
            let x = x.map(|x| x + jitter * dx * u());
            c.push(x, dx.powi(D as i32));
        }
        c
    }

    /// cspm-full is exact for linear fields on any cloud, in every dimension;
    /// cspm on a lattice.
    #[test]
    fn linear_fields_are_differentiated_exactly() {
        fn check<const D: usize>(jitter: f64, op: Derivative) {
            let c: Cloud<D> = jittered(7, 0.4, jitter);
            let k = CubicSpline::of_dims::<D>(1.45 * 0.4);
            let cells = CellList::new(&c, k.support());
            // Interior rows: their supports are full.
            let rows: Vec<usize> = (0..c.len())
                .filter(|&i| c.at(i).iter().all(|&x| (1.1..=1.3).contains(&x)))
                .collect();
            assert!(!rows.is_empty());
            let wts = Weights::build(op, &k, &c, &cells, &rows);
            let slope: [f64; D] = std::array::from_fn(|d| 0.7 - 0.4 * d as f64);
            let f: Vec<f64> = (0..c.len())
                .map(|i| 2.0 + (0..D).map(|d| slope[d] * c.pos[d][i]).sum::<f64>())
                .collect();
            for r in 0..rows.len() {
                let g = wts.grad_at(r, &f);
                for d in 0..D {
                    assert!(
                        (g[d] - slope[d]).abs() < 1e-11,
                        "D={D} {op:?} row {r}: {g:?}"
                    );
                }
            }
        }
        check::<1>(0.0, Derivative::Cspm);
        check::<2>(0.0, Derivative::Cspm);
        check::<3>(0.0, Derivative::Cspm);
        check::<2>(0.25, Derivative::CspmFull);
        check::<3>(0.25, Derivative::CspmFull);
        check::<3>(0.0, Derivative::CspmFull);
    }

    #[test]
    fn the_inverse_inverts() {
        let a = [[2.0, 0.3, -0.1], [0.2, 1.5, 0.4], [-0.3, 0.1, 3.0]];
        let inv = inverse(&a);
        for r in 0..3 {
            for c in 0..3 {
                let e: f64 = (0..3).map(|k| a[r][k] * inv[k][c]).sum();
                assert!((e - if r == c { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }

    /// A lattice's row is a stencil in opposite pairs, and it differentiates as
    /// the row does.
    #[test]
    fn a_lattice_row_goes_in_opposite_pairs() {
        let n = 9;
        let c: Cloud<3> = jittered(n, 0.5, 0.0);
        let k = CubicSpline::space(1.45 * 0.5);
        let cells = CellList::new(&c, k.support());
        let centre = (n / 2) * (1 + n + n * n);
        let wts = Weights::build(Derivative::Cspm, &k, &c, &cells, &[centre]);
        let idx = |i: usize| {
            [
                (i % n) as isize,
                (i / n % n) as isize,
                (i / (n * n)) as isize,
            ]
        };
        let ci = idx(centre);
        let pairs = wts
            .pairs(0, |j| std::array::from_fn(|d| idx(j)[d] - ci[d]), 1e-12)
            .expect("a lattice row is antisymmetric");
        let f: Vec<f64> = (0..c.len()).map(|i| (0.3 * i as f64).cos()).collect();
        let at = |o: [isize; 3]| {
            let q: [isize; 3] = std::array::from_fn(|d| ci[d] + o[d]);
            f[(q[0] + q[1] * n as isize + q[2] * (n * n) as isize) as usize]
        };
        let g = wts.grad_at(0, &f);
        for d in 0..3 {
            let s: f64 = pairs
                .offsets
                .iter()
                .zip(&pairs.w[d])
                .map(|(&o, w)| w * (at(o) - at(o.map(|x| -x))))
                .sum();
            assert!(
                (s - g[d]).abs() < 1e-12 * g[d].abs().max(1.0),
                "axis {d}: {s} vs {}",
                g[d]
            );
        }
    }
}
