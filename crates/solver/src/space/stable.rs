//! `cspm-stable`: one first-derivative operator, consistent and energy-stable on
//! any particle cloud, in `D` dimensions.
//!
//! With volumes `V_i`, write the gradient as `(G f)_i = (1/V_i) sum_j S_ij f_j`
//! and take the same weights for the divergence, `(D v)_i = (1/V_i) sum_j S_ij .
//! v_j`. The semi-discrete acoustic energy `E = sum_i V_i (p_i^2 / 2K + rho0
//! |v_i|^2 / 2)` then changes at `dE/dt = -sum_ij (p_i S_ij . v_j + v_i . S_ij
//! p_j)`, which is zero for every field exactly when `S` is skew (`S_ij =
//! -S_ji`): the operator cannot create energy, whatever the cloud, and the
//! leap-frog is stable below `2 / omega_max`, `omega_max` the operator's largest
//! frequency ([`stability_limit`]).
//!
//! Consistency is a set of linear conditions on the same weights, row by row:
//! `sum_j S_ij = 0` (constants) and `sum_j S_ij (x_j - x_i)^T = V_i I`
//! (linears). A skew `S` meeting both is the summation-by-parts operator of
//! Chiu, Wang, Hu & Jameson (2012, SIAM J. Sci. Comput. 34(6) A2896); it is built
//! here as theirs is, as the smallest change to a nearly right start that meets
//! the conditions. The start is the moving least-squares gradient exact for
//! quadratics on each row's neighbours ([`quadratic_start`]), made skew by
//! averaging `V_i G_ij` with `-V_j G_ji`; the change is the least-squares
//! correction in the norm `sum (r_ij / dx)^2 du_ij^2`, so that it falls on the
//! near pairs, whose share of a row's quadratic moments is least. It is
//! `u = u0 + M^-1 A^T lambda` with `A M^-1 A^T lambda = b - A u0`, solved by conjugate
//! gradients with a two-level preconditioner ([`TwoLevel`]: block Jacobi on
//! each row's conditions around a coarse space of the conditions' near null
//! modes), in a number of iterations that does not grow with the cloud.
//! Skewness is built into the unknowns (one value per pair), so the energy
//! holds to rounding whatever the solver's tolerance; the tolerance only sets
//! how exact the consistency is. On a lattice the start already meets every
//! condition and nothing changes (a run there takes `cspm-full`'s operator
//! instead, the method's lattice numbers being cspm-full's).
//!
//! The volumes `V_i` are the run's: the plane gives a disordered cloud's
//! particles their Voronoi cells (`plane::stable`), which the linear conditions
//! on skew weights ask for (with the lattice's `dx^2` the least change had to
//! bend far from the start: a lower limit and a larger error). Measured on
//! pulse2d at jitter 0.2 (docs/validation/two-dimensions.md): the start exact
//! for quadratics and the weighted change took the error at dx 0.05 from 1.27
//! to 1.13 times the lattice's, for a limit 5 % lower (2.59 against 2.72).
//!
//! Walls by images: a virtual particle that is the image of a fluid particle
//! across a wall carries that particle's values (even or odd), so the weights
//! must be those of the unfolded cloud, the cloud reflected about its walls,
//! where every row is a fluid row and `S` is skew. Reflecting a pair maps its
//! weight by the reflection, so the pair (fluid `i`, image `R j`) is the pair
//! (`j`, `R i`) with the sign of `-R`, and a row on a wall is symmetric about
//! it: both are ties between the stored entries, kept by a union-find with
//! signs, so every tie holds exactly. Virtual particles that a side fills
//! otherwise (Mur, the exact wave) are free: their entries only serve
//! consistency, and what crosses those sides is the sides' business.

// An axis indexes several arrays at once (positions, weights, sums).
#![allow(clippy::needless_range_loop)]

use std::collections::HashMap;

use rayon::prelude::*;

use super::operators::{CellList, Cloud, Derivative, Weights};
use crate::kernel::CubicSpline;

/// One of an axis's two walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Wall {
    /// The low end (left, bottom, back).
    Low,
    /// The high end (right, top, front).
    High,
}

/// Where a virtual particle's values come from: fluid particle `src` reflected
/// across the walls `across` (per axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Image<const D: usize> {
    /// The fluid particle it mirrors.
    pub src: usize,
    /// The walls it is reflected across, by axis.
    pub across: [Option<Wall>; D],
}

/// The cloud's images: which virtual particle mirrors which fluid one, and
/// where the mirroring walls are.
#[derive(Debug, Clone)]
pub struct Mirrors<const D: usize> {
    /// Per particle: its image's origin; `None` for fluid particles and for
    /// virtual particles a side sets otherwise.
    pub of: Vec<Option<Image<D>>>,
    /// Per axis, the coordinates of its low and high walls where those mirror.
    pub walls: [[Option<f64>; 2]; D],
}

impl<const D: usize> Mirrors<D> {
    /// No images: every virtual particle is set by its side.
    pub fn none(particles: usize) -> Self {
        Self {
            of: vec![None; particles],
            walls: [[None; 2]; D],
        }
    }

    /// The position of `x` reflected across `wall` of axis `a`.
    pub fn reflect(&self, a: usize, wall: Wall, x: f64) -> f64 {
        let w = self.walls[a][wall as usize].expect("a mirroring wall");
        2.0 * w - x
    }
}

/// The operator and how well its conditions hold.
#[derive(Debug, Clone)]
pub struct Built<const D: usize> {
    /// The weights of the gradient, and of the divergence.
    pub weights: Weights<D>,
    /// The largest violation of a consistency condition over the rows, relative
    /// to the conditions' right-hand side (`V_i / dx`).
    pub residual: f64,
    /// Conjugate-gradient iterations, the most over the components.
    pub iterations: usize,
}

/// The conjugate gradients stop at this relative residual.
const TOLERANCE: f64 = 1e-10;
/// ... or after this many iterations.
const MAX_ITERATIONS: usize = 4000;

/// Builds the operator on `rows` (the fluid particles) of `cloud`, neighbours
/// from `cells`, with the images `mirrors`; `dx` scales the conditions.
pub fn build<const D: usize>(
    kernel: &CubicSpline,
    cloud: &Cloud<D>,
    cells: &CellList<D>,
    rows: &[usize],
    mirrors: &Mirrors<D>,
    dx: f64,
) -> Built<D> {
    let start = start(kernel, cloud, cells, rows);
    let ties = Ties::of(&start, cloud, mirrors, dx);
    let solved: Vec<(Vec<f64>, usize, f64)> = (0..D)
        .into_par_iter()
        .map(|d| ties.solve(d, &start, cloud, dx, kernel.support()))
        .collect();
    let mut weights = start;
    let mut residual = 0.0f64;
    let mut iterations = 0;
    for (d, (w, it, res)) in solved.into_iter().enumerate() {
        weights.w[d] = w;
        iterations = iterations.max(it);
        residual = residual.max(res);
    }
    Built {
        weights,
        residual,
        iterations,
    }
}

