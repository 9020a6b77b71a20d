//! The plane's perfectly matched layers (`crate::pml`): the rows and columns
//! of particles a `pml` side adds to the lattice, their damping by direction,
//! and the split-field step of p and v on them.
//!
//! The layers are lattice rows like the fluid's, stepped by the same stencil;
//! the side closing each is a rigid wall (images) on its outermost row. After a
//! row's undamped update (the fused step's or the two-pass step's, which both
//! call the row functions here, so they agree to the bit) the layer particles
//! of that row are corrected: `v_x <- a_x v_x + b_x dv_x` from the value before
//! the update and the update's change `dv_x`, likewise v_y with the row's
//! factors; p is kept split, `p = p_x + p_y`, with `p_x` stored, and its change
//! split into the divergence's x part `dp_x` (its x terms, summed again in the
//! stencil's order) and the rest, each damped by its direction's factors
//! (`crate::pml::factors`). Particles outside every layer are never touched, so
//! a scene without layers runs the bits it ran before.

use std::ops::Range;

use crate::pml::{factors, Layer};
use crate::scene::ValidScene;

/// The damping factors `(a, b)` of one step length, by lattice column (x)
/// and row (y); `(1, 1)` outside the layers.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Damping {
    x: Vec<(f64, f64)>,
    y: Vec<(f64, f64)>,
}

/// The layers of a run.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Layers {
    /// Rows each side adds: left, right, bottom, top.
    pub(super) rows: [usize; 4],
    /// The factors of a whole step and of the start's half kick.
    pub(super) step: Damping,
    pub(super) half: Damping,
    /// Lattice columns and rows (fluid and layers).
    nx: usize,
    ny: usize,
    /// The divergence's x pairs alone (its y pairs empty), as the blocked
    /// row kernel takes them; set with the stencil ([`Layers::with_stencil`]).
    div_x: [Vec<(usize, f64)>; 2],
    /// Each side's layer, and where the fluid ends (x_min, x_max, y_min,
    /// y_max), m; c0 and dx, for a plane wave's decay in the layers.
    layer: [Option<Layer>; 4],
    ends: [f64; 4],
    c0: f64,
    dx: f64,
}

