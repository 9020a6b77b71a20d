//! The lattice run in `D` dimensions: p and v on the cubic lattice with its
//! virtual layers (`super::grid`), the interior stencil in opposite pairs (the
//! weights `super::operators` builds for an undisturbed lattice, one row being
//! every row's: the walls' images complete each support), the staggered
//! leap-frog driven by the engine's loop. Written once over D; `domain.dims = 3`
//! runs it, and at D = 2 it runs the plane's pulse between walls to the
//! plane's rounding (tested).
//!
//! Every particle's update is the same arithmetic whether the lines are split
//! over the caller's pool or not, and the sums over the fluid (errors, energy)
//! run in index order, so results do not depend on the threads.

// An axis indexes several arrays at once (positions, weights, sums): index
// loops over `0..D` say so more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

use rayon::prelude::*;

use crate::engine::{
    drive, lattice_weights, max_abs, Control, Drifted, Look, Monitor, RunOutput, Sampled, Snapshot,
    State, Stepper,
};
use crate::kernel::CubicSpline;
use crate::scene::{Method, ValidScene};

use super::grid::Grid;
use super::images::Mirror;
use super::operators::{CellList, Cloud, Derivative, Weights};

/// Fluid particles from which a step is split over the caller's pool.
const PARALLEL_MIN_FLUID: usize = 20_000;

/// Weights below this share of a stencil's largest are dropped (they are zero
/// but for the rounding of the positions).
const ZERO_WEIGHT: f64 = 1e-14;

/// A method's interior stencils on the lattice, in opposite pairs: the
/// gradient's `(offset, weights by axis)`, the divergence's by axis `(offset,
/// weight)` (zero weights left out: CSPM's x weights vanish where the offset has
/// no x).
#[derive(Debug, Clone)]
pub struct Stencil<const D: usize> {
    grad: Vec<(isize, [f64; D])>,
    div: [Vec<(isize, f64)>; D],
}

/// The gradient's and the divergence's pairs of `method` at `h_ratio` on a unit
/// lattice: the row at the centre of a patch wide enough that its support is
/// whole. `None` if a stencil is not antisymmetric (it always is on a lattice).
fn unit_pairs<const D: usize>(
    method: Method,
    h_ratio: f64,
) -> Option<[super::operators::Pairs<D>; 2]> {
    let kernel = CubicSpline::of_dims::<D>(h_ratio);
    let reach = kernel.support().ceil() as isize + 1;
    let side = (2 * reach + 1) as usize;
    let grid = Grid::<D> {
        n: [side; D],
        pad: 0,
        dx: 1.0,
        lo: [-(reach as f64); D],
    };
    let cloud: Cloud<D> = grid.cloud();
    let centre = grid.index([reach; D]);
    let cells = CellList::new(&cloud, kernel.support());
    let at = |j: usize| -> [isize; D] { std::array::from_fn(|d| cloud.pos[d][j].round() as isize) };
    let (g, d) = Derivative::of(method);
    let pairs = |op| Weights::build(op, &kernel, &cloud, &cells, &[centre]).pairs(0, at, 1e-12);
    Some([pairs(g)?, pairs(d.unwrap_or(g))?])
}

impl<const D: usize> Stencil<D> {
    /// The stencils of `method` at `h_ratio` on `grid` (spacing `grid.dx`).
    fn of(method: Method, h_ratio: f64, grid: &Grid<D>) -> Self {
        let [g, d] =
            unit_pairs::<D>(method, h_ratio).expect("a lattice's stencil goes in opposite pairs");
        let inv = 1.0 / grid.dx;
        let scale = |w: &[Vec<f64>; D]| w.iter().flatten().fold(0.0f64, |m, w| m.max(w.abs()));
        let ds = scale(&d.w);
        let grad = g
            .offsets
            .iter()
            .enumerate()
            .map(|(k, &o)| (grid.offset(o), std::array::from_fn(|a| g.w[a][k] * inv)))
            .collect();
        let div = std::array::from_fn(|a| {
            d.offsets
                .iter()
                .zip(&d.w[a])
                .filter(|(_, w)| w.abs() > ZERO_WEIGHT * ds)
                .map(|(&o, &w)| (grid.offset(o), w * inv))
                .collect()
        });
        Self { grad, div }
    }
}

