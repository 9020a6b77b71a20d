//! 1D perfectly matched layers (`crate::pml`): the rows a `pml` end adds
//! beyond it and their damping. In 1D the field needs no split: `dp/dt + sigma
//! p = -K dv/dx`, `dv/dt + sigma v = -(1/rho0) dp/dx`. The layer's rows are
//! stepped by the per-row step (`leapfrog::vp_step`) as the fluid's, each run
//! of rows then damped: `u <- a u_old + b (u - u_old)` with the exact factors of
//! a constant rate (`crate::pml::factors`). Rows outside the layers are never
//! touched, so a scene without layers runs the bits it ran before.

use std::ops::Range;

use crate::pml::{factors, Layer};
use crate::scene::ValidScene;

/// The layers of a 1D run.
pub(crate) struct Layers {
    /// Rows each end adds (left, right) and the stepped rows in all.
    rows: [usize; 2],
    n: usize,
    /// `(a, b)` per stepped row, of a whole step and of the start's half kick.
    step: Vec<(f64, f64)>,
    half: Vec<(f64, f64)>,
    /// The rows' values before an update, by stepped row.
    old: Vec<f64>,
}

impl Layers {
    /// The layers of `scene` on `n` stepped rows, `None` without a `pml` end.
    pub(crate) fn of(scene: &ValidScene, n: usize) -> Option<Self> {
        let s = scene.scene();
        let layer = [&s.boundary.left, &s.boundary.right].map(Layer::of_end);
        if layer.iter().all(Option::is_none) {
            return None;
        }
        let rows = layer.map(|l| l.map_or(0, |l| l.thickness));
        let (c0, dx, dt) = (s.medium.c0, scene.dx(), scene.dt());
        let sigma: Vec<f64> = (0..n)
            .map(|i| match (layer[0], layer[1]) {
                (Some(l), _) if i < rows[0] => l.sigma(rows[0] - i, c0, dx),
                (_, Some(r)) if i + rows[1] >= n => r.sigma(i + rows[1] + 1 - n, c0, dx),
                _ => 0.0,
            })
            .collect();
        Some(Self {
            rows,
            n,
            step: sigma.iter().map(|&s| factors(s, dt)).collect(),
            half: sigma.iter().map(|&s| factors(s, 0.5 * dt)).collect(),
            old: vec![0.0; n],
        })
    }

    /// The layer rows among stepped rows `r`.
    fn within(&self, r: &Range<usize>) -> impl Iterator<Item = usize> {
        let (lo, hi) = (r.start, r.end.min(self.n));
        let left = lo..hi.min(self.rows[0]);
        let right = lo.max(self.n - self.rows[1])..hi;
        left.chain(right)
    }

    /// Runs `update` on rows `r` of `f` (row i is particle `first + i`), then
    /// damps the layer rows among them by a whole step.
    pub(crate) fn around(
        this: Option<&mut Self>,
        r: Range<usize>,
        first: usize,
        f: &mut [f64],
        update: impl FnOnce(&mut [f64]),
    ) {
        let Some(l) = this else {
            return update(f);
        };
        for i in l.within(&r) {
            l.old[i] = f[first + i];
        }
        update(f);
        for i in l.within(&r) {
            let ((a, b), old) = (l.step[i], l.old[i]);
            f[first + i] = a * old + b * (f[first + i] - old);
        }
    }

    /// Damps every layer row of `f` by the start's half step, `old` its values
    /// (every particle's) before the half kick.
    pub(crate) fn damp_half(&self, first: usize, old: &[f64], f: &mut [f64]) {
        for i in self.within(&(0..self.n)) {
            let ((a, b), o) = (self.half[i], old[first + i]);
            f[first + i] = a * o + b * (f[first + i] - o);
        }
    }
}
