//! Probes: p at given points in space and time (`output.probes`), the scalar
//! functionals verification works on (Richardson extrapolation, the GCI); and
//! receivers (`output.receivers`): p at a point over time, every few steps, the
//! way acousticians look at a signal, with the exact one beside it.
//!
//! A probe's value is interpolated at fourth order in both directions: cubic
//! Lagrange through the four fluid particles nearest x (their positions at each
//! step, so moving particles are followed), at each of the four whole steps nearest
//! t, then cubic Lagrange in time through those four values. The error is
//! O(dx^4 + dt^4), two orders below the scheme's, so a probe converges as the run
//! does. Cubics are reproduced exactly (tested). Runs of fewer than three steps
//! use the levels they have (lower order in time).
//!
//! In 2D and 3D the particles do not move, and a point's value is a weighted sum
//! of p fixed at the start ([`lattice_weights`]): the tensor product of the cubic
//! Lagrange weights over the 4^D lattice particles around the point (the four
//! nearest fluid ones along each axis, inside the walls as in 1D), which
//! reproduces every polynomial of degree 3 in each coordinate; on a jittered
//! cloud, the weights that reproduce the same polynomials at the particles'
//! own positions.

use std::ops::Range;

use crate::scene::{Probe, Receiver};

/// A probe's result.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeValue {
    /// Position, m.
    pub x: f64,
    /// 2D and 3D: position along y, m.
    pub y: Option<f64>,
    /// 3D: position along z, m.
    pub z: Option<f64>,
    /// Time, s.
    pub t: f64,
    /// Interpolated sound pressure, Pa (`None`: the run stopped before it).
    pub p: Option<f64>,
    /// Exact sound pressure there, Pa.
    pub p_exact: f64,
}

/// What probes and receivers read of a state at a step ([`super::State::sampled`]).
pub(crate) enum Sampled<'a> {
    /// 1D: the fluid's positions and p along the line (moving particles are
    /// followed).
    Line { x: &'a [f64], p: &'a [f64] },
    /// 2D and 3D: p of every stored particle, read with weights fixed at the
    /// start (the particles do not move).
    Stored(&'a [f64]),
}

/// Where a probe or a receiver reads its value.
#[derive(Debug)]
enum Reads {
    /// Cubic Lagrange at `x` through these fluid particles at their positions
    /// of the step.
    Line { x: f64, particles: Range<usize> },
    /// These stored particles' p, weighted.
    Weights(Vec<(usize, f64)>),
}

impl Reads {
    fn value(&self, sampled: &Sampled) -> f64 {
        match (self, sampled) {
            (Reads::Line { x: at, particles }, Sampled::Line { x, p }) => {
                let w = lagrange(&x[particles.clone()], *at);
                p[particles.clone()].iter().zip(w).map(|(p, w)| p * w).sum()
            }
            (Reads::Weights(w), Sampled::Stored(p)) => w.iter().map(|&(i, w)| p[i] * w).sum(),
            _ => unreachable!("a recording reads the state it was planned on"),
        }
    }
}

/// Lagrange weights at `x` through the nodes `xs`.
fn lagrange(xs: &[f64], x: f64) -> [f64; 4] {
    let mut w = [0.0; 4];
    for (i, wi) in w.iter_mut().enumerate().take(xs.len()) {
        *wi = xs
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, &xj)| (x - xj) / (xs[i] - xj))
            .product();
    }
    w
}

/// The four (or fewer) consecutive indices of `0..len` around `at` (the index of
/// the node at or just below the point).
fn window(at: usize, len: usize) -> Range<usize> {
    let width = len.min(4);
    let start = at.saturating_sub(1).min(len - width);
    start..start + width
}