/// The staggered leap-frog's stability limit (the largest `c0 dt / dx` at which
/// no mode of the interior stencils grows) of `method` at `h_ratio` in `D`
/// dimensions, by von Neumann analysis: with `g_a(k) = 2 sum w_a sin(k . o)` the
/// gradient's symbol and `d_a(k)` the divergence's, a mode's frequency squared
/// is `c0^2 sum_a d_a g_a / dx^2`, and the leap-frog is stable while `CFL <= 2 /
/// sqrt(max_k sum_a d_a g_a)`. The maximum over the Brillouin zone's positive
/// part (the symbols' symmetry leaves it): a grid, then a shrinking pattern
/// search about its best point.
pub fn stability_limit<const D: usize>(method: Method, h_ratio: f64) -> Option<f64> {
    use std::f64::consts::PI;
    let [g, d] = unit_pairs::<D>(method, h_ratio)?;
    let symbol = |p: &super::operators::Pairs<D>, k: &[f64; D]| -> [f64; D] {
        let mut s = [0.0; D];
        for (n, o) in p.offsets.iter().enumerate() {
            let phase: f64 = (0..D).map(|a| k[a] * o[a] as f64).sum();
            let sin = phase.sin();
            for (a, s) in s.iter_mut().enumerate() {
                *s += 2.0 * p.w[a][n] * sin;
            }
        }
        s
    };
    let lambda = |k: &[f64; D]| {
        let (gs, ds) = (symbol(&g, k), symbol(&d, k));
        (0..D).map(|a| gs[a] * ds[a]).sum::<f64>()
    };
    let n = match D {
        1 => 512,
        2 => 64,
        _ => 24,
    };
    let step = PI / n as f64;
    let mut best = ([0.0; D], f64::NEG_INFINITY);
    let mut k = vec![0usize; D];
    loop {
        let kk: [f64; D] = std::array::from_fn(|a| k[a] as f64 * step);
        let l = lambda(&kk);
        if l > best.1 {
            best = (kk, l);
        }
        let mut a = 0;
        while a < D {
            k[a] += 1;
            if k[a] <= n {
                break;
            }
            k[a] = 0;
            a += 1;
        }
        if a == D {
            break;
        }
    }
    let mut h = step;
    while h > 1e-10 {
        let mut improved = false;
        for a in 0..D {
            for s in [h, -h] {
                let mut c = best.0;
                c[a] = (c[a] + s).clamp(0.0, PI);
                let l = lambda(&c);
                if l > best.1 {
                    best = (c, l);
                    improved = true;
                }
            }
        }
        if !improved {
            h *= 0.5;
        }
    }
    (best.1 > 0.0).then(|| 2.0 / best.1.sqrt())
}

/// The state: p and v on every stored particle of the lattice.
pub(crate) struct Space<const D: usize> {
    grid: Grid<D>,
    st: Stencil<D>,
    walls: [[Option<Mirror>; 2]; D],
    /// The first particle of each fluid line along the first axis, with the
    /// energy weight of its other coordinates (a wall layer holds half a cell).
    lines: Vec<(usize, f64)>,
    exact: Exact<D>,
    p: Vec<f64>,
    v: [Vec<f64>; D],
    rho0: f64,
    /// Bulk modulus rho0 c0^2, Pa.
    k: f64,
    dt: f64,
    parallel: bool,
}

/// The exact field in `D` dimensions: the pulse and its images about the walls
/// (3D: `super::exact`, the closed form; the plane: the CAA pulse by
/// quadrature, `crate::plane::exact`).
pub(crate) enum Exact<const D: usize> {
    Space(super::exact::Field),
    Plane(crate::plane::exact::Field, f64),
}

impl<const D: usize> Exact<D> {
    fn of(scene: &ValidScene) -> Self {
        match D {
            3 => Exact::Space(super::exact::Field::for_run(scene.scene())),
            // Tabulated out to the pulse's reach (zero beyond).
            2 => Exact::Plane(
                crate::plane::exact::Field::for_run(scene.scene()),
                f64::INFINITY,
            ),
            _ => unreachable!("the lattice run is 2D or 3D"),
        }
    }