/// The start of [`build`] on `rows`: the gradient exact for quadratics on the
/// neighbours cspm-full takes.
pub(crate) fn start<const D: usize>(
    kernel: &CubicSpline,
    cloud: &Cloud<D>,
    cells: &CellList<D>,
    rows: &[usize],
) -> Weights<D> {
    let mut w = Weights::build(Derivative::CspmFull, kernel, cloud, cells, rows);
    quadratic_start(&mut w, kernel, cloud);
    w
}

/// Rewrites each row's weights, on the same neighbours, as the moving
/// least-squares gradient exact for quadratics (kernel-weighted, the basis
/// scaled by h); a row whose moment matrix is singular keeps its weights.
fn quadratic_start<const D: usize>(w: &mut Weights<D>, kernel: &CubicSpline, cloud: &Cloud<D>) {
    let m = 1 + D + D * (D + 1) / 2;
    let h = kernel.h();
    let rows: Vec<Option<Vec<[f64; D]>>> = (0..w.rows.len())
        .into_par_iter()
        .map(|r| {
            let i = w.rows[r];
            let range = w.start[r]..w.start[r + 1];
            let mut basis = Vec::with_capacity(range.len() * m);
            let mut omega = Vec::with_capacity(range.len());
            for k in range.clone() {
                let j = w.col[k];
                let e: [f64; D] = std::array::from_fn(|d| (cloud.pos[d][j] - cloud.pos[d][i]) / h);
                omega.push(kernel.w(crate::kernel::distance(e) * h) * cloud.vol[j]);
                basis.push(1.0);
                basis.extend_from_slice(&e);
                for a in 0..D {
                    for b in a..D {
                        basis.push(e[a] * e[b]);
                    }
                }
            }
            let mut mm = vec![0.0; m * m];
            for (n, &o) in omega.iter().enumerate() {
                let p = &basis[n * m..(n + 1) * m];
                for a in 0..m {
                    for b in 0..m {
                        mm[a * m + b] += o * p[a] * p[b];
                    }
                }
            }
            cholesky(&mut mm, m)?;
            let mut out = vec![[0.0; D]; omega.len()];
            for d in 0..D {
                let mut y = vec![0.0; m];
                y[1 + d] = 1.0 / h;
                cholesky_solve(&mm, m, &mut y);
                for (n, &o) in omega.iter().enumerate() {
                    let p = &basis[n * m..(n + 1) * m];
                    out[n][d] = o * p.iter().zip(&y).map(|(a, b)| a * b).sum::<f64>();
                }
            }
            Some(out)
        })
        .collect();
    for (r, row) in rows.into_iter().enumerate() {
        if let Some(row) = row {
            for (n, k) in (w.start[r]..w.start[r + 1]).enumerate() {
                for d in 0..D {
                    w.w[d][k] = row[n][d];
                }
            }
        }
    }
}