/// The weights of p at the point `at` on a lattice of `n` fluid particles by
/// axis from `lo`, spacing `dx` (walls on the boundary layers): `node` gives the
/// stored index and the position of fluid node `k` (by axis). Over the four
/// nearest fluid nodes along each axis (as 1D's, inside the walls), the tensor
/// product of the cubic Lagrange weights; with `disordered` (a jittered cloud),
/// the weights through the same nodes at their own positions that reproduce
/// every polynomial of degree 3 in each coordinate (the tensor product's
/// space), solved for once, falling back to the lattice's should the nodes
/// not fix them.
pub(crate) fn lattice_weights<const D: usize>(
    at: [f64; D],
    n: [usize; D],
    lo: [f64; D],
    dx: f64,
    node: impl Fn([usize; D]) -> (usize, [f64; D]),
    disordered: bool,
) -> Vec<(usize, f64)> {
    let windows: [Range<usize>; D] = std::array::from_fn(|a| {
        let below = ((at[a] - lo[a]) / dx).floor().max(0.0) as usize;
        window(below.min(n[a] - 1), n[a])
    });
    // The nodes, the first axis fastest.
    let widths: [usize; D] = std::array::from_fn(|a| windows[a].len());
    let count: usize = widths.iter().product();
    let digits = |j: usize| -> [usize; D] {
        let mut rest = j;
        std::array::from_fn(|a| {
            let d = rest % widths[a];
            rest /= widths[a];
            d
        })
    };
    let nodes: Vec<(usize, [f64; D])> = (0..count)
        .map(|j| {
            let d = digits(j);
            node(std::array::from_fn(|a| windows[a].start + d[a]))
        })
        .collect();
    let solved = disordered
        .then(|| {
            let pos: Vec<[f64; D]> = nodes.iter().map(|&(_, x)| x).collect();
            tensor_cubic_weights(&pos, widths, at, dx)
        })
        .flatten();
    let w = solved.unwrap_or_else(|| {
        // Along each axis, the lattice's positions of its nodes there.
        let along: [[f64; 4]; D] = std::array::from_fn(|a| {
            let xs: Vec<f64> = windows[a].clone().map(|k| lo[a] + k as f64 * dx).collect();
            lagrange(&xs, at[a])
        });
        (0..count)
            .map(|j| {
                let d = digits(j);
                (0..D).map(|a| along[a][d[a]]).product()
            })
            .collect()
    });
    nodes.iter().zip(w).map(|(&(i, _), w)| (i, w)).collect()
}

/// The weights `w` through the nodes `pos` (a perturbed tensor grid of
/// `widths` nodes by axis, the first axis fastest) with `sum_k w_k q(pos_k) =
/// q(at)` for every monomial q of degree below `widths[a]` in each coordinate
/// a, by Gaussian elimination with partial pivoting in coordinates about `at`
/// in units of `dx`. `None` if the system is singular to working precision.
fn tensor_cubic_weights<const D: usize>(
    pos: &[[f64; D]],
    widths: [usize; D],
    at: [f64; D],
    dx: f64,
) -> Option<Vec<f64>> {
    let m = pos.len();
    let exps: Vec<[usize; D]> = (0..m)
        .map(|j| {
            let mut rest = j;
            std::array::from_fn(|a| {
                let d = rest % widths[a];
                rest /= widths[a];
                d
            })
        })
        .collect();
    let u: Vec<[f64; D]> = pos
        .iter()
        .map(|x| std::array::from_fn(|a| (x[a] - at[a]) / dx))
        .collect();
    // Row r: monomial r at every node, then its value at `at` (the origin: 1
    // for the constant, else 0).
    let mut a: Vec<Vec<f64>> = exps
        .iter()
        .enumerate()
        .map(|(r, e)| {
            let mut row: Vec<f64> = u
                .iter()
                .map(|x| (0..D).map(|d| x[d].powi(e[d] as i32)).product())
                .collect();
            row.push(if r == 0 { 1.0 } else { 0.0 });
            row
        })
        .collect();
    for c in 0..m {
        let pivot = (c..m).max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))?;
        if a[pivot][c].abs() < 1e-10 {
            return None;
        }
        a.swap(c, pivot);
        let (done, rest) = a.split_at_mut(c + 1);
        let row = &done[c];
        for other in rest {
            let f = other[c] / row[c];
            if f != 0.0 {
                for (o, &v) in other[c..].iter_mut().zip(&row[c..]) {
                    *o -= f * v;
                }
            }
        }
    }
    let mut w = vec![0.0; m];
    for c in (0..m).rev() {
        let s: f64 = (c + 1..m).map(|k| a[c][k] * w[k]).sum();
        w[c] = (a[c][m] - s) / a[c][c];
    }
    w.iter().all(|w| w.is_finite()).then_some(w)
}

/// One probe being recorded.
#[derive(Debug)]
struct Recording {
    probe: Probe,
    /// Where it reads its values.
    reads: Reads,
    /// The steps it samples, and the values there.
    steps: Range<u64>,
    values: Vec<f64>,
}