    /// `(p, slope along the travel)` at the points `x` (by axis), time `t`.
    fn at(&self, x: &[Vec<f64>; D], t: f64, eps: f64) -> (Vec<f64>, Vec<f64>) {
        let n = x[0].len();
        match self {
            Exact::Space(f) => (0..n)
                .map(|i| {
                    f.at(
                        std::array::from_fn(|a| if a < D { x[a][i] } else { 0.0 }),
                        t,
                    )
                })
                .unzip(),
            Exact::Plane(f, r_max) => {
                let frame = f.frame(t, *r_max);
                (0..n)
                    .map(|i| {
                        (
                            frame.at(x[0][i], x[1][i]).0,
                            frame.slope(x[0][i], x[1][i], eps),
                        )
                    })
                    .unzip()
            }
        }
    }

    /// p at one point `[x, y, z]` (the first D read), time `t`.
    fn p_at(&self, at: [f64; 3], t: f64) -> f64 {
        match self {
            Exact::Space(f) => f.at(at, t).0,
            Exact::Plane(f, _) => f.p_at(at[0], at[1], t),
        }
    }

    fn amplitude(&self) -> f64 {
        match self {
            Exact::Space(f) => f.pulse.amplitude,
            Exact::Plane(f, _) => f.amplitude(),
        }
    }
}

/// Partial sums of the errors over a block of the fluid, combined in index order.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    num: f64,
    den: f64,
    max: f64,
    shift_num: f64,
    shift_den: f64,
}

impl Sums {
    fn of(p: &[f64], exact: &[f64], slope: &[f64]) -> Self {
        let mut s = Sums::default();
        for ((a, e), g) in p.iter().zip(exact).zip(slope) {
            let d = a - e;
            s.num += d * d;
            s.den += e * e;
            s.max = s.max.max(d.abs());
            s.shift_num += d * g;
            s.shift_den += g * g;
        }
        s
    }

    fn add(self, o: Sums) -> Sums {
        Sums {
            num: self.num + o.num,
            den: self.den + o.den,
            max: self.max.max(o.max),
            shift_num: self.shift_num + o.shift_num,
            shift_den: self.shift_den + o.shift_den,
        }
    }
}

impl<const D: usize> Space<D> {
    fn new(scene: &ValidScene, n: [usize; D], parallel_from: usize) -> Self {
        let s = scene.scene();
        let dx = scene.dx();
        let h = scene.h();
        let kernel = CubicSpline::of_dims::<D>(h);
        let pad = (kernel.support() / dx).ceil() as usize;
        let d = &s.domain;
        let lo_all = [d.x_min, d.y_min(), d.z_min()];
        let grid = Grid::<D> {
            n,
            pad,
            dx,
            lo: std::array::from_fn(|a| lo_all[a]),
        };
        let st = Stencil::of(s.numerics.method, s.numerics.h_ratio, &grid);
        let sides = crate::scene::schema::space_sides(s);
        let walls = std::array::from_fn(|a| {
            std::array::from_fn(|e| match sides[2 * a + e].1.kind {
                crate::scene::BoundaryKind::Rigid => Some(Mirror::Rigid),
                crate::scene::BoundaryKind::Soft => Some(Mirror::Soft),
                _ => None,
            })
        });
        let half = |i: usize, a: usize| if i == 0 || i + 1 == n[a] { 0.5 } else { 1.0 };
        let strides = grid.strides();
        let lines = grid
            .lines()
            .into_iter()
            .map(|b| {
                let w: f64 = (1..D)
                    .map(|a| half((b / strides[a]) % grid.width(a) - pad, a))
                    .product();
                (b, w)
            })
            .collect();
        let total = grid.len();
        let fluid: usize = n.iter().product();
        let m = &s.medium;
        Self {
            exact: Exact::of(scene),
            st,
            walls,
            lines,
            p: vec![0.0; total],
            v: std::array::from_fn(|_| vec![0.0; total]),
            rho0: m.rho0,
            k: m.rho0 * m.c0 * m.c0,
            dt: scene.dt(),
            parallel: fluid >= parallel_from && rayon::current_num_threads() > 1,
            grid,
        }
    }