/// In place, the lower Cholesky factor of the `m x m` matrix `a`; `None` if
/// it is not numerically positive definite.
fn cholesky(a: &mut [f64], m: usize) -> Option<()> {
    let scale = (0..m).map(|i| a[i * m + i]).fold(0.0f64, f64::max);
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if d <= 1e-12 * scale {
            return None;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    Some(())
}

/// Solves `L L^T y = b` in place with the factor of [`cholesky`].
fn cholesky_solve(l: &[f64], m: usize, y: &mut [f64]) {
    for i in 0..m {
        let mut s = y[i];
        for k in 0..i {
            s -= l[i * m + k] * y[k];
        }
        y[i] = s / l[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = y[i];
        for k in i + 1..m {
            s -= l[k * m + i] * y[k];
        }
        y[i] = s / l[i * m + i];
    }
}

/// The entries' ties, by component: each stored entry is `sign * u[orbit]`.
struct Ties<const D: usize> {
    /// Per component, per entry: its orbit, or `u32::MAX` for an entry that is
    /// zero (its ties contradict: a diagonal, a component a mirror cancels).
    orbit: [Vec<u32>; D],
    sign: [Vec<f64>; D],
    orbits: [usize; D],
    /// Row of every entry.
    row: Vec<u32>,
    /// Each row's share of its place in the unfolded cloud: 1, a half on a
    /// mirroring wall, a quarter in a corner of two.
    share: Vec<f64>,
}

/// A union-find whose links carry a sign: `value(x) = sign(x) * value(root)`.
struct SignedSets {
    parent: Vec<u32>,
    /// Sign of an element relative to its parent.
    flip: Vec<bool>,
    /// A root whose set must be zero (a tie made it its own negative).
    zero: Vec<bool>,
}

impl SignedSets {
    fn new(n: usize) -> Self {
        Self {
            parent: (0..n as u32).collect(),
            flip: vec![false; n],
            zero: vec![false; n],
        }
    }

    /// `(root, flipped)` of `x`, compressing its path.
    fn find(&mut self, x: usize) -> (usize, bool) {
        let mut path = Vec::new();
        let mut at = x;
        while self.parent[at] as usize != at {
            path.push(at);
            at = self.parent[at] as usize;
        }
        let root = at;
        // Sign of each path element relative to the root, from the top down.
        let mut acc = false;
        for &p in path.iter().rev() {
            acc ^= self.flip[p];
            self.flip[p] = acc;
            self.parent[p] = root as u32;
        }
        (root, if x == root { false } else { self.flip[x] })
    }

    /// Ties `value(a) = (negate ? -1 : 1) * value(b)`.
    fn tie(&mut self, a: usize, b: usize, negate: bool) {
        let (ra, fa) = self.find(a);
        let (rb, fb) = self.find(b);
        if ra == rb {
            if fa ^ fb ^ negate {
                self.zero[ra] = true;
            }
            return;
        }
        self.parent[ra] = rb as u32;
        self.flip[ra] = fa ^ fb ^ negate;
        let z = self.zero[ra];
        self.zero[rb] |= z;
    }
}

impl<const D: usize> Ties<D> {
    fn of(w: &Weights<D>, cloud: &Cloud<D>, mirrors: &Mirrors<D>, dx: f64) -> Self {
        let n = cloud.len();
        let entries = w.col.len();
        let mut row_of = vec![u32::MAX; n];
        for (r, &i) in w.rows.iter().enumerate() {
            row_of[i] = r as u32;
        }
        let mut row = vec![0u32; entries];
        for r in 0..w.rows.len() {
            for k in w.start[r]..w.start[r + 1] {
                row[k] = r as u32;
            }
        }
        let code = |a: &[Option<Wall>; D]| -> [u8; D] {
            a.map(|w| match w {
                None => 0,
                Some(Wall::Low) => 1,
                Some(Wall::High) => 2,
            })
        };
        let mut image_at: HashMap<(usize, [u8; D]), usize> = HashMap::new();
        for (k, m) in mirrors.of.iter().enumerate() {
            if let Some(m) = m {
                image_at.insert((m.src, code(&m.across)), k);
            }
        }
        // A particle on a mirroring wall is its own image across it.
        let tol = 1e-9 * dx;
        let on_wall = |i: usize, a: usize, wall: Wall| {
            mirrors.walls[a][wall as usize].is_some_and(|x| (cloud.pos[a][i] - x).abs() <= tol)
        };
        // The particle that is fluid particle `src` reflected across `across`.
        let image = |src: usize, mut across: [Option<Wall>; D]| -> Option<usize> {
            for a in 0..D {
                if let Some(wall) = across[a] {
                    if on_wall(src, a, wall) {
                        across[a] = None;
                    }
                }
            }
            if across.iter().all(Option::is_none) {
                Some(src)
            } else {
                image_at.get(&(src, code(&across))).copied()
            }
        };
        // Entry of row `r` at column `j`.
        let entry = |r: u32, j: usize| -> Option<usize> {
            if r == u32::MAX {
                return None;
            }
            let r = r as usize;
            let cols = &w.col[w.start[r]..w.start[r + 1]];
            cols.binary_search(&j).ok().map(|k| w.start[r] + k)
        };
        let mut sets: [SignedSets; D] = std::array::from_fn(|_| SignedSets::new(entries));
        for r in 0..w.rows.len() {
            let i = w.rows[r];
            for k in w.start[r]..w.start[r + 1] {
                let j = w.col[k];
                if j == i {
                    for s in sets.iter_mut() {
                        s.tie(k, k, true);
                    }
                    continue;
                }
                if row_of[j] != u32::MAX {
                    // Skew: S_ij = -S_ji.
                    match entry(row_of[j], i) {
                        Some(t) => sets.iter_mut().for_each(|s| s.tie(k, t, true)),
                        None => sets.iter_mut().for_each(|s| s.tie(k, k, true)),
                    }
                } else if let Some(m) = mirrors.of[j] {
                    // (i, R src) is (src, R i) with the sign of -R.
                    let partner = image(i, m.across).and_then(|ri| entry(row_of[m.src], ri));
                    for d in 0..D {
                        let reflected = m.across[d].is_some();
                        match partner {
                            Some(t) => sets[d].tie(k, t, !reflected),
                            None => sets[d].tie(k, k, true),
                        }
                    }
                }
                // A row on a mirroring wall is symmetric about it: (i, j) is (i,
                // R j) with the sign of R.
                for a in 0..D {
                    for wall in [Wall::Low, Wall::High] {
                        if !on_wall(i, a, wall) {
                            continue;
                        }
                        let (src, mut across) = match mirrors.of[j] {
                            Some(m) => (m.src, m.across),
                            None if row_of[j] != u32::MAX => (j, [None; D]),
                            // A virtual particle set by its side has no image.
                            None => continue,
                        };
                        across[a] = match across[a] {
                            None => Some(wall),
                            Some(x) if x == wall => None,
                            Some(_) => continue,
                        };
                        let partner = image(src, across).and_then(|rj| entry(r as u32, rj));
                        for d in 0..D {
                            match partner {
                                Some(t) => sets[d].tie(k, t, d == a),
                                None => sets[d].tie(k, k, true),
                            }
                        }
                    }
                }
            }
        }
        let mut orbit: [Vec<u32>; D] = std::array::from_fn(|_| vec![u32::MAX; entries]);
        let mut sign: [Vec<f64>; D] = std::array::from_fn(|_| vec![0.0; entries]);
        let mut orbits = [0usize; D];
        for d in 0..D {
            let mut number = vec![u32::MAX; entries];
            for k in 0..entries {
                let (root, flipped) = sets[d].find(k);
                if sets[d].zero[root] {
                    continue;
                }
                if number[root] == u32::MAX {
                    number[root] = orbits[d] as u32;
                    orbits[d] += 1;
                }
                orbit[d][k] = number[root];
                sign[d][k] = if flipped { -1.0 } else { 1.0 };
            }
        }
        let share = w
            .rows
            .iter()
            .map(|&i| {
                let walls = (0..D)
                    .flat_map(|a| [Wall::Low, Wall::High].map(|s| (a, s)))
                    .filter(|&(a, s)| on_wall(i, a, s))
                    .count();
                0.5f64.powi(walls as i32)
            })
            .collect();
        Self {
            orbit,
            sign,
            orbits,
            row,
            share,
        }
    }

    /// Component `d`'s weights (`S_ij / V_i` by entry), its iterations and its
    /// largest relative violation of a condition.
    fn solve(
        &self,
        d: usize,
        start: &Weights<D>,
        cloud: &Cloud<D>,
        dx: f64,
        support: f64,
    ) -> (Vec<f64>, usize, f64) {
        let (orbit, sign) = (&self.orbit[d], &self.sign[d]);
        // The start: the mean over each orbit of its entries' V_i G_ij, signed.
        let mut u0 = vec![0.0; self.orbits[d]];
        let mut count = vec![0u32; self.orbits[d]];
        for k in 0..start.col.len() {
            if orbit[k] == u32::MAX {
                continue;
            }
            let o = orbit[k] as usize;
            let i = start.rows[self.row[k] as usize];
            u0[o] += sign[k] * cloud.vol[i] * start.w[d][k];
            count[o] += 1;
        }
        for (u, &c) in u0.iter_mut().zip(&count) {
            *u /= c as f64;
        }
        // The change is least in the norm sum_o (r_o / dx)^2 du_o^2 (module
        // doc), solved as the plain least change of du_o / s_o, s_o = dx / r_o.
        let mut scale = vec![0.0; self.orbits[d]];
        for k in 0..start.col.len() {
            if orbit[k] == u32::MAX || scale[orbit[k] as usize] != 0.0 {
                continue;
            }
            let i = start.rows[self.row[k] as usize];
            let j = start.col[k];
            let r2: f64 = (0..D)
                .map(|a| (cloud.pos[a][j] - cloud.pos[a][i]).powi(2))
                .sum();
            scale[orbit[k] as usize] = dx / r2.sqrt();
        }
        for (u, s) in u0.iter_mut().zip(&scale) {
            *u /= s;
        }
        let sys = System::of(self, d, start, cloud, dx, &scale);
        let mg = TwoLevel::of(&sys, start, cloud, dx, support, &self.share);
        let (mut u, it) = sys.solve(&u0, &mg);
        // The conditions as they now hold, each row against its V_i / dx.
        let m = D + 1;
        let mut got = vec![0.0; sys.rows * m];
        sys.apply_a(&u, &mut got);
        let mut worst = 0.0f64;
        for r in 0..sys.rows {
            let v = cloud.vol[start.rows[r]] / dx;
            for x in 0..m {
                worst = worst.max((got[r * m + x] - sys.b[r * m + x]).abs() / v);
            }
        }
        for (u, s) in u.iter_mut().zip(&scale) {
            *u *= s;
        }
        let w: Vec<f64> = (0..start.col.len())
            .map(|k| {
                if orbit[k] == u32::MAX {
                    return 0.0;
                }
                let i = start.rows[self.row[k] as usize];
                sign[k] * u[orbit[k] as usize] / cloud.vol[i]
            })
            .collect();
        (w, it, worst)
    }
}

/// One component's conditions `A u = b` over the orbits' values `u`: each row
/// `m = D + 1` conditions (constants, then the linears by axis, over dx), its
/// coefficients merged where two of a row's entries share an orbit.
struct System {
    rows: usize,
    m: usize,
    a_start: Vec<usize>,
    a_orbit: Vec<u32>,
    a_coef: Vec<f64>,
    orbits: usize,
    b: Vec<f64>,
    /// Conditions a mirror already meets (their coefficients cancel): dropped.
    keep: Vec<bool>,
    /// Each row's block of `A A^T`, inverted on its kept conditions.
    diag_inv: Vec<f64>,
    /// `A^T` by orbit: its coefficients (a copy, in orbit order, so the
    /// product streams them) and their rows; a gather over both cores, not a
    /// scatter.
    t_start: Vec<usize>,
    t_coef: Vec<f64>,
    t_row: Vec<u32>,
}

impl System {
    fn of<const D: usize>(
        ties: &Ties<D>,
        d: usize,
        start: &Weights<D>,
        cloud: &Cloud<D>,
        dx: f64,
        scale: &[f64],
    ) -> Self {
        let (orbit, sign, orbits) = (&ties.orbit[d], &ties.sign[d], ties.orbits[d]);
        let rows = start.rows.len();
        let m = D + 1;
        let mut a_start = Vec::with_capacity(rows + 1);
        let mut a_orbit: Vec<u32> = Vec::new();
        let mut a_coef: Vec<f64> = Vec::new();
        a_start.push(0);
        let mut b = vec![0.0; rows * m];
        let mut keep = vec![true; rows * m];
        let mut diag_inv = vec![0.0; rows * m * m];
        for r in 0..rows {
            let i = start.rows[r];
            let first = a_orbit.len();
            for k in start.start[r]..start.start[r + 1] {
                if orbit[k] == u32::MAX {
                    continue;
                }
                let j = start.col[k];
                let mut c = [0.0; 4];
                c[0] = sign[k];
                for a in 0..D {
                    c[a + 1] = sign[k] * (cloud.pos[a][j] - cloud.pos[a][i]) / dx;
                }
                let o = orbit[k];
                for c in c.iter_mut() {
                    *c *= scale[o as usize];
                }
                match (first..a_orbit.len()).find(|&q| a_orbit[q] == o) {
                    Some(q) => {
                        for x in 0..m {
                            a_coef[q * m + x] += c[x];
                        }
                    }
                    None => {
                        a_orbit.push(o);
                        a_coef.extend_from_slice(&c[..m]);
                    }
                }
            }
            a_start.push(a_orbit.len());
            b[r * m + 1 + d] = cloud.vol[i] / dx;
            let blk = &mut diag_inv[r * m * m..(r + 1) * m * m];
            for q in first..a_orbit.len() {
                let c = &a_coef[q * m..(q + 1) * m];
                for x in 0..m {
                    for y in 0..m {
                        blk[x * m + y] += c[x] * c[y];
                    }
                }
            }
            for x in 0..m {
                if blk[x * m + x] < 1e-20 {
                    keep[r * m + x] = false;
                }
            }
            invert_kept(blk, &keep[r * m..(r + 1) * m], m);
        }
        let mut t_start = vec![0usize; orbits + 1];
        for &o in &a_orbit {
            t_start[o as usize + 1] += 1;
        }
        for o in 0..orbits {
            t_start[o + 1] += t_start[o];
        }
        let mut fill = t_start.clone();
        let mut t_coef = vec![0.0; a_coef.len()];
        let mut t_row = vec![0u32; a_orbit.len()];
        for r in 0..rows {
            for q in a_start[r]..a_start[r + 1] {
                let o = a_orbit[q] as usize;
                let t = fill[o];
                t_coef[t * m..(t + 1) * m].copy_from_slice(&a_coef[q * m..(q + 1) * m]);
                t_row[t] = r as u32;
                fill[o] += 1;
            }
        }
        Self {
            rows,
            m,
            a_start,
            a_orbit,
            a_coef,
            orbits,
            b,
            keep,
            diag_inv,
            t_start,
            t_coef,
            t_row,
        }
    }

    /// `u = A^T lambda`.
    fn apply_at(&self, lambda: &[f64], u: &mut [f64]) {
        let m = self.m;
        u.par_iter_mut().enumerate().for_each(|(o, u)| {
            let mut s = 0.0;
            for t in self.t_start[o]..self.t_start[o + 1] {
                let r = self.t_row[t] as usize;
                let c = &self.t_coef[t * m..(t + 1) * m];
                let l = &lambda[r * m..(r + 1) * m];
                for x in 0..m {
                    s += c[x] * l[x];
                }
            }
            *u = s;
        });
    }

    /// `out = A u`, the dropped conditions zero.
    fn apply_a(&self, u: &[f64], out: &mut [f64]) {
        let m = self.m;
        out.par_chunks_mut(m).enumerate().for_each(|(r, o)| {
            o.fill(0.0);
            for q in self.a_start[r]..self.a_start[r + 1] {
                let c = &self.a_coef[q * m..(q + 1) * m];
                let v = u[self.a_orbit[q] as usize];
                for x in 0..m {
                    o[x] += c[x] * v;
                }
            }
            for x in 0..m {
                if !self.keep[r * m + x] {
                    o[x] = 0.0;
                }
            }
        });
    }

    /// `out = A A^T x`, with `t` the orbits' scratch.
    fn apply_k(&self, x: &[f64], t: &mut [f64], out: &mut [f64]) {
        self.apply_at(x, t);
        self.apply_a(t, out);
    }

    /// `u = u0 + A^T lambda` with `A A^T lambda = b - A u0`, by conjugate
    /// gradients preconditioned by a multigrid cycle; and the iterations.
    fn solve(&self, u0: &[f64], mg: &TwoLevel) -> (Vec<f64>, usize) {
        let n = self.rows * self.m;
        // Partial sums over fixed chunks, added in order: the same bits on any
        // number of threads.
        let dot = |a: &[f64], b: &[f64]| {
            a.par_chunks(4096)
                .zip(b.par_chunks(4096))
                .map(|(a, b)| a.iter().zip(b).map(|(a, b)| a * b).sum::<f64>())
                .collect::<Vec<f64>>()
                .iter()
                .sum::<f64>()
        };
        let mut res = vec![0.0; n];
        self.apply_a(u0, &mut res);
        for ((r, b), &k) in res.iter_mut().zip(&self.b).zip(&self.keep) {
            *r = if k { b - *r } else { 0.0 };
        }
        let scale = dot(&self.b, &self.b).sqrt().max(f64::MIN_POSITIVE);
        let mut lambda = vec![0.0; n];
        let mut t = vec![0.0; self.orbits];
        let mut z = mg.cycle(self, &res);
        let mut dir = z.clone();
        let mut rz = dot(&res, &z);
        let mut q = vec![0.0; n];
        let mut it = 0;
        while it < MAX_ITERATIONS && dot(&res, &res).sqrt() > TOLERANCE * scale {
            self.apply_k(&dir, &mut t, &mut q);
            let dq = dot(&dir, &q);
            if dq <= 0.0 {
                break;
            }
            let alpha = rz / dq;
            for x in 0..n {
                lambda[x] += alpha * dir[x];
                res[x] -= alpha * q[x];
            }
            z = mg.cycle(self, &res);
            let rz_new = dot(&res, &z);
            let beta = rz_new / rz;
            rz = rz_new;
            for x in 0..n {
                dir[x] = z[x] + beta * dir[x];
            }
            it += 1;
        }
        let mut u = vec![0.0; self.orbits];
        self.apply_at(&lambda, &mut u);
        for (u, u0) in u.iter_mut().zip(u0) {
            *u += u0;
        }
        (u, it)
    }
}

/// The preconditioner of `A A^T`: block Jacobi smoothing around a coarse
/// correction whose space is the conditions' near null space. A smooth
/// potential `phi` on the constants' multipliers with `dx grad phi / 2` on the
/// linears' gives `A^T lambda` of third order only (zero for a quadratic
/// `phi`: the discrete divergence theorem), so `A A^T` acts on such modes as
/// an operator of high order, which smoothing cannot reach and which
/// piecewise-constant aggregation does not represent (measured: iterations
/// grew as the cloud's width squared with both). The coarse space is those
/// modes for `phi` in the tensor quadratic B-splines on a grid of `H`: its
/// matrix `P^T A A^T P` is found by probing (one product a colour of
/// B-splines far enough apart), and solved by a banded Cholesky.
struct TwoLevel {
    /// The B-spline grid: nodes by axis, first fastest.
    nodes: Vec<usize>,
    /// The first node's position over dx, by axis, and the spacing over dx.
    lo: Vec<f64>,
    spacing: f64,
    /// Each row's position over dx (D a row).
    at: Vec<f64>,
    /// Each row's share (`Ties::share`): a wall row's conditions count twice
    /// (its entries and their mirrors), so its multipliers are half.
    share: Vec<f64>,
    /// The coarse matrix's Cholesky factor, banded: `band + 1` values a row.
    factor: Vec<f64>,
    band: usize,
    /// How many nodes apart two splines may be and still couple: their
    /// supports (1.5 spacings each side) and one kernel support between.
    reach: usize,
    /// Each row's splines (`at_row`), found once: the cycle and the probing
    /// read them hundreds of times.
    splines_start: Vec<usize>,
    splines: Vec<(u32, [f64; 4])>,
}

/// Smoothing sweeps before and after the coarse correction, and their damping.
const SWEEPS: usize = 1;
const DAMPING: f64 = 0.6;
/// The B-spline grid's spacing over dx, at least a kernel support. The
/// two-level bound goes as the sixth power of spacing over support (the
/// near null modes are of sixth order): measured on a jittered 10-row box,
/// iterations to 1e-7 were 38, 38, 40 for 40, 80, 160 columns at 3 dx, and
/// 143, 226, 249 at 6 dx; the coarse matrix's banded factor costs the number
/// of nodes times the band squared, which is why not finer.
const SPLINE_SPACING: f64 = 3.0;
/// The coarse matrix's diagonal shift, relative to its largest diagonal: the
/// splines whose modes the dropped conditions remove make it singular.
const REGULARISATION: f64 = 1e-13;

/// The centred quadratic B-spline at `t` (support [-1.5, 1.5]) and its
/// derivative.
fn spline(t: f64) -> (f64, f64) {
    let a = t.abs();
    if a <= 0.5 {
        (0.75 - t * t, -2.0 * t)
    } else if a < 1.5 {
        let u = 1.5 - a;
        (0.5 * u * u, -u * t.signum())
    } else {
        (0.0, 0.0)
    }
}

/// `x += DAMPING Dinv (b - kx)`, block by block.
fn jacobi(diag_inv: &[f64], m: usize, b: &[f64], kx: &[f64], x: &mut [f64]) {
    x.par_chunks_mut(m).enumerate().for_each(|(c, xv)| {
        let blk = &diag_inv[c * m * m..(c + 1) * m * m];
        for a in 0..m {
            let mut s = 0.0;
            for q in 0..m {
                s += blk[a * m + q] * (b[c * m + q] - kx[c * m + q]);
            }
            xv[a] += DAMPING * s;
        }
    });
}

impl TwoLevel {
    fn of<const D: usize>(
        sys: &System,
        start: &Weights<D>,
        cloud: &Cloud<D>,
        dx: f64,
        support: f64,
        share: &[f64],
    ) -> Self {
        let at: Vec<f64> = start
            .rows
            .iter()
            .flat_map(|&i| (0..D).map(move |a| cloud.pos[a][i] / dx))
            .collect();
        let spacing = SPLINE_SPACING.max(support / dx);
        let mut lo = vec![0.0; D];
        let mut nodes = vec![0usize; D];
        for a in 0..D {
            let (mn, mx) = (0..sys.rows)
                .map(|r| at[r * D + a])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), x| {
                    (l.min(x), h.max(x))
                });
            // One node past each end, so the splines span the quadratics up
            // to the edges.
            lo[a] = mn - spacing;
            nodes[a] = ((mx - mn) / spacing).ceil() as usize + 3;
        }
        let mut out = Self {
            nodes,
            lo,
            spacing,
            at,
            share: share.to_vec(),
            factor: Vec::new(),
            band: 0,
            reach: (3.0 + support / dx / spacing).floor() as usize,
            splines_start: Vec::with_capacity(sys.rows + 1),
            splines: Vec::new(),
        };
        let mut list = Vec::new();
        out.splines_start.push(0);
        for r in 0..sys.rows {
            out.at_row(r, sys.m, &sys.keep, &mut list);
            out.splines
                .extend(list.iter().map(|&(node, l)| (node as u32, l)));
            out.splines_start.push(out.splines.len());
        }
        out.factor_coarse(sys);
        out
    }

    fn splines_of(&self, r: usize) -> &[(u32, [f64; 4])] {
        &self.splines[self.splines_start[r]..self.splines_start[r + 1]]
    }

    fn coarse_len(&self) -> usize {
        self.nodes.iter().product()
    }

    /// The splines at row `r`: `(node, lambda's m values)` for each spline whose
    /// support holds it (`3^D` at most).
    fn at_row(&self, r: usize, m: usize, keep: &[bool], out: &mut Vec<(usize, [f64; 4])>) {
        out.clear();
        let d = m - 1;
        let x = &self.at[r * d..(r + 1) * d];
        // Nearest node by axis, then its neighbours.
        let mut base = [0isize; 3];
        for a in 0..d {
            base[a] = ((x[a] - self.lo[a]) / self.spacing).round() as isize;
        }
        let count = 3usize.pow(d as u32);
        'each: for code in 0..count {
            let mut node = 0usize;
            let mut stride = 1usize;
            let mut value = 1.0;
            let mut grads = [1.0f64; 3];
            let mut rest = code;
            for a in 0..d {
                let k = base[a] + (rest % 3) as isize - 1;
                rest /= 3;
                if k < 0 || k as usize >= self.nodes[a] {
                    continue 'each;
                }
                let t = (x[a] - (self.lo[a] + k as f64 * self.spacing)) / self.spacing;
                let (b, db) = spline(t);
                for g in 0..d {
                    grads[g] *= if g == a { db / self.spacing } else { b };
                }
                value *= b;
                node += k as usize * stride;
                stride *= self.nodes[a];
            }
            if value == 0.0 && grads[..d].iter().all(|&g| g == 0.0) {
                continue;
            }
            let share = self.share[r];
            let mut l = [0.0; 4];
            l[0] = share * value;
            for a in 0..d {
                l[a + 1] = share * 0.5 * grads[a];
            }
            for (x, &k) in l.iter_mut().zip(&keep[r * m..(r + 1) * m]) {
                if !k {
                    *x = 0.0;
                }
            }
            out.push((node, l));
        }
    }

    /// Builds `P^T K P` by probing and factors it.
    fn factor_coarse(&mut self, sys: &System) {
        let m = sys.m;
        let d = m - 1;
        let nc = self.coarse_len();
        // Coupled splines are within 3 nodes by axis: colours 7 apart.
        let reach = self.reach;
        let step = 2 * reach + 1;
        let mut stride = vec![1usize; d];
        for a in 1..d {
            stride[a] = stride[a - 1] * self.nodes[a - 1];
        }
        self.band = (0..d).map(|a| reach * stride[a]).sum::<usize>();
        let band = self.band;
        let mut dense_band = vec![0.0; nc * (band + 1)];
        let colours = step.pow(d as u32);
        let mut x = vec![0.0; sys.rows * m];
        let mut t = vec![0.0; sys.orbits];
        let mut kx = vec![0.0; sys.rows * m];
        let node_axis = |node: usize, a: usize| (node / stride[a]) % self.nodes[a];
        for colour in 0..colours {
            let in_colour = |node: usize| {
                let mut c = colour;
                (0..d).all(|a| {
                    let want = c % step;
                    c /= step;
                    node_axis(node, a) % step == want
                })
            };
            x.par_chunks_mut(m).enumerate().for_each(|(r, xr)| {
                xr.fill(0.0);
                for &(node, l) in self.splines_of(r) {
                    if in_colour(node as usize) {
                        for q in 0..m {
                            xr[q] += l[q];
                        }
                    }
                }
            });
            sys.apply_k(&x, &mut t, &mut kx);
            // Entry (j, k) for k of this colour: k is the colour's node nearest
            // j, found by rounding each axis to the colour.
            for r in 0..sys.rows {
                for &(j, l) in self.splines_of(r) {
                    let j = j as usize;
                    let v: f64 = (0..m).map(|q| l[q] * kx[r * m + q]).sum();
                    if v == 0.0 {
                        continue;
                    }
                    // The colour's node within `reach` of j on every axis.
                    let mut c = colour;
                    let mut k = 0usize;
                    let mut ok = true;
                    for a in 0..d {
                        let want = (c % step) as isize;
                        c /= step;
                        let ja = node_axis(j, a) as isize;
                        let mut ka = ja - ((ja - want).rem_euclid(step as isize));
                        if ja - ka > reach as isize {
                            ka += step as isize;
                        }
                        if ka < 0 || ka as usize >= self.nodes[a] {
                            ok = false;
                            break;
                        }
                        k += ka as usize * stride[a];
                    }
                    if ok && k <= j && j - k <= band {
                        dense_band[j * (band + 1) + (j - k)] += v;
                    }
                }
            }
        }
        // Regularise what the conditions leave singular (a spline whose modes
        // the dropped conditions remove), then factor: L L^T, L banded.
        let scale = (0..nc)
            .map(|j| dense_band[j * (band + 1)])
            .fold(0.0f64, f64::max);
        for j in 0..nc {
            dense_band[j * (band + 1)] += REGULARISATION * scale;
        }
        // Row j holds L[j, j - q] at q: the entries a dot product needs are
        // contiguous in both rows, so the inner product is a slice one.
        let w = band + 1;
        for j in 0..nc {
            let first = j.saturating_sub(band);
            for k in first..=j {
                // sum over q in lo..k of L[j, q] L[k, q], q falling along
                // both slices.
                let lo = first.max(k.saturating_sub(band));
                let n = k - lo;
                let rj = &dense_band[j * w + (j - k) + 1..j * w + (j - k) + 1 + n];
                let rk = &dense_band[k * w + 1..k * w + 1 + n];
                let dot: f64 = rj.iter().zip(rk).map(|(a, b)| a * b).sum();
                let s = dense_band[j * w + (j - k)] - dot;
                if k == j {
                    dense_band[j * w] = s.max(1e-300).sqrt();
                } else {
                    dense_band[j * w + (j - k)] = s / dense_band[k * w];
                }
            }
        }
        self.factor = dense_band;
    }

    /// `(P^T K P)^-1 y`.
    fn coarse_solve(&self, y: &mut [f64]) {
        let band = self.band;
        let nc = y.len();
        let at = |j: usize, k: usize| j * (band + 1) + (j - k);
        for j in 0..nc {
            let mut s = y[j];
            for k in j.saturating_sub(band)..j {
                s -= self.factor[at(j, k)] * y[k];
            }
            y[j] = s / self.factor[at(j, j)];
        }
        for j in (0..nc).rev() {
            let mut s = y[j];
            for k in j + 1..(j + band + 1).min(nc) {
                s -= self.factor[at(k, j)] * y[k];
            }
            y[j] = s / self.factor[at(j, j)];
        }
    }

    /// The preconditioner applied to the residual `r` of the fine system.
    fn cycle(&self, sys: &System, r: &[f64]) -> Vec<f64> {
        let m = sys.m;
        let mut t = vec![0.0; sys.orbits];
        let mut kx = vec![0.0; r.len()];
        let mut x = vec![0.0; r.len()];
        for sweep in 0..SWEEPS {
            // The first sweep starts from zero, whose product is zero.
            if sweep > 0 {
                sys.apply_k(&x, &mut t, &mut kx);
            }
            jacobi(&sys.diag_inv, m, r, &kx, &mut x);
        }
        sys.apply_k(&x, &mut t, &mut kx);
        let mut y = vec![0.0; self.coarse_len()];
        for row in 0..sys.rows {
            for &(node, l) in self.splines_of(row) {
                y[node as usize] += (0..m)
                    .map(|q| l[q] * (r[row * m + q] - kx[row * m + q]))
                    .sum::<f64>();
            }
        }
        self.coarse_solve(&mut y);
        x.par_chunks_mut(m).enumerate().for_each(|(row, xr)| {
            for &(node, l) in self.splines_of(row) {
                for q in 0..m {
                    xr[q] += l[q] * y[node as usize];
                }
            }
        });
        for _ in 0..SWEEPS {
            sys.apply_k(&x, &mut t, &mut kx);
            jacobi(&sys.diag_inv, m, r, &kx, &mut x);
        }
        x
    }
}