/// Records every probe of a run.
#[derive(Debug)]
pub(crate) struct Probes {
    recordings: Vec<Recording>,
    /// Every step some probe samples, sorted, each once.
    due: Vec<u64>,
    next: usize,
    dt: f64,
}

impl Probes {
    /// Plans the samples of a 1D run: `x0` the fluid particles' positions at
    /// t = 0, `steps` the run's steps of `dt`.
    pub(crate) fn new(probes: &[Probe], x0: &[f64], steps: u64, dt: f64) -> Self {
        Self::plan(probes, steps, dt, |probe| {
            let below = x0.partition_point(|&x| x <= probe.x).saturating_sub(1);
            Reads::Line {
                x: probe.x,
                particles: window(below, x0.len()),
            }
        })
    }

    /// Plans the samples of a run on fixed particles (2D, 3D): `weights` the
    /// stored particles and weights of p at a point `[x, y, z]`.
    pub(crate) fn fixed(
        probes: &[Probe],
        steps: u64,
        dt: f64,
        weights: impl Fn([f64; 3]) -> Vec<(usize, f64)>,
    ) -> Self {
        Self::plan(probes, steps, dt, |probe| {
            Reads::Weights(weights(probe.point()))
        })
    }

    fn plan(probes: &[Probe], steps: u64, dt: f64, reads: impl Fn(&Probe) -> Reads) -> Self {
        let recordings: Vec<Recording> = probes
            .iter()
            .map(|probe| {
                let n = ((probe.t / dt).floor() as u64).min(steps);
                let levels = window(n as usize, steps as usize + 1);
                Recording {
                    probe: *probe,
                    reads: reads(probe),
                    steps: levels.start as u64..levels.end as u64,
                    values: Vec::with_capacity(4),
                }
            })
            .collect();
        let mut due: Vec<u64> = recordings.iter().flat_map(|r| r.steps.clone()).collect();
        due.sort_unstable();
        due.dedup();
        Self {
            recordings,
            due,
            next: 0,
            dt,
        }
    }

    /// Whether a probe samples step `done`.
    pub(crate) fn due(&self, done: u64) -> bool {
        self.due.get(self.next) == Some(&done)
    }

    /// Samples step `done` from the state's `sampled`.
    pub(crate) fn record(&mut self, done: u64, sampled: &Sampled) {
        if !self.due(done) {
            return;
        }
        self.next += 1;
        for r in &mut self.recordings {
            if r.steps.contains(&done) {
                r.values.push(r.reads.value(sampled));
            }
        }
    }

    /// The values, with the exact pressure from `exact` (at `[x, y, z]`, t).
    pub(crate) fn finish(self, exact: impl Fn([f64; 3], f64) -> f64) -> Vec<ProbeValue> {
        let dt = self.dt;
        self.recordings
            .into_iter()
            .map(|r| {
                let complete = r.values.len() == (r.steps.end - r.steps.start) as usize;
                let ts: Vec<f64> = r.steps.clone().map(|n| n as f64 * dt).collect();
                let p = complete.then(|| {
                    let w = lagrange(&ts, r.probe.t);
                    r.values.iter().zip(w).map(|(v, w)| v * w).sum()
                });
                ProbeValue {
                    x: r.probe.x,
                    y: r.probe.y,
                    z: r.probe.z,
                    t: r.probe.t,
                    p,
                    p_exact: exact(r.probe.point(), r.probe.t),
                }
            })
            .collect()
    }
}

/// A receiver's time series.
#[derive(Debug, Clone, PartialEq)]
pub struct ReceiverSeries {
    /// Position, m.
    pub x: f64,
    /// 2D and 3D: position along y, m.
    pub y: Option<f64>,
    /// 3D: position along z, m.
    pub z: Option<f64>,
    /// Steps between samples.
    pub every: u64,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Sound pressure there, Pa (cubic Lagrange through the four nearest fluid
    /// particles, at their positions of the step; in 2D and 3D its tensor
    /// product over the 4^D nearest).
    pub p: Vec<f64>,
    /// Exact sound pressure, Pa.
    pub p_exact: Vec<f64>,
}

impl ReceiverSeries {
    fn point(&self) -> [f64; 3] {
        [self.x, self.y.unwrap_or(0.0), self.z.unwrap_or(0.0)]
    }
}

/// Records every receiver of a run.
#[derive(Debug)]
pub(crate) struct Receivers {
    series: Vec<ReceiverSeries>,
    /// Where each reads its values.
    reads: Vec<Reads>,
    dt: f64,
}

impl Receivers {
    /// The receivers of a 1D run: `x0` the fluid particles' positions at t = 0.
    pub(crate) fn new(receivers: &[Receiver], x0: &[f64], dt: f64) -> Self {
        Self::plan(receivers, dt, |r| Reads::Line {
            x: r.x,
            particles: window(
                x0.partition_point(|&x| x <= r.x).saturating_sub(1),
                x0.len(),
            ),
        })
    }