    /// Fluid particles.
    fn fluid(&self) -> usize {
        self.grid.n.iter().product()
    }

    /// Fluid lines per stored layer of the last axis.
    fn lines_per_layer(&self) -> usize {
        self.grid.n[1..D - 1].iter().product()
    }

    /// The fluid's positions, line by line, for the layers `layers` of the last
    /// axis.
    fn positions(&self, layers: std::ops::Range<usize>) -> [Vec<f64>; D] {
        let per = self.lines_per_layer();
        let n0 = self.grid.n[0];
        let g = &self.grid;
        let s = g.strides();
        let mut x: [Vec<f64>; D] =
            std::array::from_fn(|_| Vec::with_capacity(layers.len() * per * n0));
        for &(b, _) in &self.lines[layers.start * per..layers.end * per] {
            for k in 0..n0 {
                let i = b + k;
                for (a, x) in x.iter_mut().enumerate() {
                    let q = (i / s[a]) % g.width(a);
                    x.push(g.lo[a] + (q as f64 - g.pad as f64) * g.dx);
                }
            }
        }
        x
    }

    /// The exact field at t = 0 on the fluid (at rest), then the walls' images
    /// (with `output.exact = false` the same values, from [`Exact::of`]'s
    /// initial terms alone).
    fn initial(&mut self) {
        let layers = self.grid.n[D - 1];
        let x = self.positions(0..layers);
        let (p0, _) = self.exact.at(&x, 0.0, 1e-3 * self.grid.dx);
        let n0 = self.grid.n[0];
        for (l, &(b, _)) in self.lines.iter().enumerate() {
            self.p[b..b + n0].copy_from_slice(&p0[l * n0..(l + 1) * n0]);
        }
        self.grid.mirror(&self.walls, Some(&mut self.p), None);
    }

    /// The snapshot at `t` of a scene without an exact solution (`output.exact =
    /// false`): the energy and, with `fields`, the positions and p; no exact
    /// field, so the errors and the shift are NaN.
    fn unmeasured(&self, v: &[Vec<f64>; D], t: f64, fields: bool) -> Snapshot {
        let energy = self.energy_of(v);
        if !fields {
            return Snapshot::unmeasured(t, energy, [None, None, None], None);
        }
        let n0 = self.grid.n[0];
        let mut xs = self.positions(0..self.grid.n[D - 1]).into_iter();
        let positions = [xs.next(), xs.next(), xs.next()];
        let p = self
            .lines
            .iter()
            .flat_map(|&(b, _)| self.p[b..b + n0].iter().copied())
            .collect();
        Snapshot::unmeasured(t, energy, positions, Some(p))
    }