/// Inverts in place the `m x m` block `blk` on its kept rows and columns
/// (Gauss-Jordan; the block is symmetric positive definite there), zero
/// elsewhere.
fn invert_kept(blk: &mut [f64], keep: &[bool], m: usize) {
    let idx: Vec<usize> = (0..m).filter(|&x| keep[x]).collect();
    let n = idx.len();
    let mut a = vec![0.0; n * 2 * n];
    for (p, &x) in idx.iter().enumerate() {
        for (q, &y) in idx.iter().enumerate() {
            a[p * 2 * n + q] = blk[x * m + y];
        }
        a[p * 2 * n + n + p] = 1.0;
    }
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&x, &y| a[x * 2 * n + c].abs().total_cmp(&a[y * 2 * n + c].abs()))
            .expect("a pivot");
        if a[piv * 2 * n + c].abs() < 1e-300 {
            continue;
        }
        if piv != c {
            for q in 0..2 * n {
                a.swap(piv * 2 * n + q, c * 2 * n + q);
            }
        }
        let inv = 1.0 / a[c * 2 * n + c];
        for q in 0..2 * n {
            a[c * 2 * n + q] *= inv;
        }
        for p in 0..n {
            if p != c {
                let f = a[p * 2 * n + c];
                if f != 0.0 {
                    for q in 0..2 * n {
                        a[p * 2 * n + q] -= f * a[c * 2 * n + q];
                    }
                }
            }
        }
    }
    blk.fill(0.0);
    for (p, &x) in idx.iter().enumerate() {
        for (q, &y) in idx.iter().enumerate() {
            blk[x * m + y] = a[p * 2 * n + n + q];
        }
    }
}

