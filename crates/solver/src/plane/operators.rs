//! First derivatives in the plane over a cloud of particles: neighbour lists from
//! cell lists (never all pairs), the weights of each row in compressed rows, and
//! the constant stencil every row shares on an undisturbed lattice.
//!
//! Under `grad_i W_ij = dW(r_i - r_j)/dr_i` (see `kernel`), with volumes `V_j`:
//!
//! - `cspm` (eq. 29 applied per direction, the diagonal form of Chen et al.):
//!   `f_x,i = sum_j V_j (f_j - f_i) W_x / sum_j V_j (x_j - x_i) W_x`, and likewise
//!   in y. Exact for linear f on a lattice; on disordered particles the cross
//!   moments it leaves out make it inconsistent.
//! - `cspm-full` (the full corrective matrix): `[f_x, f_y] = A^-1 sum_j V_j (f_j -
//!   f_i) grad W` with `A = sum_j V_j grad W (r_j - r_i)^T`: exact for linear f on
//!   any distribution (first-order consistent), one 2x2 inverse per row.
//! - `sph`: the gradient `sum_j V_j (f_i + f_j) grad W` (eq. 19 linearised) and the
//!   divergence `sum_j V_j (v_j - v_i) . grad W` (eq. 17, sign as in 1D).

pub use crate::space::operators::Derivative;

/// Particles in the plane: `pos[0]` and `pos[1]` their x and y, m, and volumes,
/// m^2 (the cloud of any dimension at D = 2).
pub type Cloud = crate::space::operators::Cloud<2>;

/// A uniform grid of square cells over a cloud: the particles within a radius of
/// a point are in the 3 x 3 cells around it when the cell is at least that radius.
pub type CellList = crate::space::operators::CellList<2>;

/// The weights of one derivative over a set of rows, in compressed rows:
/// `(D_x f)_r = sum_k wx[k] f[col[k]]` for k in `start[r]..start[r+1]`, and
/// likewise in y (`w[0]`, `w[1]`): the weights of any dimension at D = 2, built
/// by [`crate::space::operators::Weights::build`].
pub type Weights = crate::space::operators::Weights<2>;

/// A constant stencil: every row's weights at the same index offsets.
#[derive(Debug, Clone, PartialEq)]
pub struct Stencil {
    /// Index offsets from the row's particle.
    pub offsets: Vec<isize>,
    /// x weights at those offsets.
    pub wx: Vec<f64>,
    /// y weights.
    pub wy: Vec<f64>,
}

/// A constant antisymmetric stencil, half its neighbours: `(D_x f)_i = sum_k
/// wx_k (f[i + o_k] - f[i - o_k])` and likewise in y, every `o_k > 0`. A
/// lattice's stencil is one to within the rounding of the positions: the
/// kernel's gradient is odd, the corrective matrix the same on both sides, and
/// the diagonal the (cancelled) sum of the rest.
#[derive(Debug, Clone, PartialEq)]
pub struct Pairs {
    /// The offsets `o_k > 0`, in the stencil's order.
    pub offsets: Vec<isize>,
    /// x weights at `o_k` (`-o_k` has their negatives).
    pub wx: Vec<f64>,
    /// y weights.
    pub wy: Vec<f64>,
}

impl Stencil {
    /// The stencil as opposite pairs, if every weight's opposite is its negative
    /// and the diagonal zero, each within `tol` of the largest weight: each pair
    /// then takes the `+o` weight, and the diagonal drops.
    pub fn antisymmetric(&self, tol: f64) -> Option<Pairs> {
        let scale = self
            .wx
            .iter()
            .chain(&self.wy)
            .fold(0.0f64, |m, w| m.max(w.abs()));
        let at = |o: isize| self.offsets.iter().position(|&q| q == o);
        let zero = |k: usize| self.wx[k].abs() <= tol * scale && self.wy[k].abs() <= tol * scale;
        let mut out = Pairs {
            offsets: Vec::new(),
            wx: Vec::new(),
            wy: Vec::new(),
        };
        for (k, &o) in self.offsets.iter().enumerate() {
            let opposite = match (o, at(-o)) {
                (0, _) if zero(k) => continue,
                (0, _) => return None,
                (_, Some(m)) => m,
                (_, None) if zero(k) => continue,
                (_, None) => return None,
            };
            let odd = (self.wx[k] + self.wx[opposite]).abs() <= tol * scale
                && (self.wy[k] + self.wy[opposite]).abs() <= tol * scale;
            if !odd {
                return None;
            }
            if o > 0 {
                out.offsets.push(o);
                out.wx.push(self.wx[k]);
                out.wy.push(self.wy[k]);
            }
        }
        Some(out)
    }
}