    /// The receivers of a run on fixed particles (2D, 3D): `weights` as
    /// [`Probes::fixed`]'s.
    pub(crate) fn fixed(
        receivers: &[Receiver],
        dt: f64,
        weights: impl Fn([f64; 3]) -> Vec<(usize, f64)>,
    ) -> Self {
        Self::plan(receivers, dt, |r| Reads::Weights(weights(r.point())))
    }

    fn plan(receivers: &[Receiver], dt: f64, reads: impl Fn(&Receiver) -> Reads) -> Self {
        let series = receivers
            .iter()
            .map(|r| ReceiverSeries {
                x: r.x,
                y: r.y,
                z: r.z,
                every: r.every,
                t: Vec::new(),
                p: Vec::new(),
                p_exact: Vec::new(),
            })
            .collect();
        Self {
            series,
            reads: receivers.iter().map(reads).collect(),
            dt,
        }
    }

    /// Whether a receiver samples step `done`.
    pub(crate) fn due(&self, done: u64) -> bool {
        self.series.iter().any(|s| done.is_multiple_of(s.every))
    }

    /// Samples step `done` from the state's `sampled`.
    pub(crate) fn record(&mut self, done: u64, sampled: &Sampled) {
        let t = done as f64 * self.dt;
        for (s, reads) in self.series.iter_mut().zip(&self.reads) {
            if done.is_multiple_of(s.every) {
                s.t.push(t);
                s.p.push(reads.value(sampled));
            }
        }
    }