/// The operator's largest frequency squared over c0^2, 1/m^2: the largest
/// eigenvalue of `-D G`, self-adjoint in the energy's inner product `<a, b> =
/// sum_i mass_i a_i b_i` (`apply` maps a field on the rows to `-D G` of it), by
/// Lanczos iteration from a fixed start. The leap-frog is stable while `c0 dt <=
/// 2 / sqrt(lambda_max)`.
pub fn largest_eigenvalue(
    n: usize,
    mass: &[f64],
    mut apply: impl FnMut(&[f64]) -> Vec<f64>,
    steps: usize,
) -> f64 {
    let dot = |a: &[f64], b: &[f64]| -> f64 {
        a.iter().zip(b).zip(mass).map(|((a, b), m)| a * b * m).sum()
    };
    // A start with every mode in it: a fixed pseudo-random field.
    let mut q: Vec<f64> = (0..n)
        .map(|i| ((i as f64 * 12.9898 + 78.233).sin() * 43758.5453).fract() - 0.5)
        .collect();
    let norm = dot(&q, &q).sqrt();
    q.iter_mut().for_each(|x| *x /= norm);
    let mut prev = vec![0.0; n];
    let (mut alphas, mut betas) = (Vec::new(), Vec::new());
    let mut beta = 0.0;
    let mut basis: Vec<Vec<f64>> = Vec::new();
    for _ in 0..steps.min(n) {
        let mut w = apply(&q);
        let alpha = dot(&w, &q);
        for x in 0..n {
            w[x] -= alpha * q[x] + beta * prev[x];
        }
        // Full reorthogonalisation: a few tens of vectors, and the largest
        // eigenvalue is then free of Lanczos's ghost copies.
        basis.push(q.clone());
        for v in &basis {
            let c = dot(&w, v);
            for x in 0..n {
                w[x] -= c * v[x];
            }
        }
        alphas.push(alpha);
        beta = dot(&w, &w).sqrt();
        if beta <= 1e-14 * alpha.abs().max(1.0) {
            break;
        }
        betas.push(beta);
        prev = std::mem::replace(&mut q, w.into_iter().map(|x| x / beta).collect());
    }
    betas.truncate(alphas.len().saturating_sub(1));
    tridiagonal_max(&alphas, &betas)
}

