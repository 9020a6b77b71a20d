//! The blow-up watch: whether a run has diverged, judged from the state alone
//! (no exact solution needed), every [`CHECK_EVERY`] steps.

use crate::exact::FreeWave;

use super::{State, Status, Watched};

/// How often (in steps) the run checks for blow-up.
pub(crate) const CHECK_EVERY: u64 = 32;

/// Watches a run for blow-up, by three signs (any one is a divergence):
///
/// - a value that is not finite, or |p| beyond [`BLOWUP_FACTOR`] times the pulse
///   amplitude (a blow-up already under way);
/// - acoustic energy beyond [`ENERGY_FACTOR`] times the most the scene holds (the
///   larger of the initial energy and the free pulse's: nothing in these scenes
///   adds energy), which needs no exact solution;
/// - sustained growth of the grid-scale content: the roughness
///   `R = sum_i (p_{i+1} - 2 p_i + p_{i-1})^2` over the largest `sum_i p_i^2` seen
///   so far, sampled [`GROWTH_SAMPLES`] times per window of an eighth of the
///   run, rising at every sample of the last [`GROWTH_WINDOWS`] windows, by more
///   than [`GROWTH_FACTOR`] in each, at a steady rate (the fastest window at most
///   [`GROWTH_STEADY`] times the slowest, in log). A stable linear scheme keeps
///   each mode's amplitude, so the ratio stays near its start (`(k dx)^4` for a
///   resolved wave) whatever the pulse does; the modes that go unstable in
///   particle methods (a wavelength of 2-3 dx, measured) raise it exponentially,
///   at one rate, long before they reach the amplitude bound. Grid-scale content
///   made by a pulse (a literal wall reading: 20,000-fold in 0.2 s as the pulse
///   arrives, then flat; disordered particles: 30-fold over a run, ever slower)
///   rises at a changing rate, and a ratio growing as a power of time up to t^2
///   cannot keep one. Normalising by the largest energy seen keeps a pulse that
///   leaves the domain from looking like growth.
pub(crate) struct Watch {
    bound: f64,
    energy_bound: f64,
    last: f64,
    last_step: u64,
    /// Steps between roughness samples (a multiple of [`CHECK_EVERY`]).
    every: u64,
    /// The last `GROWTH_WINDOWS * GROWTH_SAMPLES + 1` roughness ratios, oldest first.
    rough: std::collections::VecDeque<f64>,
    /// Largest `sum p^2` over the fluid seen so far.
    peak_square: f64,
}

/// Pressure beyond this many times the initial amplitude means blow-up: walls can
/// at most double a pulse, nothing physical in these scenes gets near it.
const BLOWUP_FACTOR: f64 = 100.0;
/// Energy beyond this many times the most the scene holds means blow-up (twice
/// the amplitude everywhere).
const ENERGY_FACTOR: f64 = 4.0;
/// Roughness samples the watch keeps.
const SAMPLES_KEPT: usize = GROWTH_WINDOWS * GROWTH_SAMPLES + 1;
/// Roughness samples per window.
const GROWTH_SAMPLES: usize = 8;
/// Consecutive windows of growth that make a divergence.
const GROWTH_WINDOWS: usize = 3;
/// Growth of the roughness ratio in each window (1.4x in amplitude).
const GROWTH_FACTOR: f64 = 2.0;
/// Fastest over slowest window's log-growth that still counts as one rate. With
/// the factor of 2, a ratio growing as t^2 from its start cannot pass (at best
/// 1.34, measured over its possible starts), an exponential always does.
const GROWTH_STEADY: f64 = 1.3;

impl Watch {
    pub(crate) fn new(steps: u64, amplitude: f64, energy_ref: f64) -> Self {
        // The growth window is an eighth of the run, between 256 and 16384 steps:
        // a mode that does not double its ratio in an eighth of the run cannot
        // grow more than about 2.8-fold in amplitude in the three windows left.
        let window = (steps / 8).clamp(256, 16_384);
        let every = (window / GROWTH_SAMPLES as u64 / CHECK_EVERY).max(1) * CHECK_EVERY;
        Self {
            bound: BLOWUP_FACTOR * amplitude,
            energy_bound: ENERGY_FACTOR * energy_ref,
            last: amplitude,
            last_step: 0,
            every,
            rough: std::collections::VecDeque::with_capacity(SAMPLES_KEPT),
            peak_square: 0.0,
        }
    }

    fn growth(&self, m: f64, step: u64) -> f64 {
        (m / self.last.max(f64::MIN_POSITIVE)).powf(1.0 / (step - self.last_step).max(1) as f64)
    }

    /// Whether the check after `step` samples the roughness (from the state, or
    /// from a stepper that holds rows elsewhere: [`super::Stepper::watched`]).
    pub(crate) fn samples_roughness(&self, step: u64) -> bool {
        step.is_multiple_of(self.every)
    }