    /// The series, with the exact pressure from `exact` (at `[x, y, z]`, t).
    pub(crate) fn finish(self, exact: impl Fn([f64; 3], f64) -> f64) -> Vec<ReceiverSeries> {
        self.series
            .into_iter()
            .map(|mut s| {
                let at = s.point();
                s.p_exact = s.t.iter().map(|&t| exact(at, t)).collect();
                s
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records `f` on a lattice of spacing `dx` at steps of `dt` and returns the
    /// probe's interpolated value.
    fn probe_of(f: impl Fn(f64, f64) -> f64, dx: f64, dt: f64, probe: Probe) -> f64 {
        let x: Vec<f64> = (0..=(10.0 / dx).round() as usize)
            .map(|i| i as f64 * dx)
            .collect();
        let steps = (1.0 / dt).round() as u64;
        let mut probes = Probes::new(&[probe], &x, steps, dt);
        for n in 0..=steps {
            let p: Vec<f64> = x.iter().map(|&x| f(x, n as f64 * dt)).collect();
            probes.record(n, &Sampled::Line { x: &x, p: &p });
        }
        probes.finish(|q, t| f(q[0], t))[0].p.unwrap()
    }

    #[test]
    fn cubics_are_reproduced_exactly_in_space_and_time() {
        let f = |x: f64, t: f64| 1.0 + x - 0.3 * x * x + 0.02 * x.powi(3) + t - 2.0 * t.powi(3);
        for probe in [
            Probe {
                x: 3.37,
                y: None,
                z: None,
                t: 0.421,
            },
            Probe {
                x: 0.01,
                y: None,
                z: None,
                t: 0.0,
            },
            Probe {
                x: 9.99,
                y: None,
                z: None,
                t: 1.0,
            },
            Probe {
                x: 10.0,
                y: None,
                z: None,
                t: 0.999,
            },
        ] {
            let got = probe_of(f, 0.1, 0.01, probe);
            assert!(
                (got - f(probe.x, probe.t)).abs() < 1e-12,
                "{probe:?}: {got}"
            );
        }
    }

    #[test]
    fn the_error_falls_at_fourth_order() {
        let f = |x: f64, t: f64| (1.3 * x - 7.0 * t).sin();
        let probe = Probe {
            x: 4.321,
            y: None,
            z: None,
            t: 0.5432,
        };
        let err = |dx: f64, dt: f64| (probe_of(f, dx, dt, probe) - f(probe.x, probe.t)).abs();
        // Space: dt tiny enough not to count; time: dx likewise.
        let space = (err(0.2, 1e-3) / err(0.1, 1e-3)).log2();
        let time = (err(1e-3, 0.04) / err(1e-3, 0.02)).log2();
        assert!(space > 3.7, "space order {space}");
        assert!(time > 3.7, "time order {time}");
    }

    #[test]
    fn a_run_that_stops_early_leaves_later_probes_empty() {
        let x: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let mut probes = Probes::new(
            &[Probe {
                x: 1.0,
                y: None,
                z: None,
                t: 0.5,
            }],
            &x,
            100,
            0.01,
        );
        for n in 0..=20 {
            probes.record(
                n,
                &Sampled::Line {
                    x: &x,
                    p: &[1.0; 50],
                },
            );
        }
        let out = probes.finish(|_, _| 0.0);
        assert_eq!(out[0].p, None);
    }

    /// A lattice of `n` nodes by axis from `lo` at spacing `dx`, stored with a
    /// pad of 3 (as a run's virtual layers), first axis fastest, and the nodes'
    /// positions (moved by `jitter`, a fraction of dx, but on the boundary).
    struct Lat<const D: usize> {
        n: [usize; D],
        lo: [f64; D],
        dx: f64,
        pos: Vec<[f64; D]>,
    }

    impl<const D: usize> Lat<D> {
        const PAD: usize = 3;
        fn new(n: [usize; D], lo: [f64; D], dx: f64, jitter: f64) -> Self {
            let width = |a: usize| n[a] + 2 * Self::PAD;
            let total: usize = (0..D).map(width).product();
            let pos = (0..total)
                .map(|i| {
                    let mut rest = i;
                    let k: [usize; D] = std::array::from_fn(|a| {
                        let k = rest % width(a);
                        rest /= width(a);
                        k
                    });
                    let inside = (0..D).all(|a| k[a] > Self::PAD && k[a] + 1 < n[a] + Self::PAD);
                    std::array::from_fn(|a| {
                        let wobble = if inside {
                            jitter * dx * ((i * 7 + a * 3) as f64 * 1.37).sin()
                        } else {
                            0.0
                        };
                        lo[a] + (k[a] as f64 - Self::PAD as f64) * dx + wobble
                    })
                })
                .collect();
            Self { n, lo, dx, pos }
        }

        fn index(&self, k: [usize; D]) -> usize {
            let mut i = 0;
            let mut stride = 1;
            for (k, n) in k.iter().zip(self.n) {
                i += (k + Self::PAD) * stride;
                stride *= n + 2 * Self::PAD;
            }
            i
        }

        fn weights(&self, at: [f64; D], disordered: bool) -> Vec<(usize, f64)> {
            lattice_weights(
                at,
                self.n,
                self.lo,
                self.dx,
                |k| {
                    let i = self.index(k);
                    (i, self.pos[i])
                },
                disordered,
            )
        }

        /// `f` at every stored node, then its interpolated value at `at`.
        fn interpolate(&self, f: impl Fn([f64; D]) -> f64, at: [f64; D], disordered: bool) -> f64 {
            let p: Vec<f64> = self.pos.iter().map(|&x| f(x)).collect();
            self.weights(at, disordered)
                .iter()
                .map(|&(i, w)| p[i] * w)
                .sum()
        }
    }

    /// Degree 3 in each coordinate, x^3 y^3 z^3 among its terms.
    fn tricubic(x: [f64; 3]) -> f64 {
        let q = |u: f64, a: f64| 1.0 + a * u - 0.3 * u * u + 0.05 * u.powi(3);
        q(x[0], 0.7) * q(x[1], -0.4) * q(x[2], 0.2) + x[0] * x[1] - 0.1 * x[2]
    }

    #[test]
    fn the_lattice_weights_reproduce_tensor_cubics_in_2d_and_3d() {
        let plane = Lat::<2>::new([11, 8], [-1.0, 0.5], 0.25, 0.0);
        let f2 = |x: [f64; 2]| tricubic([x[0], x[1], 0.3]);
        // Inside, at a node, beside and on the walls, at a corner.
        for at in [
            [0.137, 1.01],
            [0.0, 1.0],
            [-0.99, 0.51],
            [-1.0, 0.5],
            [1.5, 2.25],
            [1.43, 2.2],
        ] {
            let got = plane.interpolate(f2, at, false);
            assert!(
                (got - f2(at)).abs() < 1e-12,
                "2D {at:?}: {got} vs {}",
                f2(at)
            );
        }
        let space = Lat::<3>::new([7, 6, 8], [0.0, -0.5, 1.0], 0.5, 0.0);
        for at in [
            [1.23, 0.61, 2.77],
            [0.0, -0.5, 1.0],
            [3.0, 2.0, 4.5],
            [2.9, -0.4, 4.4],
        ] {
            let got = space.interpolate(tricubic, at, false);
            assert!(
                (got - tricubic(at)).abs() < 1e-11,
                "3D {at:?}: {got} vs {}",
                tricubic(at)
            );
        }
        // At a node its own value alone.
        let w = plane.weights([0.25, 1.25], false);
        let one: Vec<_> = w.iter().filter(|(_, w)| *w != 0.0).collect();
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].1, 1.0);
        assert_eq!(one[0].0, plane.index([5, 3]));
    }

    #[test]
    fn on_a_jittered_cloud_the_weights_reproduce_tensor_cubics_at_its_positions() {
        let cloud = Lat::<2>::new([12, 10], [0.0, 0.0], 0.1, 0.3);
        let f = |x: [f64; 2]| tricubic([x[0], x[1], -0.2]);
        for at in [[0.537, 0.412], [0.01, 0.88], [1.07, 0.88], [0.65, 0.05]] {
            let got = cloud.interpolate(f, at, true);
            assert!((got - f(at)).abs() < 1e-10, "{at:?}: {got} vs {}", f(at));
            // The lattice's weights on the same cloud are off by the jitter.
            let nominal = cloud.interpolate(f, at, false);
            assert!((nominal - f(at)).abs() > 1e-6, "{at:?}: {nominal}");
        }
    }

    #[test]
    fn in_2d_and_3d_probes_reproduce_cubics_in_space_and_time() {
        let lat = Lat::<3>::new([6, 7, 6], [0.0, 0.0, 0.0], 0.2, 0.0);
        let f = |x: [f64; 3], t: f64| tricubic(x) * (1.0 - t + 0.5 * t * t) + t.powi(3);
        let (dt, steps) = (0.01, 100);
        let probe = |x, y, z, t| Probe {
            x,
            y: Some(y),
            z: Some(z),
            t,
        };
        let asked = [
            probe(0.43, 0.71, 0.19, 0.4237),
            probe(0.0, 1.2, 1.0, 0.0),
            probe(0.99, 0.01, 0.5, 1.0),
        ];
        let weights = |q: [f64; 3]| lat.weights(q, false);
        let mut probes = Probes::fixed(&asked, steps, dt, weights);
        let mut receivers = Receivers::fixed(
            &[Receiver {
                x: 0.43,
                y: Some(0.71),
                z: Some(0.19),
                every: 10,
            }],
            dt,
            weights,
        );
        for n in 0..=steps {
            let t = n as f64 * dt;
            let p: Vec<f64> = lat.pos.iter().map(|&x| f(x, t)).collect();
            probes.record(n, &Sampled::Stored(&p));
            if receivers.due(n) {
                receivers.record(n, &Sampled::Stored(&p));
            }
        }
        for (v, asked) in probes.finish(f).iter().zip(&asked) {
            let want = f(asked.point(), asked.t);
            assert_eq!((v.y, v.z), (asked.y, asked.z));
            assert!((v.p.unwrap() - want).abs() < 1e-11, "{v:?} vs {want}");
            // (powi folded at compile time may round otherwise than at run time.)
            assert!((v.p_exact - want).abs() < 1e-14, "{v:?} vs {want}");
        }
        let series = &receivers.finish(f)[0];
        assert_eq!(series.t.len(), 11);
        for ((&t, &p), &e) in series.t.iter().zip(&series.p).zip(&series.p_exact) {
            assert!((p - e).abs() < 1e-11, "t {t}: {p} vs {e}");
            assert!((e - f([0.43, 0.71, 0.19], t)).abs() < 1e-14, "t {t}: {e}");
        }
    }
}