/// The largest eigenvalue of the symmetric tridiagonal matrix with diagonal `a`
/// and off-diagonal `b`, by bisection on its Sturm sequence.
fn tridiagonal_max(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    if n == 0 {
        return 0.0;
    }
    // Gershgorin's bounds.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let r = b.get(i).map_or(0.0, |x| x.abs()) + if i > 0 { b[i - 1].abs() } else { 0.0 };
        lo = lo.min(a[i] - r);
        hi = hi.max(a[i] + r);
    }
    // Eigenvalues below x: sign changes of the LDL^T pivots.
    let below = |x: f64| {
        let mut count = 0;
        let mut q = 1.0;
        for i in 0..n {
            let b2 = if i > 0 { b[i - 1] * b[i - 1] } else { 0.0 };
            q = a[i] - x - if i > 0 { b2 / q } else { 0.0 };
            if q == 0.0 {
                q = -1e-300;
            }
            if q < 0.0 {
                count += 1;
            }
        }
        count
    };
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if below(mid) >= n {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-15 * hi.abs() {
            break;
        }
    }
    hi
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A periodic-free patch: a jittered square lattice of `n` by `n` with
    /// `pad` unjittered rows around it (free virtual particles), spacing 1.
    fn patch(n: usize, pad: usize, jitter: f64) -> (Cloud<2>, Vec<usize>) {
        let mut c = Cloud::default();
        let mut rows = Vec::new();
        let m = n + 2 * pad;
        use rand_core::{Rng, SeedableRng};
        let mut rng = rand_xorshift::XorShiftRng::seed_from_u64(7);
        let mut rnd = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        for iy in 0..m {
            for ix in 0..m {
                let inside = (pad..pad + n).contains(&ix) && (pad..pad + n).contains(&iy);
                let (jx, jy) = if inside {
                    (jitter * rnd(), jitter * rnd())
                } else {
                    (0.0, 0.0)
                };
                if inside {
                    rows.push(c.len());
                }
                c.push([ix as f64 + jx, iy as f64 + jy], 1.0);
            }
        }
        (c, rows)
    }

    /// The operator on [`patch`]'s cloud, with the cloud, its cells and rows.
    fn built(n: usize, jitter: f64) -> (Cloud<2>, CellList<2>, Vec<usize>, Built<2>) {
        let (cloud, rows) = patch(n, 3, jitter);
        let cells = CellList::new(&cloud, kernel().support());
        let mirrors = Mirrors::none(cloud.len());
        let built = build(&kernel(), &cloud, &cells, &rows, &mirrors, 1.0);
        (cloud, cells, rows, built)
    }

    fn kernel() -> CubicSpline {
        CubicSpline::plane(1.45)
    }

    #[test]
    fn on_a_jittered_patch_the_weights_are_skew_and_exact_for_linear_fields() {
        let (cloud, _, _, built) = built(12, 0.3);
        assert!(built.residual < 1e-9, "residual {}", built.residual);
        let w = &built.weights;
        // Linear fields: gradient exact at every row.
        let f: Vec<f64> = (0..cloud.len())
            .map(|i| 0.3 + 1.7 * cloud.pos[0][i] - 0.6 * cloud.pos[1][i])
            .collect();
        // To the solver's tolerance, relative to the field: the constants'
        // condition holds to ~1e-10, which a row multiplies by its f_i.
        let size = f.iter().fold(0.0f64, |m, f| m.max(f.abs()));
        for r in 0..w.len() {
            let g = w.grad_at(r, &f);
            assert!(
                (g[0] - 1.7).abs() < 1e-9 * size && (g[1] + 0.6).abs() < 1e-9 * size,
                "{g:?}"
            );
        }
        // Skew between fluid rows: V_i w_ij = -V_j w_ji.
        let mut row_of = vec![usize::MAX; cloud.len()];
        for (r, &i) in w.rows.iter().enumerate() {
            row_of[i] = r;
        }
        let mut pairs = 0;
        for r in 0..w.len() {
            for (j, wij) in w.row(r) {
                if row_of[j] == usize::MAX {
                    continue;
                }
                let wji = w
                    .row(row_of[j])
                    .find(|&(c, _)| c == w.rows[r])
                    .map_or([0.0; 2], |(_, x)| x);
                for d in 0..2 {
                    assert!((wij[d] + wji[d]).abs() < 1e-14, "{wij:?} {wji:?}");
                }
                pairs += 1;
            }
        }
        assert!(pairs > 1000);
    }

    #[test]
    fn on_a_lattice_the_start_stays() {
        let (cloud, cells, rows, built) = built(8, 0.0);
        assert_eq!(built.iterations, 0, "residual {}", built.residual);
        let full = start(&kernel(), &cloud, &cells, &rows);
        for d in 0..2 {
            for (a, b) in built.weights.w[d].iter().zip(&full.w[d]) {
                assert!((a - b).abs() < 1e-13, "{a} {b}");
            }
        }
    }

    #[test]
    fn sixty_lanczos_steps_find_the_largest_frequency_of_a_jittered_patch() {
        let (cloud, _, rows, built) = built(16, 0.3);
        let w = built.weights;
        let mass: Vec<f64> = rows.iter().map(|&i| cloud.vol[i]).collect();
        // -D G with the virtual particles at zero.
        let apply = |x: &[f64]| {
            let mut f = vec![0.0; cloud.len()];
            for (&i, &x) in rows.iter().zip(x) {
                f[i] = x;
            }
            let mut v = [vec![0.0; cloud.len()], vec![0.0; cloud.len()]];
            for r in 0..w.len() {
                let g = w.grad_at(r, &f);
                v[0][rows[r]] = g[0];
                v[1][rows[r]] = g[1];
            }
            (0..w.len())
                .map(|r| {
                    -w.row(r)
                        .map(|(j, c)| c[0] * v[0][j] + c[1] * v[1][j])
                        .sum::<f64>()
                })
                .collect::<Vec<f64>>()
        };
        let (short, long) = (
            largest_eigenvalue(rows.len(), &mass, apply, 60),
            largest_eigenvalue(rows.len(), &mass, apply, 250),
        );
        assert!(
            short > 0.5 && short <= long * (1.0 + 1e-12),
            "{short} {long}"
        );
        assert!((long - short) / long < 1e-3, "{short} against {long}");
    }

    #[test]
    fn the_largest_eigenvalue_of_a_diagonal_matrix() {
        let d: Vec<f64> = (0..50).map(|i| 1.0 + i as f64 * 0.1).collect();
        let m = vec![1.0; 50];
        let l = largest_eigenvalue(
            50,
            &m,
            |x| x.iter().zip(&d).map(|(x, d)| x * d).collect(),
            50,
        );
        assert!((l - 5.9).abs() < 1e-10, "{l}");
    }
}