    /// The fluid layers of `f` along the last axis, as mutable slices, one a layer.
    fn layers<'a>(&self, f: &'a mut [f64]) -> impl Iterator<Item = &'a mut [f64]> {
        let s = self.grid.strides()[D - 1];
        let first = self.grid.pad * s;
        f[first..first + self.grid.n[D - 1] * s].chunks_mut(s)
    }

    /// `v += -scale / rho0 G p` over the fluid, into `v`.
    fn kick_into(&self, scale: f64, v: &mut [Vec<f64>; D]) {
        let alpha = -scale / self.rho0;
        let (n0, per) = (self.grid.n[0], self.lines_per_layer());
        let s = self.grid.strides()[D - 1];
        let mut its = v.each_mut().map(|v| self.layers(v));
        let slabs: Vec<[&mut [f64]; D]> = (0..self.grid.n[D - 1])
            .map(|_| its.each_mut().map(|it| it.next().expect("a layer a slab")))
            .collect();
        // A scratch line per thread, not per layer and step.
        let work = |acc: &mut Vec<f64>, (z, mut slab): (usize, [&mut [f64]; D])| {
            let origin = (z + self.grid.pad) * s;
            for &(b, _) in &self.lines[z * per..(z + 1) * per] {
                gradient_line(&self.st.grad, &self.p, b, n0, acc);
                let local = b - origin;
                for (a, out) in slab.iter_mut().enumerate() {
                    for (o, g) in out[local..local + n0].iter_mut().zip(&acc[a * n0..]) {
                        *o += alpha * g;
                    }
                }
            }
        };
        if self.parallel {
            let scratch = || vec![0.0; D * n0];
            slabs
                .into_par_iter()
                .enumerate()
                .for_each_init(scratch, work);
        } else {
            let mut acc = vec![0.0; D * n0];
            slabs
                .into_iter()
                .enumerate()
                .for_each(|l| work(&mut acc, l));
        }
    }

    fn kick(&mut self, scale: f64) {
        let mut v = std::mem::replace(&mut self.v, std::array::from_fn(|_| Vec::new()));
        self.kick_into(scale, &mut v);
        self.v = v;
        self.grid.mirror(&self.walls, None, Some(&mut self.v));
    }

    /// `p += -dt K D v` over the fluid, then the walls' images of p.
    fn advance_p(&mut self) {
        let alpha = -self.dt * self.k;
        let (n0, per) = (self.grid.n[0], self.lines_per_layer());
        let s = self.grid.strides()[D - 1];
        let mut p = std::mem::take(&mut self.p);
        {
            let slabs: Vec<&mut [f64]> = self.layers(&mut p).collect();
            let work = |acc: &mut Vec<f64>, (z, slab): (usize, &mut [f64])| {
                let origin = (z + self.grid.pad) * s;
                for &(b, _) in &self.lines[z * per..(z + 1) * per] {
                    divergence_line(&self.st.div, &self.v, b, n0, acc);
                    let local = b - origin;
                    for (o, a) in slab[local..local + n0].iter_mut().zip(acc.iter()) {
                        *o += alpha * a;
                    }
                }
            };
            if self.parallel {
                let scratch = || vec![0.0; n0];
                slabs
                    .into_par_iter()
                    .enumerate()
                    .for_each_init(scratch, work);
            } else {
                let mut acc = vec![0.0; n0];
                slabs
                    .into_iter()
                    .enumerate()
                    .for_each(|l| work(&mut acc, l));
            }
        }
        self.p = p;
        self.grid.mirror(&self.walls, Some(&mut self.p), None);
    }

    /// The stored particles and weights of p at the point `at` (probes and
    /// receivers): the lattice's tensor-product cubic
    /// (`crate::engine::lattice_weights`).
    fn weights_at(&self, at: [f64; D]) -> Vec<(usize, f64)> {
        let g = &self.grid;
        lattice_weights(
            at,
            g.n,
            g.lo,
            g.dx,
            |k| {
                let i = g.index(std::array::from_fn(|a| k[a] as isize));
                (i, std::array::from_fn(|a| g.lo[a] + k[a] as f64 * g.dx))
            },
            false,
        )
    }

    /// Acoustic energy of the fluid, J: `sum_i V_i (p^2 / (2 K) + rho0 |v|^2 / 2)`
    /// with the trapezoidal volumes (a wall layer holds half its cell).
    fn energy_of(&self, v: &[Vec<f64>; D]) -> f64 {
        let vol = self.grid.dx.powi(D as i32);
        let (kp, kv) = (0.5 / self.k, 0.5 * self.rho0);
        let n0 = self.grid.n[0];
        let mut e = 0.0;
        for &(b, w) in &self.lines {
            for k in 0..n0 {
                let i = b + k;
                let wk = if k == 0 || k + 1 == n0 { 0.5 * w } else { w };
                let v2: f64 = v.iter().map(|v| v[i] * v[i]).sum();
                e += wk * (kp * self.p[i] * self.p[i] + kv * v2);
            }
        }
        vol * e
    }
}

/// Particles a block of the gradient sums at once, in registers: D x 8 sums
/// are six of AVX2's sixteen registers in 3D.
const GRAD_BLOCK: usize = 8;
/// The divergence's one sum a particle: 16 are four registers.
const DIV_BLOCK: usize = 16;