/// Rows whose weights differ by less than this (relative to the row's largest)
/// share a stencil.
const UNIFORM_TOLERANCE: f64 = 1e-12;

/// The plane's row kernels: both components at once, in the order the 2D run
/// has always summed them.
impl Weights {
    /// `out_x[r] += alpha (D_x f)_r` and `out_y[r] += alpha (D_y f)_r`.
    pub fn grad_add(&self, f: &[f64], alpha: f64, out_x: &mut [f64], out_y: &mut [f64]) {
        for r in 0..self.rows.len() {
            let (mut gx, mut gy) = (0.0, 0.0);
            for k in self.start[r]..self.start[r + 1] {
                let v = f[self.col[k]];
                gx += self.w[0][k] * v;
                gy += self.w[1][k] * v;
            }
            out_x[r] += alpha * gx;
            out_y[r] += alpha * gy;
        }
    }

    /// `out_x[k] += alpha (D_x f)_r` and likewise in y, for the rows `r` of
    /// `rows`, `k = r - rows.start` (a block of rows, as a parallel step takes).
    pub fn grad_rows(
        &self,
        rows: std::ops::Range<usize>,
        f: &[f64],
        alpha: f64,
        out_x: &mut [f64],
        out_y: &mut [f64],
    ) {
        let first = rows.start;
        for r in rows {
            let (mut gx, mut gy) = (0.0, 0.0);
            for k in self.start[r]..self.start[r + 1] {
                let v = f[self.col[k]];
                gx += self.w[0][k] * v;
                gy += self.w[1][k] * v;
            }
            out_x[r - first] += alpha * gx;
            out_y[r - first] += alpha * gy;
        }
    }

    /// `out[k] += alpha (D_x vx + D_y vy)_r` for the rows `r` of `rows`, `k = r -
    /// rows.start`.
    pub fn div_rows(
        &self,
        rows: std::ops::Range<usize>,
        vx: &[f64],
        vy: &[f64],
        alpha: f64,
        out: &mut [f64],
    ) {
        let first = rows.start;
        for r in rows {
            let mut d = 0.0;
            for k in self.start[r]..self.start[r + 1] {
                d += self.w[0][k] * vx[self.col[k]] + self.w[1][k] * vy[self.col[k]];
            }
            out[r - first] += alpha * d;
        }
    }

    /// Stored weights (entries over all rows).
    pub fn entries(&self) -> usize {
        self.col.len()
    }

    /// `out[r] += alpha (D_x vx + D_y vy)_r`.
    pub fn div_add(&self, vx: &[f64], vy: &[f64], alpha: f64, out: &mut [f64]) {
        for (r, o) in out.iter_mut().enumerate().take(self.rows.len()) {
            let mut d = 0.0;
            for k in self.start[r]..self.start[r + 1] {
                d += self.w[0][k] * vx[self.col[k]] + self.w[1][k] * vy[self.col[k]];
            }
            *o += alpha * d;
        }
    }

