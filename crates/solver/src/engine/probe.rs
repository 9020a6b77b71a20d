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

use std::ops::Range;

use crate::scene::{Probe, Receiver};

/// A probe's result.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeValue {
    /// Position, m.
    pub x: f64,
    /// Time, s.
    pub t: f64,
    /// Interpolated sound pressure, Pa (`None`: the run stopped before it).
    pub p: Option<f64>,
    /// Exact sound pressure there, Pa.
    pub p_exact: f64,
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

/// One probe being recorded.
#[derive(Debug)]
struct Recording {
    probe: Probe,
    /// The fluid particles it interpolates from (indices into the fluid).
    particles: Range<usize>,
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
    /// Plans the samples: `x0` the fluid particles' positions at t = 0, `steps`
    /// the run's steps of `dt`.
    pub(crate) fn new(probes: &[Probe], x0: &[f64], steps: u64, dt: f64) -> Self {
        let recordings: Vec<Recording> = probes
            .iter()
            .map(|probe| {
                let below = x0.partition_point(|&x| x <= probe.x).saturating_sub(1);
                let n = ((probe.t / dt).floor() as u64).min(steps);
                let levels = window(n as usize, steps as usize + 1);
                Recording {
                    probe: *probe,
                    particles: window(below, x0.len()),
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

    /// Samples step `done`, with `x` and `p` the fluid's positions and pressure.
    pub(crate) fn record(&mut self, done: u64, x: &[f64], p: &[f64]) {
        if !self.due(done) {
            return;
        }
        self.next += 1;
        for r in &mut self.recordings {
            if r.steps.contains(&done) {
                let xs = &x[r.particles.clone()];
                let w = lagrange(xs, r.probe.x);
                let value = p[r.particles.clone()]
                    .iter()
                    .zip(w)
                    .map(|(p, w)| p * w)
                    .sum();
                r.values.push(value);
            }
        }
    }

    /// The values, with the exact pressure from `exact`.
    pub(crate) fn finish(self, exact: impl Fn(f64, f64) -> f64) -> Vec<ProbeValue> {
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
                    t: r.probe.t,
                    p,
                    p_exact: exact(r.probe.x, r.probe.t),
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
    /// Steps between samples.
    pub every: u64,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Sound pressure there, Pa (cubic Lagrange through the four nearest fluid
    /// particles, at their positions of the step).
    pub p: Vec<f64>,
    /// Exact sound pressure, Pa.
    pub p_exact: Vec<f64>,
}

/// Records every receiver of a run.
#[derive(Debug)]
pub(crate) struct Receivers {
    series: Vec<ReceiverSeries>,
    /// The fluid particles each interpolates from.
    particles: Vec<Range<usize>>,
    dt: f64,
}

impl Receivers {
    /// `x0` the fluid particles' positions at t = 0.
    pub(crate) fn new(receivers: &[Receiver], x0: &[f64], dt: f64) -> Self {
        let particles = receivers
            .iter()
            .map(|r| {
                window(
                    x0.partition_point(|&x| x <= r.x).saturating_sub(1),
                    x0.len(),
                )
            })
            .collect();
        let series = receivers
            .iter()
            .map(|r| ReceiverSeries {
                x: r.x,
                every: r.every,
                t: Vec::new(),
                p: Vec::new(),
                p_exact: Vec::new(),
            })
            .collect();
        Self {
            series,
            particles,
            dt,
        }
    }

    /// Whether a receiver samples step `done`.
    pub(crate) fn due(&self, done: u64) -> bool {
        self.series.iter().any(|s| done.is_multiple_of(s.every))
    }

    /// Samples step `done`, with `x` and `p` the fluid's positions and pressure.
    pub(crate) fn record(&mut self, done: u64, x: &[f64], p: &[f64]) {
        let t = done as f64 * self.dt;
        for (s, particles) in self.series.iter_mut().zip(&self.particles) {
            if done.is_multiple_of(s.every) {
                let w = lagrange(&x[particles.clone()], s.x);
                let value = p[particles.clone()].iter().zip(w).map(|(p, w)| p * w).sum();
                s.t.push(t);
                s.p.push(value);
            }
        }
    }

    /// The series, with the exact pressure from `exact`.
    pub(crate) fn finish(self, exact: impl Fn(f64, f64) -> f64) -> Vec<ReceiverSeries> {
        self.series
            .into_iter()
            .map(|mut s| {
                s.p_exact = s.t.iter().map(|&t| exact(s.x, t)).collect();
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
            probes.record(n, &x, &p);
        }
        probes.finish(&f)[0].p.unwrap()
    }

    #[test]
    fn cubics_are_reproduced_exactly_in_space_and_time() {
        let f = |x: f64, t: f64| 1.0 + x - 0.3 * x * x + 0.02 * x.powi(3) + t - 2.0 * t.powi(3);
        for probe in [
            Probe { x: 3.37, t: 0.421 },
            Probe { x: 0.01, t: 0.0 },
            Probe { x: 9.99, t: 1.0 },
            Probe { x: 10.0, t: 0.999 },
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
        let mut probes = Probes::new(&[Probe { x: 1.0, t: 0.5 }], &x, 100, 0.01);
        for n in 0..=20 {
            probes.record(n, &x, &vec![1.0; 50]);
        }
        let out = probes.finish(|_, _| 0.0);
        assert_eq!(out[0].p, None);
    }
}