    /// `held`: the largest |p| and the energy from the stepper, when it holds rows
    /// the state's copy of which is stale ([`super::Stepper::watched`]).
    pub(crate) fn check<S: State + ?Sized>(
        &mut self,
        sys: &S,
        held: Option<Watched>,
        step: u64,
    ) -> Option<Status> {
        let Watched {
            max_abs_p,
            energy,
            roughness,
        } = held.unwrap_or_else(|| Watched {
            max_abs_p: sys.max_abs_p(),
            energy: sys.watch_energy(),
            roughness: None,
        });
        let t = step as f64 * sys.dt();
        let diverged = |growth_per_step: f64, reason: String| {
            Some(Status::Diverged {
                step,
                t,
                growth_per_step,
                reason,
            })
        };
        let Some(m) = max_abs_p else {
            return diverged(f64::INFINITY, "non-finite pressure".to_string());
        };
        if m > self.bound {
            return diverged(
                self.growth(m, step),
                format!(
                    "|p| reached {m:.3e} Pa, over the bound {:.3e} Pa",
                    self.bound
                ),
            );
        }
        let e = energy;
        if !(e <= self.energy_bound) {
            return diverged(
                self.growth(m, step),
                format!(
                    "acoustic energy reached {e:.3e} J/m^2, over {ENERGY_FACTOR} times the \
                     most the scene holds ({:.3e} J/m^2)",
                    self.energy_bound / ENERGY_FACTOR
                ),
            );
        }
        if self.samples_roughness(step) {
            let (square, rough) = roughness.unwrap_or_else(|| sys.roughness());
            if let Some(st) = self.sample_roughness(square, rough, step, t) {
                return Some(st);
            }
        }
        self.last = m;
        self.last_step = step;
        None
    }

    fn sample_roughness(&mut self, square: f64, rough: f64, step: u64, t: f64) -> Option<Status> {
        self.peak_square = self.peak_square.max(square);
        if !(self.peak_square > 0.0) {
            return None;
        }
        if self.rough.len() == SAMPLES_KEPT {
            self.rough.pop_front();
        }
        self.rough.push_back(rough / self.peak_square);
        if self.rough.len() < SAMPLES_KEPT {
            return None;
        }
        let r = &self.rough;
        if !(r[0] > 0.0 && r.iter().zip(r.iter().skip(1)).all(|(a, b)| b > a)) {
            return None;
        }
        let logs: Vec<f64> = (0..GROWTH_WINDOWS)
            .map(|w| (r[(w + 1) * GROWTH_SAMPLES] / r[w * GROWTH_SAMPLES]).ln())
            .collect();
        let (slow, fast) = logs.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &l| {
            (lo.min(l), hi.max(l))
        });
        if !(slow > GROWTH_FACTOR.ln() && fast <= GROWTH_STEADY * slow) {
            return None;
        }
        let window = self.every * GROWTH_SAMPLES as u64;
        let (first, last) = (
            r[(GROWTH_WINDOWS - 1) * GROWTH_SAMPLES],
            r[SAMPLES_KEPT - 1],
        );
        Some(Status::Diverged {
            step,
            t,
            // The ratio is quadratic in the growing mode's amplitude.
            growth_per_step: (last / first).powf(0.5 / window as f64),
            reason: format!(
                "grid-scale content (roughness over energy) grew {:.1}-fold over the last \
                 {window} steps, at one rate for {GROWTH_WINDOWS} such windows: an \
                 unstable mode, now {:.2e} of the field",
                last / first,
                last.sqrt()
            ),
        })
    }
}

/// Energy of the whole free pulse, J/m^2: a travelling wave carries equal
/// potential and kinetic parts, `int p^2 / (rho0 c0^2) dx`.
/// The sum runs at the particle spacing, or at most [`ENERGY_SAMPLES`] points over
/// the envelope: a pulse that smooth is resolved many times over by them, and a
/// wide pulse (small k) costs no more than a narrow one. It only scales the
/// watch's energy bound (four times it), but a short run paid more for it than
/// for its steps at 65,536 points (`tests::the_free_pulse_energy_is_resolved`).
pub(crate) fn free_pulse_energy(wave: &FreeWave, dx: f64, rho0: f64) -> f64 {
    let reach = wave.reach();
    let n = ((2.0 * reach / dx).ceil() as usize).clamp(1, ENERGY_SAMPLES);
    let step = 2.0 * reach / n as f64;
    let scale = step / (rho0 * wave.c0 * wave.c0);
    (0..=n)
        .map(|i| wave.p(wave.x0 - reach + i as f64 * step, 0.0).powi(2))
        .sum::<f64>()
        * scale
}

/// Most points the free pulse's energy is summed over (see [`free_pulse_energy`]).
const ENERGY_SAMPLES: usize = 1 << 10;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::exact::Exact;
    use crate::scene::{case, resolve, Limits};

    /// The sum at [`ENERGY_SAMPLES`] points is the integral to 1e-9, against
    /// Simpson's rule on 2^20 intervals over twice the reach, for every 1D case's
    /// pulse and at spacings from 0.01 m to 0.2 m (the cap binds below about
    /// 0.5 m for the modulated pulse, 0.07 m for the packet).
    #[test]
    fn the_free_pulse_energy_is_resolved() {
        let mut checked = 0;
        for name in ["pulse", "soft", "packet", "interface", "bounce"] {
            let scene = resolve(case(name).unwrap().to_value(), &[], &Limits::default()).unwrap();
            let exact = Exact::of(scene.scene());
            for wave in exact.waves() {
                let (reach, rho0, c0) = (2.0 * wave.reach(), wave.rho0, wave.c0);
                let n = 1 << 20;
                let h = 2.0 * reach / n as f64;
                let f = |i: usize| wave.p(wave.x0 - reach + i as f64 * h, 0.0).powi(2);
                let simpson = (0..=n)
                    .map(|i| {
                        f(i) * if i == 0 || i == n {
                            1.0
                        } else if i % 2 == 1 {
                            4.0
                        } else {
                            2.0
                        }
                    })
                    .sum::<f64>()
                    * h
                    / 3.0
                    / (rho0 * c0 * c0);
                for dx in [0.01, 0.04, 0.094, 0.2] {
                    let e = free_pulse_energy(wave, dx, rho0);
                    assert!(
                        (e - simpson).abs() <= 1e-9 * simpson,
                        "{name} dx {dx}: {e} against {simpson}"
                    );
                    checked += 1;
                }
            }
        }
        assert!(checked >= 20, "{checked} cases");
    }
}