/// The gradient of `p` along one fluid line from index `b`, `n0` long:
/// `acc[a * n0 + k]` its component a at the line's particle k. Blocks of
/// [`GRAD_BLOCK`] particles sum over the pairs in registers, the rest one by
/// one; each particle's sum is over the pairs in their order either way.
fn gradient_line<const D: usize>(
    pairs: &[(isize, [f64; D])],
    p: &[f64],
    b: usize,
    n0: usize,
    acc: &mut [f64],
) {
    let mut k = 0;
    while k + GRAD_BLOCK <= n0 {
        gradient_block::<D, GRAD_BLOCK>(pairs, p, b + k, n0, &mut acc[k..]);
        k += GRAD_BLOCK;
    }
    while k < n0 {
        gradient_block::<D, 1>(pairs, p, b + k, n0, &mut acc[k..]);
        k += 1;
    }
}

#[inline(always)]
fn gradient_block<const D: usize, const B: usize>(
    pairs: &[(isize, [f64; D])],
    p: &[f64],
    at: usize,
    n0: usize,
    out: &mut [f64],
) {
    let mut sum = [[0.0; B]; D];
    for &(o, w) in pairs {
        let hi: &[f64; B] = p[(at as isize + o) as usize..][..B]
            .try_into()
            .expect("B values");
        let lo: &[f64; B] = p[(at as isize - o) as usize..][..B]
            .try_into()
            .expect("B values");
        for j in 0..B {
            let e = hi[j] - lo[j];
            for a in 0..D {
                sum[a][j] += w[a] * e;
            }
        }
    }
    for (a, s) in sum.iter().enumerate() {
        out[a * n0..a * n0 + B].copy_from_slice(s);
    }
}

/// The divergence of `v` along one fluid line from index `b`, `n0` long, in
/// blocks as [`gradient_line`].
fn divergence_line<const D: usize>(
    div: &[Vec<(isize, f64)>; D],
    v: &[Vec<f64>; D],
    b: usize,
    n0: usize,
    acc: &mut [f64],
) {
    let mut k = 0;
    while k + DIV_BLOCK <= n0 {
        divergence_block::<D, DIV_BLOCK>(div, v, b + k, &mut acc[k..]);
        k += DIV_BLOCK;
    }
    while k < n0 {
        divergence_block::<D, 1>(div, v, b + k, &mut acc[k..]);
        k += 1;
    }
}

#[inline(always)]
fn divergence_block<const D: usize, const B: usize>(
    div: &[Vec<(isize, f64)>; D],
    v: &[Vec<f64>; D],
    at: usize,
    out: &mut [f64],
) {
    let mut sum = [0.0; B];
    for (pairs, v) in div.iter().zip(v) {
        for &(o, w) in pairs {
            let hi: &[f64; B] = v[(at as isize + o) as usize..][..B]
                .try_into()
                .expect("B values");
            let lo: &[f64; B] = v[(at as isize - o) as usize..][..B]
                .try_into()
                .expect("B values");
            for j in 0..B {
                sum[j] += w * (hi[j] - lo[j]);
            }
        }
    }
    out[..B].copy_from_slice(&sum);
}

impl<const D: usize> State for Space<D> {
    type V = [Vec<f64>; D];

    fn dt(&self) -> f64 {
        self.dt
    }

    fn max_abs_p(&self) -> Option<f64> {
        let n0 = self.grid.n[0];
        let mut m = 0.0f64;
        for &(b, _) in &self.lines {
            let line = max_abs(&self.p[b..b + n0])?;
            m = if line > m { line } else { m };
        }
        Some(m)
    }

    fn watch_energy(&self) -> f64 {
        self.energy_of(&self.v)
    }

    fn roughness(&self) -> (f64, f64) {
        let s = self.grid.strides();
        let n0 = self.grid.n[0];
        let (mut square, mut rough) = (0.0, 0.0);
        for &(b, _) in &self.lines {
            for i in b..b + n0 {
                let c = self.p[i];
                square += c * c;
                for &st in &s {
                    let dd = self.p[i + st] - 2.0 * c + self.p[i - st];
                    rough += dd * dd;
                }
            }
        }
        (square, rough)
    }