impl Layers {
    /// The layers of `scene` (`None` with no `pml` side) on a lattice of `nx`
    /// by `ny` stepped particles (layers included).
    pub(super) fn of(scene: &ValidScene, nx: usize, ny: usize) -> Option<Self> {
        let sides = crate::scene::schema::plane_sides(scene.scene());
        let layer = sides.map(|(_, b)| Layer::of(&b));
        if layer.iter().all(Option::is_none) {
            return None;
        }
        let rows = layer.map(|l| l.map_or(0, |l| l.thickness));
        let (c0, dx, dt) = (scene.scene().medium.c0, scene.dx(), scene.dt());
        // sigma along one axis of `n` particles: the low side's layer is its
        // first `lo` particles (depth lo - i rows), the high side's the last.
        let axis = |n: usize, lo: Option<Layer>, hi: Option<Layer>| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    let (nlo, nhi) = (lo.map_or(0, |l| l.thickness), hi.map_or(0, |l| l.thickness));
                    match (lo, hi) {
                        (Some(l), _) if i < nlo => l.sigma(nlo - i, c0, dx),
                        (_, Some(h)) if i + nhi >= n => h.sigma(i + nhi + 1 - n, c0, dx),
                        _ => 0.0,
                    }
                })
                .collect()
        };
        let sx = axis(nx, layer[0], layer[1]);
        let sy = axis(ny, layer[2], layer[3]);
        let damping = |step: f64| Damping {
            x: sx.iter().map(|&s| factors(s, step)).collect(),
            y: sy.iter().map(|&s| factors(s, step)).collect(),
        };
        Some(Self {
            rows,
            step: damping(dt),
            half: damping(0.5 * dt),
            nx,
            ny,
            div_x: [Vec::new(), Vec::new()],
            layer,
            ends: {
                let d = &scene.scene().domain;
                [d.x_min, d.x_max, d.y_min(), d.y_max()]
            },
            c0,
            dx,
        })
    }

    /// The factor a plane wave of direction `dir` (its cosines) has decayed by
    /// at `(x, y)` in the continuum's layers: `exp(-(|cos| int sigma_x + |sin|
    /// int sigma_y) / c0)`, 1 in the fluid. What an incident side carries where
    /// it runs along a layer (the wave there is the layer's, not the free one).
    pub(super) fn decay(&self, x: f64, y: f64, dir: (f64, f64)) -> f64 {
        let [x0, x1, y0, y1] = self.ends;
        let depth = |k: usize, d: f64| {
            self.layer[k].map_or(0.0, |l| l.integral(d.max(0.0), self.c0, self.dx))
        };
        let ix = depth(0, x0 - x) + depth(1, x - x1);
        let iy = depth(2, y0 - y) + depth(3, y - y1);
        (-(dir.0.abs() * ix + dir.1.abs() * iy) / self.c0).exp()
    }

    /// These layers on the divergence whose x pairs are `div_x`.
    pub(super) fn with_stencil(mut self, div_x: &[(usize, f64)]) -> Self {
        self.div_x = [div_x.to_vec(), Vec::new()];
        self
    }

    /// The columns of lattice row `r` that lie in a layer: the whole row in a
    /// bottom or top layer, else the left and right layers' columns.
    pub(super) fn columns(&self, r: usize) -> [Range<usize>; 2] {
        let [l, rt, b, t] = self.rows;
        if r < b || r + t >= self.ny {
            [0..self.nx, 0..0]
        } else {
            [0..l, self.nx - rt..self.nx]
        }
    }

    /// Keeps row `r`'s layer values of `f` (the row's `nx` values) in `old`.
    pub(super) fn keep(&self, r: usize, f: &[f64], old: &mut [f64]) {
        for c in self.columns(r) {
            old[c.clone()].copy_from_slice(&f[c]);
        }
    }

    /// p's split-field step on row `r`'s layer particles, after its undamped
    /// update: `old` the row's p before it, `p` and `px` the row's p (updated)
    /// and x part (before; set here), `vx` the x velocity read with the row's
    /// first particle at `centre`, `alpha` the update's `-dt K`; `dpx` a row
    /// of scratch.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn damp_p(
        &self,
        d: &Damping,
        r: usize,
        alpha: f64,
        old: &[f64],
        p: &mut [f64],
        px: &mut [f64],
        vx: &[f64],
        centre: usize,
        dpx: &mut [f64],
    ) {
        let (ay, by) = d.y[r];
        for c in self.columns(r) {
            // The x part of the update: the divergence's x terms, in the
            // blocked kernel's order (the same sum it took them in).
            let part = &mut dpx[c.clone()];
            part.fill(0.0);
            super::divergence_row(&self.div_x, vx, vx, centre + c.start, alpha, part);
            for i in c {
                let dpx = dpx[i];
                let (ax, bx) = d.x[i];
                let x = ax * px[i] + bx * dpx;
                let y = ay * (old[i] - px[i]) + by * (p[i] - old[i] - dpx);
                px[i] = x;
                p[i] = x + y;
            }
        }
    }

    /// v's step on row `r`'s layer particles after its undamped kick: `old_x`
    /// and `old_y` the row's v before it, `vx` and `vy` after.
    pub(super) fn damp_v(
        &self,
        d: &Damping,
        r: usize,
        old_x: &[f64],
        old_y: &[f64],
        vx: &mut [f64],
        vy: &mut [f64],
    ) {
        let (ay, by) = d.y[r];
        for c in self.columns(r) {
            for i in c {
                let (ax, bx) = d.x[i];
                vx[i] = ax * old_x[i] + bx * (vx[i] - old_x[i]);
                vy[i] = ay * old_y[i] + by * (vy[i] - old_y[i]);
            }
        }
    }

    /// p's x part at the start, on row `r`'s layer particles: a travelling
    /// wave's share `v_x^2 / |v|^2` of p (a plane wave's split), half of it
    /// where the fluid is at rest.
    pub(super) fn split(&self, r: usize, p: &[f64], vx: &[f64], vy: &[f64], px: &mut [f64]) {
        for c in self.columns(r) {
            for i in c {
                let v2 = vx[i] * vx[i] + vy[i] * vy[i];
                let share = if v2 > 0.0 { vx[i] * vx[i] / v2 } else { 0.5 };
                px[i] = share * p[i];
            }
        }
    }
}