    /// The stencil every row shares, if every row has its neighbours at the same
    /// index offsets with the same weights (an undisturbed lattice away from
    /// anything that breaks it).
    pub fn uniform(&self) -> Option<Stencil> {
        let r0 = *self.rows.first()?;
        let first = self.start[0]..self.start[1];
        let offsets: Vec<isize> = self.col[first.clone()]
            .iter()
            .map(|&j| j as isize - r0 as isize)
            .collect();
        let scale = self.w[0][first.clone()]
            .iter()
            .chain(&self.w[1][first.clone()])
            .fold(0.0f64, |m, w| m.max(w.abs()));
        for r in 1..self.rows.len() {
            let range = self.start[r]..self.start[r + 1];
            if range.len() != offsets.len() {
                return None;
            }
            for (n, k) in range.enumerate() {
                let same = self.col[k] as isize - self.rows[r] as isize == offsets[n]
                    && (self.w[0][k] - self.w[0][first.start + n]).abs()
                        <= UNIFORM_TOLERANCE * scale
                    && (self.w[1][k] - self.w[1][first.start + n]).abs()
                        <= UNIFORM_TOLERANCE * scale;
                if !same {
                    return None;
                }
            }
        }
        Some(Stencil {
            offsets,
            wx: self.w[0][first.clone()].to_vec(),
            wy: self.w[1][first].to_vec(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernel::CubicSpline;
    /// A square lattice of spacing `dx` over [0, 1]^2 (plus `pad` rows of margin
    /// so that the interior rows have full supports), optionally jittered.
    fn lattice(dx: f64, pad: usize, jitter: f64) -> (Cloud, Vec<usize>, usize) {
        let n = (1.0 / dx).round() as usize + 1 + 2 * pad;
        let mut c = Cloud::default();
        let mut state = 12345u64;
        let mut rnd = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for j in 0..n {
            for i in 0..n {
                let (x, y) = ((i as f64 - pad as f64) * dx, (j as f64 - pad as f64) * dx);
                c.pos[0].push(x + jitter * dx * rnd());
                c.pos[1].push(y + jitter * dx * rnd());
                c.vol.push(dx * dx);
            }
        }
        let rows = (pad..n - pad)
            .flat_map(|j| (pad..n - pad).map(move |i| j * n + i))
            .collect();
        (c, rows, n)
    }

    fn weights(op: Derivative, dx: f64, jitter: f64) -> (Weights, Cloud) {
        let kernel = CubicSpline::plane(1.45 * dx);
        let (cloud, rows, _) = lattice(dx, 3, jitter);
        let cells = CellList::new(&cloud, kernel.support());
        (Weights::build(op, &kernel, &cloud, &cells, &rows), cloud)
    }

    fn derivative(w: &Weights, cloud: &Cloud, f: impl Fn(f64, f64) -> f64) -> (Vec<f64>, Vec<f64>) {
        let values: Vec<f64> = cloud.pos[0]
            .iter()
            .zip(&cloud.pos[1])
            .map(|(&x, &y)| f(x, y))
            .collect();
        let (mut gx, mut gy) = (vec![0.0; w.len()], vec![0.0; w.len()]);
        w.grad_add(&values, 1.0, &mut gx, &mut gy);
        (gx, gy)
    }

    #[test]
    fn the_full_correction_is_exact_for_linear_fields_on_disordered_particles() {
        let f = |x: f64, y: f64| 1.5 + 2.0 * x - 3.0 * y;
        let (w, cloud) = weights(Derivative::CspmFull, 0.1, 0.2);
        let (gx, gy) = derivative(&w, &cloud, f);
        assert!(gx.iter().all(|g| (g - 2.0).abs() < 1e-11), "{gx:?}");
        assert!(gy.iter().all(|g| (g + 3.0).abs() < 1e-11));
        // The diagonal form misses the cross moments there...
        let (w, cloud) = weights(Derivative::Cspm, 0.1, 0.2);
        let (gx, _) = derivative(&w, &cloud, f);
        let worst = gx.iter().map(|g| (g - 2.0).abs()).fold(0.0, f64::max);
        assert!(worst > 1e-3, "diagonal CSPM exact on disorder? {worst}");
        // ...and is exact on the lattice, as SPH's gradient nearly is.
        for op in [Derivative::Cspm, Derivative::CspmFull] {
            let (w, cloud) = weights(op, 0.1, 0.0);
            let (gx, gy) = derivative(&w, &cloud, f);
            assert!(
                gx.iter().all(|g| (g - 2.0).abs() < 1e-11)
                    && gy.iter().all(|g| (g + 3.0).abs() < 1e-11),
                "{op:?}"
            );
        }
    }

    #[test]
    fn derivatives_converge_at_second_order_on_the_lattice() {
        let f = |x: f64, y: f64| (3.0 * x).sin() * (2.0 * y).cos();
        let fx = |x: f64, y: f64| 3.0 * (3.0 * x).cos() * (2.0 * y).cos();
        for op in [
            Derivative::Cspm,
            Derivative::CspmFull,
            Derivative::SphGradient,
            Derivative::SphDivergence,
        ] {
            let err = |dx: f64| {
                let (w, cloud) = weights(op, dx, 0.0);
                let (gx, _) = derivative(&w, &cloud, f);
                w.rows
                    .iter()
                    .zip(&gx)
                    .map(|(&i, g)| (g - fx(cloud.pos[0][i], cloud.pos[1][i])).abs())
                    .fold(0.0, f64::max)
            };
            if matches!(op, Derivative::Cspm | Derivative::CspmFull) {
                let order = (err(0.1) / err(0.05)).log2();
                assert!((order - 2.0).abs() < 0.05, "{op:?}: order {order}");
                continue;
            }
            // SPH's lattice sums miss the kernel's first moment: at h = 1.45 dx,
            // sum_j V_j (x_j - x_i) W_x = 1.0131, so its derivative is 1.3 % off
            // however fine the lattice, and the error stops falling (down to
            // 0.0065 at dx 0.05 where it crosses the h^2 term, then 0.031 at 0.025,
            // near 0.0131 max |f_x| = 0.039).
            let (w, cloud) = weights(op, 0.1, 0.0);
            let (gx, _) = derivative(&w, &cloud, |x, _| x);
            assert!(
                gx.iter().all(|g| (g - 1.013_130_557).abs() < 1e-8),
                "{op:?}: {}",
                gx[0]
            );
            assert!(err(0.025) > err(0.05), "{op:?} converges?");
        }
    }

    #[test]
    fn every_row_of_an_undisturbed_lattice_shares_one_stencil() {
        let (w, cloud) = weights(Derivative::Cspm, 0.1, 0.0);
        let s = w.uniform().expect("a uniform stencil");
        // h = 1.45 dx: the neighbours within 2.9 dx, the row itself included.
        let within = (-3i32..=3)
            .flat_map(|a| (-3i32..=3).map(move |b| (a, b)))
            .filter(|&(a, b)| ((a * a + b * b) as f64).sqrt() < 2.9)
            .count();
        assert_eq!(s.offsets.len(), within);
        // Applying the stencil by offsets gives the compressed rows' result.
        let values: Vec<f64> = cloud.pos[0]
            .iter()
            .zip(&cloud.pos[1])
            .map(|(x, y)| (x * 1.7).sin() + y * y)
            .collect();
        let (mut gx, mut gy) = (vec![0.0; w.len()], vec![0.0; w.len()]);
        w.grad_add(&values, 1.0, &mut gx, &mut gy);
        for (r, &i) in w.rows.iter().enumerate() {
            let at = |k: usize| values[(i as isize + s.offsets[k]) as usize];
            let sx: f64 = (0..s.offsets.len()).map(|k| s.wx[k] * at(k)).sum();
            let sy: f64 = (0..s.offsets.len()).map(|k| s.wy[k] * at(k)).sum();
            assert!((sx - gx[r]).abs() < 1e-9 && (sy - gy[r]).abs() < 1e-9);
        }
        // Jitter breaks it.
        assert!(weights(Derivative::Cspm, 0.1, 0.1).0.uniform().is_none());
    }

    #[test]
    fn the_divergence_is_the_sum_of_the_two_derivatives() {
        let (w, cloud) = weights(Derivative::CspmFull, 0.1, 0.15);
        let vx: Vec<f64> = cloud.pos[0].iter().map(|x| 2.0 * x).collect();
        let vy: Vec<f64> = cloud.pos[1].iter().map(|y| -0.5 * y).collect();
        let mut div = vec![0.0; w.len()];
        w.div_add(&vx, &vy, 1.0, &mut div);
        assert!(div.iter().all(|d| (d - 1.5).abs() < 1e-11), "{div:?}");
    }

    #[test]
    fn a_cell_list_finds_every_neighbour() {
        let (cloud, _, _) = lattice(0.1, 0, 0.3);
        let cells = CellList::new(&cloud, 0.29);
        let mut near = Vec::new();
        for i in (0..cloud.pos[0].len()).step_by(7) {
            cells.around([cloud.pos[0][i], cloud.pos[1][i]], &mut near);
            let brute: Vec<usize> = (0..cloud.pos[0].len())
                .filter(|&j| {
                    (cloud.pos[0][j] - cloud.pos[0][i]).hypot(cloud.pos[1][j] - cloud.pos[1][i])
                        < 0.29
                })
                .collect();
            assert!(brute.iter().all(|j| near.contains(j)), "row {i}");
        }
    }
}