    fn snapshot(&self, v: &[Vec<f64>; D], t: f64, fields: bool, exact: bool) -> Snapshot {
        let layers = self.grid.n[D - 1];
        let n0 = self.grid.n[0];
        let per = self.lines_per_layer();
        let eps = 1e-3 * self.grid.dx;
        if !exact {
            return self.unmeasured(v, t, fields);
        }
        // Layer by layer over the pool: the exact field is most of a snapshot.
        let one = |z: usize| {
            let x = self.positions(z..z + 1);
            let (exact, slope) = self.exact.at(&x, t, eps);
            let p: Vec<f64> = self.lines[z * per..(z + 1) * per]
                .iter()
                .flat_map(|&(b, _)| self.p[b..b + n0].iter().copied())
                .collect();
            let sums = Sums::of(&p, &exact, &slope);
            (sums, fields.then_some((x, p, exact)))
        };
        let parts: Vec<_> = if self.parallel {
            (0..layers).into_par_iter().map(one).collect()
        } else {
            (0..layers).map(one).collect()
        };
        let sums = parts.iter().fold(Sums::default(), |s, (p, _)| s.add(*p));
        let l_error = if sums.num == 0.0 {
            0.0
        } else {
            (sums.num / sums.den).sqrt()
        };
        let shift = if sums.shift_den > 0.0 {
            -sums.shift_num / sums.shift_den
        } else {
            f64::NAN
        };
        let mut snap = Snapshot {
            t,
            l_error,
            m_error: sums.max,
            shift,
            energy: self.energy_of(v),
            x: None,
            y: None,
            z: None,
            p: None,
            p_exact: None,
        };
        if fields {
            let n = self.fluid();
            let mut xs: [Vec<f64>; D] = std::array::from_fn(|_| Vec::with_capacity(n));
            let (mut p, mut exact) = (Vec::with_capacity(n), Vec::with_capacity(n));
            for (_, f) in parts {
                let (x, pp, e) = f.expect("fields asked");
                for (a, x) in x.into_iter().enumerate() {
                    xs[a].extend(x);
                }
                p.extend(pp);
                exact.extend(e);
            }
            let mut xs = xs.into_iter();
            snap.x = xs.next();
            snap.y = xs.next();
            snap.z = xs.next();
            snap.p = Some(p);
            snap.p_exact = Some(exact);
        }
        snap
    }

    fn sampled(&self) -> Sampled<'_> {
        Sampled::Stored(&self.p)
    }
}

/// The staggered leap-frog: after each step v is half a step ahead of p.
struct Leapfrog<const D: usize> {
    whole: [Vec<f64>; D],
}

impl<const D: usize> Stepper<Space<D>> for Leapfrog<D> {
    fn step(&mut self, sys: &mut Space<D>, _n: u64) -> Result<(), Drifted> {
        sys.advance_p();
        sys.kick(sys.dt);
        Ok(())
    }

    fn settle(&mut self, _sys: &mut Space<D>, _done: u64, _look: Look) {}

    fn whole_step_v(&mut self, sys: &Space<D>) -> &[Vec<f64>; D] {
        // v^{n+1/2} + dt / (2 rho0) G p^n over the fluid.
        for (w, v) in self.whole.iter_mut().zip(&sys.v) {
            w.clear();
            w.extend_from_slice(v);
        }
        sys.kick_into(-0.5 * sys.dt, &mut self.whole);
        &self.whole
    }
}

/// Runs a validated scene on the `D`-dimensional lattice of `n` fluid particles
/// a side (see [`crate::run::run`], which calls it for 3D scenes).
pub(crate) fn run<const D: usize>(
    scene: &ValidScene,
    n: [usize; D],
    control: &Control,
) -> RunOutput {
    let mut sys = Space::<D>::new(
        scene,
        n,
        control.parallel_from.unwrap_or(PARALLEL_MIN_FLUID),
    );
    sys.initial();
    let amplitude = sys.max_abs_p().unwrap_or(0.0).max(sys.exact.amplitude());
    let energy0 = sys.watch_energy();
    let mut monitor = Monitor::plain(scene, control, amplitude, energy0)
        .with_points(scene, |at| sys.weights_at(std::array::from_fn(|a| at[a])));
    let v0 = std::mem::replace(&mut sys.v, std::array::from_fn(|_| Vec::new()));
    monitor.record(&sys, &v0, 0, 0.0);
    sys.v = v0;
    // The half kick to v^{1/2}.
    sys.kick(0.5 * sys.dt);
    let mut stepper = Leapfrog {
        whole: std::array::from_fn(|_| Vec::new()),
    };
    let (status, done) = if sys.parallel {
        let (sys, stepper, monitor) = (&mut sys, &mut stepper, &mut monitor);
        rayon::scope(move |_| drive(sys, stepper, monitor))
    } else {
        drive(&mut sys, &mut stepper, &mut monitor)
    };
    let sizes = (sys.fluid(), sys.grid.len() - sys.fluid());
    monitor.fixed_output(scene, (status, done), sizes, energy0, |at, t| {
        sys.exact.p_at(at, t)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{case, resolve, Limits};
    use serde_json::json;

    /// Written once over D: at D = 2 the lattice run is the plane's run of the
    /// pulse between rigid and soft walls, to the rounding of their different
    /// sums (the plane's register blocks; here the pairs in the row's order).
    #[test]
    fn in_the_plane_it_runs_the_planes_pulse_to_rounding() {
        for (method, wall) in [("cspm", "rigid"), ("cspm-full", "soft"), ("sph", "rigid")] {
            let side = json!({ "kind": wall });
            let sets: Vec<(String, serde_json::Value)> = vec![
                ("numerics.dx".into(), json!(0.5)),
                ("numerics.method".into(), json!(method)),
                ("domain.x_min".into(), json!(-10.0)),
                ("domain.x_max".into(), json!(10.0)),
                ("domain.y_min".into(), json!(-6.0)),
                ("domain.y_max".into(), json!(6.0)),
                ("output.fields".into(), json!(true)),
                ("boundary.left".into(), side.clone()),
                ("boundary.right".into(), side.clone()),
                ("boundary.bottom".into(), side.clone()),
                ("boundary.top".into(), side),
            ];
            let scene = resolve(
                case("pulse2d").unwrap().to_value(),
                &sets,
                &Limits::default(),
            )
            .unwrap();
            let g = scene.plane().unwrap();
            let ours = run::<2>(&scene, [g.nx, g.ny], &Control::default());
            let plane = crate::plane::run::run(&scene, &Control::default());
            assert_eq!(ours.steps_done, plane.steps_done);
            assert_eq!(ours.particles, plane.particles);
            let (a, b) = (
                ours.snapshots.last().unwrap(),
                plane.snapshots.last().unwrap(),
            );
            assert_eq!(a.x, b.x);
            assert_eq!(a.y, b.y);
            let (pa, pb) = (a.p.as_ref().unwrap(), b.p.as_ref().unwrap());
            let peak = pb.iter().fold(0.0f64, |m, p| m.max(p.abs()));
            let worst = pa
                .iter()
                .zip(pb)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(
                worst < 1e-12 * peak,
                "{method}/{wall}: p differs by {worst} of {peak}"
            );
            assert!(
                (a.l_error - b.l_error).abs() < 1e-9 * b.l_error,
                "{method}/{wall}: {} vs {}",
                a.l_error,
                b.l_error
            );
            assert!((a.energy - b.energy).abs() < 1e-9 * b.energy);
        }
    }

    /// The von Neumann limit at D = 2 is the plane analysis's.
    #[test]
    fn the_stability_limit_is_the_planes_in_the_plane() {
        for (method, h) in [
            (Method::Cspm, 1.45),
            (Method::Sph, 1.2),
            (Method::Cspm, 1.0),
        ] {
            let ours = stability_limit::<2>(method, h).unwrap();
            let theirs = crate::plane::dispersion::LatticeSymbol::of(method, h).stability_limit();
            assert!(
                (ours - theirs).abs() < 1e-6 * theirs,
                "{method:?} {h}: {ours} vs {theirs}"
            );
            let line = crate::dispersion::stability_limit(method, h);
            let one = stability_limit::<1>(method, h).unwrap();
            assert!(
                (one - line).abs() < 1e-6 * line,
                "1D {method:?} {h}: {one} vs {line}"
            );
        }
        // Each dimension more lowers it.
        let (d2, d3) = (
            stability_limit::<2>(Method::Cspm, 1.45).unwrap(),
            stability_limit::<3>(Method::Cspm, 1.45).unwrap(),
        );
        assert!(d3 < d2, "{d3} vs {d2}");
    }
}
