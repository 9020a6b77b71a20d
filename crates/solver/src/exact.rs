//! Exact solutions: the free wave of the scene's shape (eq. 39, a Gaussian, a
//! sine packet, a Ricker wavelet; travelling, or standing as two halves) and,
//! with walls, its images.
//!
//! A soft wall reflects with inverted sign, a rigid one with the same sign, an
//! absorbing or open end not at all. With walls at both ends the images form the
//! infinite reflection group of the interval; [`Exact`] enumerates the words of that
//! group whose image pulses can reach the domain by the requested time. Images
//! are of the whole free wave, so they hold for every shape and direction.
//!
//! In a layered medium (`medium.layers`) the solution is a sum of [`Rays`]: in
//! each layer, d'Alembert waves `a f(m (x - d c t) + q)`; every wave that reaches
//! an interface by t_end spawns a reflected (R = (Z2 - Z1)/(Z2 + Z1)) and a
//! transmitted (T = 1 + R, argument stretched by c2/c1) one, every wave that
//! reaches a wall its reflection, so p and v are continuous at every interface
//! and multiple reflections between interfaces are all there, exactly.

use crate::scene::error::SceneError;
use crate::scene::schema::{BoundaryKind, Direction, Scene, Signal, SignalKind, WaveKind};

/// Below this, exp(-ln2/200 s^2) is under 1e-40: nothing a double can tell from 0
/// next to a 10 Pa pulse. In units of k xi.
pub(crate) const ENVELOPE_REACH: f64 = 260.0;

/// The other shapes' reach: where their Gaussian envelope `exp(-e)` has fallen to
/// `e = 50` (2e-22 of the peak, below the rounding of any field it is summed into).
const ENVELOPE_EXPONENT: f64 = 50.0;

/// How small, relative to its peak, the part of a pulse an interface may cut is:
/// 1e-12, far below any error a run reports (the layered exact solution leaves that
/// part on the side it started, so it is off by as much), yet a bound a user can
/// defend, unlike [`ENVELOPE_EXPONENT`]'s 2e-22, below double precision.
pub(crate) const CUT_FRACTION: f64 = 1e-12;

/// Where `exp(-e)` is exactly 0 in f64 (from e = 745.2 it rounds below the least
/// subnormal), with room for the rounding of e.
pub(crate) const ZERO_EXPONENT: f64 = 760.0;

/// Most wall images an exact solution may sum: each exact value costs this many
/// pulse evaluations, so a pulse much wider than the domain between two walls
/// (a tiny `wave.omega`) is refused rather than left to run for hours.
pub(crate) const MAX_IMAGES: usize = 1000;

/// A pulse shape `f(xi)`, xi the distance from its centre along the direction
/// of travel at t = 0 (the free wave is `f(x - x0 -/+ c0 t)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Eq. 39 with wavenumber `k`, times `scale`.
    GaussianModulated {
        /// Wavenumber omega / c0, 1/m.
        k: f64,
        /// Dimensionless factor.
        scale: f64,
    },
    /// `amplitude exp(-alpha xi^2)`, alpha = ln2 / b^2.
    Gaussian {
        /// Peak, Pa.
        amplitude: f64,
        /// ln2 / half_width^2, 1/m^2.
        alpha: f64,
    },
    /// `amplitude sin(kw xi) exp(-beta xi^2)`.
    Packet {
        /// Envelope peak, Pa.
        amplitude: f64,
        /// Carrier wavenumber 2 pi / wavelength, 1/m.
        kw: f64,
        /// 4 ln2 / (cycles wavelength)^2, 1/m^2.
        beta: f64,
    },
    /// `amplitude (1 - 2 q xi^2) exp(-q xi^2)`, q = k_p^2 / 4.
    Ricker {
        /// Peak, Pa.
        amplitude: f64,
        /// k_p^2 / 4, 1/m^2.
        q: f64,
    },
    /// A source's launched wave: its signal at the time `slow * xi` (the wave
    /// `s(t - |x - wall| / c)` as `f(x - wall -/+ c t)`, slow = -/+ 1/c).
    Signal {
        /// The signal.
        signal: Source,
        /// -d / c, s/m.
        slow: f64,
    },
}

/// A source signal as a function of time, its parameters resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Source {
    /// `a sin(w t) (1 - exp(-(t / tau)^4))`.
    Harmonic {
        /// Pa.
        a: f64,
        /// Angular frequency, rad/s.
        w: f64,
        /// Ramp time, s.
        tau: f64,
    },
    /// `a (1 - 2 u) exp(-u)`, u = (pi f (t - delay))^2.
    Ricker {
        /// Pa.
        a: f64,
        /// pi f, 1/s.
        pf: f64,
        /// s.
        delay: f64,
    },
    /// `a exp(-alpha (t - delay)^2)`.
    Gaussian {
        /// Pa.
        a: f64,
        /// ln2 / w^2, 1/s^2.
        alpha: f64,
        /// s.
        delay: f64,
    },
}

impl Source {
    /// The resolved signal of a scene's `signal` table.
    pub fn of(signal: &Signal) -> Self {
        let a = signal.amplitude();
        match signal.kind {
            SignalKind::Harmonic => Source::Harmonic {
                a,
                w: 2.0 * std::f64::consts::PI * signal.frequency(),
                tau: signal.ramp() / signal.frequency(),
            },
            SignalKind::Ricker => Source::Ricker {
                a,
                pf: std::f64::consts::PI * signal.frequency(),
                delay: signal.delay(),
            },
            SignalKind::Gaussian => Source::Gaussian {
                a,
                alpha: std::f64::consts::LN_2 / (signal.half_width() * signal.half_width()),
                delay: signal.delay(),
            },
        }
    }

    /// The pressure at time `t`, Pa: zero before t = 0.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        if !(t > 0.0) {
            return 0.0;
        }
        match *self {
            Source::Harmonic { a, w, tau } => {
                let r = t / tau;
                let r2 = r * r;
                a * (w * t).sin() * -(-r2 * r2).exp_m1()
            }
            Source::Ricker { a, pf, delay } => {
                let u = pf * (t - delay);
                let u = u * u;
                a * (1.0 - 2.0 * u) * (-u).exp()
            }
            Source::Gaussian { a, alpha, delay } => {
                let d = t - delay;
                a * (-alpha * d * d).exp()
            }
        }
    }

    /// [`Source::at`] (the same bits) and its rate ds/dt, Pa/s.
    #[inline]
    pub fn at_and_rate(&self, t: f64) -> (f64, f64) {
        if !(t > 0.0) {
            return (0.0, 0.0);
        }
        match *self {
            Source::Harmonic { a, w, tau } => {
                let r = t / tau;
                let r2 = r * r;
                let m = (-r2 * r2).exp_m1();
                let (sin, cos) = ((w * t).sin(), (w * t).cos());
                // d/dt (1 - exp(-r^4)) = 4 r^3 / tau exp(-r^4), exp(-r^4) = 1 + m.
                let rate = a * (w * cos * -m + sin * 4.0 * r2 * r / tau * (1.0 + m));
                (a * sin * -m, rate)
            }
            Source::Ricker { a, pf, delay } => {
                let d = t - delay;
                let u = pf * d;
                let u = u * u;
                let e = (-u).exp();
                // ds/du = a e^-u (2u - 3), du/dt = 2 pf^2 d.
                let rate = a * e * (2.0 * u - 3.0) * 2.0 * pf * pf * d;
                (a * (1.0 - 2.0 * u) * e, rate)
            }
            Source::Gaussian { a, alpha, delay } => {
                let d = t - delay;
                let s = a * (-alpha * d * d).exp();
                (s, -2.0 * alpha * d * s)
            }
        }
    }

    /// The largest |s|, Pa.
    pub fn peak(&self) -> f64 {
        match *self {
            Source::Harmonic { a, .. } | Source::Ricker { a, .. } | Source::Gaussian { a, .. } => {
                a.abs()
            }
        }
    }
}

impl Shape {
    /// The shape of a scene's wave in a medium of sound speed `c0` (`None` for
    /// `wave.kind = none`).
    pub fn of(scene: &Scene, c0: f64) -> Option<Self> {
        let w = &scene.wave;
        Some(match w.kind {
            WaveKind::GaussianModulated => Shape::GaussianModulated {
                k: w.omega / c0,
                scale: w.scale,
            },
            WaveKind::Gaussian => Shape::Gaussian {
                amplitude: w.amplitude(),
                alpha: std::f64::consts::LN_2 / (w.half_width() * w.half_width()),
            },
            WaveKind::Packet => {
                let width = w.cycles() * w.wavelength();
                Shape::Packet {
                    amplitude: w.amplitude(),
                    kw: 2.0 * std::f64::consts::PI / w.wavelength(),
                    beta: 4.0 * std::f64::consts::LN_2 / (width * width),
                }
            }
            WaveKind::Ricker => {
                let kp = w.peak_wavenumber();
                Shape::Ricker {
                    amplitude: w.amplitude(),
                    q: 0.25 * kp * kp,
                }
            }
            WaveKind::None => return None,
        })
    }

    /// `f(xi)`, Pa.
    #[inline]
    pub fn at(&self, xi: f64) -> f64 {
        match *self {
            Shape::GaussianModulated { k, scale } => {
                let s = k * xi;
                scale
                    * 2.0
                    * k
                    * k
                    * (3.0 + 2.0 * s.cos())
                    * (-std::f64::consts::LN_2 / 200.0 * s * s).exp()
            }
            Shape::Gaussian { amplitude, alpha } => amplitude * (-alpha * xi * xi).exp(),
            Shape::Packet {
                amplitude,
                kw,
                beta,
            } => amplitude * (kw * xi).sin() * (-beta * xi * xi).exp(),
            Shape::Ricker { amplitude, q } => {
                let e = q * xi * xi;
                amplitude * (1.0 - 2.0 * e) * (-e).exp()
            }
            Shape::Signal { signal, slow } => signal.at(slow * xi),
        }
    }

    /// [`Shape::at`] (the same bits) and the slope df/dxi, Pa/m, from the same
    /// exp and cos (a sin more for the cosine-modulated shapes).
    #[inline]
    pub fn at_and_slope(&self, xi: f64) -> (f64, f64) {
        match *self {
            Shape::GaussianModulated { k, scale } => {
                let s = k * xi;
                let a = std::f64::consts::LN_2 / 200.0;
                let (sin, cos) = (s.sin(), s.cos());
                let e = (-a * s * s).exp();
                let c = scale * 2.0 * k * k;
                let f = c * (3.0 + 2.0 * cos) * e;
                (
                    f,
                    c * k * e * (-2.0 * sin - (3.0 + 2.0 * cos) * 2.0 * a * s),
                )
            }
            Shape::Gaussian { amplitude, alpha } => {
                let f = amplitude * (-alpha * xi * xi).exp();
                (f, -2.0 * alpha * xi * f)
            }
            Shape::Packet {
                amplitude,
                kw,
                beta,
            } => {
                let (sin, cos) = ((kw * xi).sin(), (kw * xi).cos());
                let e = (-beta * xi * xi).exp();
                (
                    amplitude * sin * e,
                    amplitude * e * (kw * cos - 2.0 * beta * xi * sin),
                )
            }
            Shape::Ricker { amplitude, q } => {
                let e = q * xi * xi;
                let g = (-e).exp();
                (
                    amplitude * (1.0 - 2.0 * e) * g,
                    amplitude * g * (2.0 * e - 3.0) * 2.0 * q * xi,
                )
            }
            Shape::Signal { signal, slow } => {
                let (s, rate) = signal.at_and_rate(slow * xi);
                (s, slow * rate)
            }
        }
    }

    /// Whether `|f(far)| < 2^-54 |f(near)|` for certain, from the envelopes alone
    /// (no exp, no cos): then `f(near) + f(far)` and `f(near) - f(far)` round to
    /// `f(near)` exactly, whenever `f(near)` is a normal number. Only the shapes
    /// whose factor beside the Gaussian envelope stays off zero (`3 + 2 cos` is
    /// in [1, 5]) can tell; the others never do. The thresholds are ln(2^54) =
    /// 37.43, plus ln 5 for the modulated pulse, plus a margin (e^0.96 and e^1.07)
    /// far beyond the few ulps of the two sides' roundings.
    #[inline]
    pub fn swamps(&self, near: f64, far: f64) -> bool {
        match *self {
            Shape::GaussianModulated { k, .. } => {
                let (a, b) = (k * near, k * far);
                std::f64::consts::LN_2 / 200.0 * (b * b - a * a) > 40.0
            }
            Shape::Gaussian { alpha, .. } => alpha * (far * far - near * near) > 38.5,
            _ => false,
        }
    }

    /// Where `f` is not negligible, in xi: `[-reach, reach]` for a pulse; a
    /// source's wave is the half line behind its front (xi = 0 at t = 0).
    pub fn support(&self) -> (f64, f64) {
        match *self {
            Shape::Signal { slow, .. } if slow < 0.0 => (f64::NEG_INFINITY, 0.0),
            Shape::Signal { .. } => (0.0, f64::INFINITY),
            _ => (-self.reach(), self.reach()),
        }
    }

    /// Half-width of the non-negligible part, m.
    pub fn reach(&self) -> f64 {
        match *self {
            Shape::GaussianModulated { k, .. } => ENVELOPE_REACH / k,
            Shape::Gaussian { alpha, .. } => (ENVELOPE_EXPONENT / alpha).sqrt(),
            Shape::Packet { beta, .. } => (ENVELOPE_EXPONENT / beta).sqrt(),
            Shape::Ricker { q, .. } => (ENVELOPE_EXPONENT / q).sqrt(),
            // A source's wave starts at its wall (see `support`).
            Shape::Signal { .. } => 0.0,
        }
    }

    /// The |xi| beyond which the Gaussian envelope is below [`CUT_FRACTION`] of its
    /// peak, m: how much of the pulse an interface must leave on one side.
    pub fn cut_reach(&self) -> f64 {
        let e = -CUT_FRACTION.ln();
        match *self {
            Shape::GaussianModulated { k, .. } => {
                (e * 200.0 / std::f64::consts::LN_2).sqrt() / k.abs()
            }
            Shape::Gaussian { alpha, .. } => (e / alpha).sqrt(),
            Shape::Packet { beta, .. } => (e / beta).sqrt(),
            Shape::Ricker { q, .. } => (e / q).sqrt(),
            Shape::Signal { .. } => 0.0,
        }
    }

    /// The |xi| beyond which `f(xi)` is exactly zero, m: its Gaussian envelope's
    /// exp underflows to 0 ([`ZERO_EXPONENT`]). A source's wave is zero ahead of
    /// its front (xi = 0 at t = 0, [`Source::at`]): 0.
    pub fn zero_reach(&self) -> f64 {
        match *self {
            Shape::GaussianModulated { k, .. } => {
                (ZERO_EXPONENT * 200.0 / std::f64::consts::LN_2).sqrt() / k.abs()
            }
            Shape::Gaussian { alpha, .. } => (ZERO_EXPONENT / alpha).sqrt(),
            Shape::Packet { beta, .. } => (ZERO_EXPONENT / beta).sqrt(),
            Shape::Ricker { q, .. } => (ZERO_EXPONENT / q).sqrt(),
            Shape::Signal { .. } => 0.0,
        }
    }

    /// The largest |f|, Pa (an upper bound for the packet: its envelope's peak).
    pub fn peak(&self) -> f64 {
        match *self {
            Shape::GaussianModulated { .. } => self.at(0.0).abs(),
            Shape::Gaussian { amplitude, .. }
            | Shape::Packet { amplitude, .. }
            | Shape::Ricker { amplitude, .. } => amplitude.abs(),
            Shape::Signal { signal, .. } => signal.peak(),
        }
    }
}

/// Reach of a scene's wave for counting its images, m: eq. 39's written as it
/// always was (the count decides which images are summed, so it keeps its bits).
pub(crate) fn pulse_reach(scene: &Scene) -> f64 {
    match Shape::of(scene, scene.medium.c0) {
        Some(Shape::GaussianModulated { .. }) => {
            ENVELOPE_REACH * scene.medium.c0 / scene.wave.omega
        }
        Some(shape) => shape.reach(),
        None => 0.0,
    }
}

/// Reflections in each of the two words of the reflection group (first at x_max,
/// first at x_min) that can reach the domain by `t_end`, for a wave centred at
/// `x0` with half-width `reach`.
fn words(scene: &Scene, t_end: f64, x0: f64, reach: f64) -> [usize; 2] {
    words_from(scene, t_end, x0, reach, None)
}

/// [`words`], with no word starting at the end `from` (a source's own wave
/// leaves its wall: it is first reflected at the other one).
fn words_from(scene: &Scene, t_end: f64, x0: f64, reach: f64, from: Option<End>) -> [usize; 2] {
    let (a, b) = (scene.domain.x_min, scene.domain.x_max);
    let (ra, rb) = (
        scene.boundary.left.kind.reflection(),
        scene.boundary.right.kind.reflection(),
    );
    // Each reflection moves the image source by up to 2L further away; stop once it
    // is further than the pulse can travel plus its envelope.
    let l = b - a;
    let far = scene.medium.c0 * t_end + 2.0 * reach + (x0 - a).abs() + (x0 - b).abs() + l;
    let max_len = (2.0 * (far / l).ceil() + 2.0).min(u32::MAX as f64) as usize;
    let len = |first: f64, second: f64| {
        if first == 0.0 {
            0
        } else if second == 0.0 {
            1
        } else {
            max_len
        }
    };
    let [from_b, from_a] = [len(rb, ra), len(ra, rb)];
    match from {
        None => [from_b, from_a],
        Some(End::Left) => [from_b, 0],
        Some(End::Right) => [0, from_a],
    }
}

/// An end of the domain.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum End {
    Left,
    Right,
}

/// The source ends of a scene: which end, its wall, and the wave it launches
/// (in the layer the end is in).
fn sources(scene: &Scene) -> Vec<(End, FreeWave)> {
    let mut out = Vec::new();
    for (end, b, wall, dir) in [
        (End::Left, &scene.boundary.left, scene.domain.x_min, 1.0),
        (End::Right, &scene.boundary.right, scene.domain.x_max, -1.0),
    ] {
        if b.kind != BoundaryKind::Source {
            continue;
        }
        let (c0, rho0) = scene.medium.at(wall);
        out.push((
            end,
            FreeWave {
                shape: Shape::Signal {
                    signal: Source::of(&b.signal.unwrap_or_default()),
                    slow: -dir / c0,
                },
                c0,
                rho0,
                impedance: rho0 * c0,
                x0: wall,
                dir,
                standing: false,
            },
        ));
    }
    out
}

/// The wave a source end launches, for its boundary rule.
pub(crate) fn launched(scene: &Scene, left: bool) -> Option<FreeWave> {
    let want = if left { End::Left } else { End::Right };
    sources(scene)
        .into_iter()
        .find(|(end, _)| *end == want)
        .map(|(_, w)| w)
}

/// Number of terms (the free wave and its wall images) in the exact solution of a
/// scene up to `t_end`, computed without building them.
pub(crate) fn image_count(scene: &Scene, t_end: f64) -> usize {
    let mut count = 0usize;
    if scene.wave.kind != WaveKind::None {
        let [from_b, from_a] = words(scene, t_end, scene.wave.x0, pulse_reach(scene));
        count = 1usize.saturating_add(from_b).saturating_add(from_a);
    }
    for (end, wave) in sources(scene) {
        let [from_b, from_a] = words_from(scene, t_end, wave.x0, 0.0, Some(end));
        count = count
            .saturating_add(1)
            .saturating_add(from_b)
            .saturating_add(from_a);
    }
    count
}

/// The time up to which [`Exact::initial`] keeps the images [`Exact::of`] sums
/// (all of them when t_end comes first). Every image it leaves out has more
/// reflections than those that can reach the domain by then, which puts its
/// centre farther from the domain than twice `c0` times it (`words_from`): at
/// t = 0, farther from every particle than where its wave is exactly zero
/// ([`Shape::zero_reach`]), the virtual layers included (they reach at most 2h
/// over the closest gap validation allows, 0.18 dx, beyond an end).
pub(crate) fn initial_horizon(scene: &Scene) -> f64 {
    let zero = Shape::of(scene, scene.medium.c0).map_or(0.0, |shape| shape.zero_reach());
    let margin = (12.0 * scene.numerics.h_ratio + 1.0) * scene.numerics.dx;
    scene.numerics.t_end.min((zero + margin) / scene.medium.c0)
}

/// Number of terms [`Exact::initial`] sums (a uniform medium's; with layers it
/// is the exact solution, [`check_layers`]).
pub(crate) fn initial_image_count(scene: &Scene) -> usize {
    image_count(scene, initial_horizon(scene))
}

/// The reflections of a word of at most `len` that alternates between walls of
/// reflection coefficients `first` and `second`, without listing them: it stops
/// at the first open end.
fn reflections(first: f64, second: f64, len: usize) -> usize {
    if first == 0.0 {
        0
    } else if second == 0.0 {
        len.min(1)
    } else {
        len
    }
}

/// How many images [`images_of`] lists for words of `lengths`, without listing
/// them.
fn image_terms(scene: &Scene, lengths: [usize; 2]) -> usize {
    let (ra, rb) = (
        scene.boundary.left.kind.reflection(),
        scene.boundary.right.kind.reflection(),
    );
    1 + reflections(rb, ra, lengths[0]) + reflections(ra, rb, lengths[1])
}

/// How many images [`source_images`] lists for `len` reflections, without
/// listing them.
fn source_terms(scene: &Scene, from: End, len: usize) -> usize {
    let (ra, rb) = (
        scene.boundary.left.kind.reflection(),
        scene.boundary.right.kind.reflection(),
    );
    match from {
        End::Left => 1 + reflections(rb, ra, len),
        End::Right => 1 + reflections(ra, rb, len),
    }
}

/// The free wave of a shape: travelling in one direction, or standing (two
/// halves, one each way).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeWave {
    /// The pulse.
    pub shape: Shape,
    /// Speed of sound, m/s.
    pub c0: f64,
    /// Density at rest, kg/m^3.
    pub rho0: f64,
    /// Impedance rho0 c0, kg/(m^2 s).
    pub impedance: f64,
    /// Centre at t = 0, m.
    pub x0: f64,
    /// +1 right-going, -1 left-going (standing: +1, its halves go both ways).
    pub dir: f64,
    /// Whether the wave starts at rest (v = 0) and splits in two.
    pub standing: bool,
}

impl FreeWave {
    /// The free wave of a validated scene (`None` for `wave.kind = none`).
    pub fn of(s: &Scene) -> Option<Self> {
        let shape = Shape::of(s, s.medium.c0)?;
        Some(Self {
            shape,
            c0: s.medium.c0,
            rho0: s.medium.rho0,
            impedance: s.medium.rho0 * s.medium.c0,
            x0: s.wave.x0,
            dir: match s.wave.direction {
                Direction::Right | Direction::Standing => 1.0,
                Direction::Left => -1.0,
            },
            standing: s.wave.direction == Direction::Standing,
        })
    }

    /// The standing wave's halves `f(xi - ct)` and `f(xi + ct)`, one of them
    /// left at 0 when it cannot move their sum or difference by a bit
    /// ([`Shape::swamps`]): at an end or a particle far from one half's centre
    /// that half's exp and cos are skipped, with the same result to the bit.
    #[inline]
    fn halves(&self, xi: f64, ct: f64) -> (f64, f64) {
        self.halves_of(xi, ct, |x| self.shape.at(x), |a| a, 0.0)
    }

    /// [`FreeWave::halves`] with each half's slope: a half left at 0 there has
    /// slope 0 here, off by at most its envelope's `2^-54 |f(near)|` times the
    /// shape's wavenumbers, a rounding of the slopes of the half that stays.
    #[inline]
    fn halves_and_slopes(&self, xi: f64, ct: f64) -> ((f64, f64), (f64, f64)) {
        self.halves_of(xi, ct, |x| self.shape.at_and_slope(x), |a| a.0, (0.0, 0.0))
    }

    /// The halves as `f` gives them (`value` their p), the swamped one `zero`.
    #[inline(always)]
    fn halves_of<T: Copy>(
        &self,
        xi: f64,
        ct: f64,
        f: impl Fn(f64) -> T,
        value: impl Fn(T) -> f64,
        zero: T,
    ) -> (T, T) {
        // Normal with room to spare: below it a half is computed whatever.
        const NORMAL: f64 = f64::MIN_POSITIVE * (1u64 << 54) as f64;
        let (u, w) = (xi - ct, xi + ct);
        if self.shape.swamps(u, w) {
            let a = f(u);
            if value(a).abs() >= NORMAL {
                return (a, zero);
            }
            return (a, f(w));
        }
        if self.shape.swamps(w, u) {
            let b = f(w);
            if value(b).abs() >= NORMAL {
                return (zero, b);
            }
            return (f(u), b);
        }
        (f(u), f(w))
    }

    /// [`FreeWave::p`] (the same bits) and its slope dp/dx, Pa/m.
    #[inline]
    pub fn p_and_slope(&self, x: f64, t: f64) -> (f64, f64) {
        if self.standing {
            let ((a, da), (b, db)) = self.halves_and_slopes(x - self.x0, self.c0 * t);
            (0.5 * (a + b), 0.5 * (da + db))
        } else {
            self.shape
                .at_and_slope(x - self.x0 - self.dir * self.c0 * t)
        }
    }

    /// Sound pressure, Pa.
    #[inline]
    pub fn p(&self, x: f64, t: f64) -> f64 {
        if self.standing {
            let (a, b) = self.halves(x - self.x0, self.c0 * t);
            0.5 * (a + b)
        } else {
            self.shape.at(x - self.x0 - self.dir * self.c0 * t)
        }
    }

    /// [`FreeWave::p`] and [`FreeWave::v`] at once, the shape evaluated once: the
    /// same values to the bit.
    #[inline]
    pub fn p_and_v(&self, x: f64, t: f64) -> (f64, f64) {
        if self.standing {
            let (a, b) = self.halves(x - self.x0, self.c0 * t);
            (0.5 * (a + b), 0.5 * (a - b) / self.impedance)
        } else {
            let p = self.p(x, t);
            (p, self.dir * p / self.impedance)
        }
    }

    /// Particle velocity, m/s: p / (rho0 c0) along the direction of travel (the
    /// standing wave's halves each carry their own).
    #[inline]
    pub fn v(&self, x: f64, t: f64) -> f64 {
        if self.standing {
            let (a, b) = self.halves(x - self.x0, self.c0 * t);
            0.5 * (a - b) / self.impedance
        } else {
            self.dir * self.p(x, t) / self.impedance
        }
    }

    /// Whether the wave is negligible (outside its shape's [`Shape::support`]) at
    /// every point of `[a, b]` at time `t`.
    pub fn quiet_over(&self, a: f64, b: f64, t: f64) -> bool {
        let (lo, hi) = self.shape.support();
        let outside = |shift: f64| b - shift < lo || a - shift > hi;
        let ct = self.c0 * t;
        if self.standing {
            outside(self.x0 + ct) && outside(self.x0 - ct)
        } else {
            outside(self.x0 + self.dir * ct)
        }
    }

    /// Half-width of the pulse's non-negligible envelope, m.
    pub fn reach(&self) -> f64 {
        self.shape.reach()
    }
}

/// The free field an end carries (an incident end's input): the scene's free
/// waves, summed.
#[derive(Debug, Clone, PartialEq)]
pub struct Free {
    waves: Vec<FreeWave>,
    /// In a layered medium: the rays without the walls.
    rays: Option<Rays>,
}

impl Free {
    /// Free sound pressure, Pa.
    #[inline]
    pub fn p(&self, x: f64, t: f64) -> f64 {
        if let Some(rays) = &self.rays {
            return rays.p(x, t);
        }
        match self.waves.as_slice() {
            [w] => w.p(x, t),
            waves => waves.iter().map(|w| w.p(x, t)).sum(),
        }
    }

    /// Whether every wave is negligible over `[a, b]` at `t` ([`FreeWave::quiet_over`];
    /// never in a layered medium, whose rays are not checked).
    pub fn quiet_over(&self, a: f64, b: f64, t: f64) -> bool {
        self.rays.is_none() && self.waves.iter().all(|w| w.quiet_over(a, b, t))
    }

    /// Free particle velocity, m/s.
    #[inline]
    pub fn v(&self, x: f64, t: f64) -> f64 {
        if let Some(rays) = &self.rays {
            return rays.v(x, t);
        }
        match self.waves.as_slice() {
            [w] => w.v(x, t),
            waves => waves.iter().map(|w| w.v(x, t)).sum(),
        }
    }
}

/// The sums of `f`'s pairs over `items`, in order from the start
/// `Iterator::sum` takes, so each is the bits of the sum of its column alone.
fn pair_sum<T>(items: &[T], f: impl Fn(&T) -> (f64, f64)) -> (f64, f64) {
    let zero: f64 = std::iter::empty::<f64>().sum();
    items.iter().fold((zero, zero), |(a, b), item| {
        let (x, y) = f(item);
        (a + x, b + y)
    })
}

/// One image: the free wave evaluated at `sign * x + shift`, weighted by `coef`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Image {
    sign: f64,
    shift: f64,
    coef: f64,
}

/// A free wave with its wall images.
#[derive(Debug, Clone, PartialEq)]
struct Part {
    wave: FreeWave,
    images: Vec<Image>,
    /// The images [`Exact::of`] sums by t_end, counted ([`Exact::initial`] may
    /// list fewer): a source's resonance bound ([`Exact::amplitude`]) reads it.
    terms: usize,
}

impl Part {
    fn p(&self, x: f64, t: f64) -> f64 {
        self.images
            .iter()
            .map(|im| im.coef * self.wave.p(im.sign * x + im.shift, t))
            .sum()
    }

    /// [`Part::p`] (the same sum) and its slope: a mirrored image's is negated.
    fn p_and_slope(&self, x: f64, t: f64) -> (f64, f64) {
        pair_sum(&self.images, |im| {
            let (pw, gw) = self.wave.p_and_slope(im.sign * x + im.shift, t);
            (im.coef * pw, im.coef * im.sign * gw)
        })
    }

    /// A mirrored image travels the other way.
    fn v(&self, x: f64, t: f64) -> f64 {
        self.images
            .iter()
            .map(|im| im.coef * im.sign * self.wave.v(im.sign * x + im.shift, t))
            .sum()
    }

    /// [`Part::p`] and [`Part::v`] at once, each image's wave evaluated once: the
    /// same sums, in the same order from the same start, as `Iterator::sum`'s.
    fn p_and_v(&self, x: f64, t: f64) -> (f64, f64) {
        pair_sum(&self.images, |im| {
            let (pw, vw) = self.wave.p_and_v(im.sign * x + im.shift, t);
            (im.coef * pw, im.coef * im.sign * vw)
        })
    }
}

/// The exact solution of a scene: free waves plus wall images, or in a layered
/// medium its rays.
#[derive(Debug, Clone, PartialEq)]
pub struct Exact {
    parts: Vec<Part>,
    free: Free,
    /// In a layered medium: the rays, walls included (and `parts` empty).
    rays: Option<Rays>,
    /// The free waves as they start (for the amplitude and energy scales).
    waves: Vec<FreeWave>,
}

/// The images of `wave` between the scene's walls, words of up to `lengths`
/// reflections (first at x_max, first at x_min).
fn images_of(scene: &Scene, lengths: [usize; 2]) -> Vec<Image> {
    let (a, b) = (scene.domain.x_min, scene.domain.x_max);
    let (ra, rb) = (
        scene.boundary.left.kind.reflection(),
        scene.boundary.right.kind.reflection(),
    );
    let mut images = vec![Image {
        sign: 1.0,
        shift: 0.0,
        coef: 1.0,
    }];
    // Words of the reflection group alternate R_a and R_b.
    for (first_is_b, len) in [(true, lengths[0]), (false, lengths[1])] {
        let (mut sign, mut shift, mut coef) = (1.0, 0.0, 1.0);
        let mut at_b = first_is_b;
        for _ in 0..len {
            let (wall, r) = if at_b { (b, rb) } else { (a, ra) };
            coef *= r;
            if coef == 0.0 {
                break;
            }
            // Applying x -> 2w - x after the current map y = sign*x + shift.
            sign = -sign;
            shift = 2.0 * wall - shift;
            images.push(Image { sign, shift, coef });
            at_b = !at_b;
        }
    }
    images
}

/// The images of a source's wave: it leaves its own wall, so every reflection
/// sequence starts at the other one (b, a, b, ... for a left source), up to `len`
/// reflections. The free wave is evaluated at `R_w1(R_w2(... R_wn(x)))` for the
/// sequence w1, w2, ..., wn, so each further reflection is applied to x first.
/// (A pulse's images, [`images_of`], need no such care: both orders of every
/// word are summed.)
fn source_images(scene: &Scene, from: End, len: usize) -> Vec<Image> {
    let (a, b) = (scene.domain.x_min, scene.domain.x_max);
    let (ra, rb) = (
        scene.boundary.left.kind.reflection(),
        scene.boundary.right.kind.reflection(),
    );
    let mut images = vec![Image {
        sign: 1.0,
        shift: 0.0,
        coef: 1.0,
    }];
    let (mut sign, mut shift, mut coef) = (1.0, 0.0, 1.0);
    let mut at_b = from == End::Left;
    for _ in 0..len {
        let (wall, r) = if at_b { (b, rb) } else { (a, ra) };
        coef *= r;
        if coef == 0.0 {
            break;
        }
        // y(x) -> y(2 wall - x).
        shift += 2.0 * sign * wall;
        sign = -sign;
        images.push(Image { sign, shift, coef });
        at_b = !at_b;
    }
    images
}

impl Exact {
    /// The exact solution of a validated scene, valid for `0 <= t <= t_end`.
    pub fn of(s: &Scene) -> Self {
        Self::up_to(s, s.numerics.t_end)
    }

    /// What a run without an exact solution (`output.exact = false`) needs of
    /// it: valid at t = 0 only, where its `p` and `v` are [`Exact::of`]'s to the
    /// bit (a zero's sign aside; the images it leaves out are exactly zero there,
    /// [`initial_horizon`]), with the same free waves (an incident end's input)
    /// and the same [`Exact::amplitude`]. Its images are bounded whatever t_end.
    /// In a layered medium it is [`Exact::of`]: its rays are also the incident
    /// ends' free field, and [`check_layers`] bounds them.
    pub fn initial(s: &Scene) -> Self {
        if !s.medium.layers.is_empty() {
            return Self::of(s);
        }
        Self::up_to(s, initial_horizon(s))
    }

    /// The exact solution with the images that reach the domain by `t` (at most
    /// t_end; a source's `terms` always by t_end).
    fn up_to(s: &Scene, t: f64) -> Self {
        let t_end = s.numerics.t_end;
        if !s.medium.layers.is_empty() {
            let build =
                |walls| Rays::build(s, t_end, walls, usize::MAX).expect("no cap, no overflow");
            let (rays, free) = (build(true), build(false));
            let waves = rays.starting_waves(s);
            return Self {
                parts: Vec::new(),
                free: Free {
                    waves: Vec::new(),
                    rays: Some(free),
                },
                rays: Some(rays),
                waves,
            };
        }
        let mut parts = Vec::new();
        if let Some(wave) = FreeWave::of(s) {
            let lengths = |t: f64| words(s, t, s.wave.x0, pulse_reach(s));
            let images = images_of(s, lengths(t));
            let terms = image_terms(s, lengths(t_end));
            debug_assert!(t < t_end || terms == images.len());
            parts.push(Part {
                wave,
                images,
                terms,
            });
        }
        for (end, wave) in sources(s) {
            let len = |t: f64| {
                let [from_b, from_a] = words_from(s, t, wave.x0, 0.0, Some(end));
                from_b.max(from_a)
            };
            let images = source_images(s, end, len(t));
            let terms = source_terms(s, end, len(t_end));
            debug_assert!(t < t_end || terms == images.len());
            parts.push(Part {
                wave,
                images,
                terms,
            });
        }
        let waves: Vec<FreeWave> = parts.iter().map(|p| p.wave).collect();
        let free = Free {
            waves: waves.clone(),
            rays: None,
        };
        Self {
            parts,
            free,
            rays: None,
            waves,
        }
    }

    /// The free field the incident ends carry.
    pub fn free(&self) -> &Free {
        &self.free
    }

    /// Exact sound pressure, Pa.
    pub fn p(&self, x: f64, t: f64) -> f64 {
        if let Some(rays) = &self.rays {
            return rays.p(x, t);
        }
        match self.parts.as_slice() {
            [part] => part.p(x, t),
            parts => parts.iter().map(|part| part.p(x, t)).sum(),
        }
    }

    /// [`Exact::p`] and [`Exact::v`] at once (the initial fields), each wave
    /// evaluated once: the same values to the bit.
    pub fn p_and_v(&self, x: f64, t: f64) -> (f64, f64) {
        if let Some(rays) = &self.rays {
            return (rays.p(x, t), rays.v(x, t));
        }
        match self.parts.as_slice() {
            [part] => part.p_and_v(x, t),
            parts => pair_sum(parts, |part| part.p_and_v(x, t)),
        }
    }

    /// [`Exact::p`] (the same bits) and its slope dp/dx, Pa/m, from the same
    /// evaluations of each wave (in a layered medium: [`Rays::p_and_slope`]).
    pub fn p_and_slope(&self, x: f64, t: f64) -> (f64, f64) {
        if let Some(rays) = &self.rays {
            return rays.p_and_slope(x, t);
        }
        match self.parts.as_slice() {
            [part] => part.p_and_slope(x, t),
            parts => pair_sum(parts, |part| part.p_and_slope(x, t)),
        }
    }

    /// Exact particle velocity, m/s.
    pub fn v(&self, x: f64, t: f64) -> f64 {
        if let Some(rays) = &self.rays {
            return rays.v(x, t);
        }
        match self.parts.as_slice() {
            [part] => part.v(x, t),
            parts => parts.iter().map(|part| part.v(x, t)).sum(),
        }
    }

    /// The pulse amplitude the blow-up watch and the active region measure
    /// against, Pa: the largest free wave's peak.
    pub fn amplitude(&self) -> f64 {
        let peak = self
            .waves
            .iter()
            .map(|wave| match wave.shape {
                // Eq. 39's peak as it was always taken: p at the centre at t = 0.
                Shape::GaussianModulated { .. } => wave.p(wave.x0, 0.0).abs(),
                shape => shape.peak(),
            })
            .fold(0.0, f64::max);
        // A source keeps sending while its images come back: between two walls
        // they can add up (a resonance grows), at most one peak per image.
        let sources = self
            .parts
            .iter()
            .filter(|part| matches!(part.wave.shape, Shape::Signal { .. }))
            .map(|part| part.wave.shape.peak() * part.terms as f64)
            .fold(0.0, f64::max);
        let peak = peak.max(sources);
        // Rays add up where they overlap (transmission alone can double a pulse).
        match &self.rays {
            Some(rays) => peak * rays.gain().max(1.0),
            None => peak,
        }
    }

    /// The free waves as they start.
    pub(crate) fn waves(&self) -> impl Iterator<Item = &FreeWave> {
        self.waves.iter()
    }
}

/// Checks a layered scene's exact solution can be built: the wave starts inside
/// one layer, and its rays that reach the domain by `t_end` number at most
/// [`MAX_IMAGES`]. Returns their number (`None` without layers).
pub(crate) fn check_layers(scene: &Scene, t_end: f64) -> Result<Option<usize>, SceneError> {
    if scene.medium.layers.is_empty() {
        return Ok(None);
    }
    if let Some(shape) = Shape::of(scene, scene.medium.at(scene.wave.x0).0) {
        let (x0, reach) = (scene.wave.x0, shape.cut_reach());
        let (lo, hi) = (x0 - reach, x0 + reach);
        let crosses = scene
            .medium
            .layers
            .iter()
            .find(|l| lo < l.x_start && l.x_start < hi);
        if let Some(l) = crosses {
            return Err(SceneError::new(
                "wave.x0",
                format!(
                    "the pulse ({lo:.4} to {hi:.4} m, beyond which its envelope is below \
                     {CUT_FRACTION:e} of its peak) must start inside one layer; the interface \
                     at {} m cuts it (move wave.x0 or narrow the pulse)",
                    l.x_start
                ),
            ));
        }
    }
    match Rays::build(scene, t_end, true, MAX_IMAGES) {
        Ok(rays) => Ok(Some(rays.count())),
        Err(n) => Err(SceneError::new(
            "medium.layers",
            format!(
                "the exact solution needs more than {n} reflected and transmitted waves \
                 by t_end = {t_end} s (the solver sums at most {MAX_IMAGES}): fewer \
                 layers, a shorter t_end or open ends"
            ),
        )),
    }
}

/// One d'Alembert wave of a layered solution, in its layer:
/// `p = a f(m (x - d c t) + q)`, `v = d p / Z`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ray {
    /// Index of its shape in [`Rays::shapes`].
    shape: usize,
    a: f64,
    m: f64,
    q: f64,
    /// +1 right-going, -1 left-going.
    d: f64,
}

/// The exact solution in a layered medium: waves per layer (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Rays {
    /// Interface positions, ascending: layer j lies between `bounds[j-1]` and
    /// `bounds[j]`.
    bounds: Vec<f64>,
    /// Sound speed and impedance of each layer.
    media: Vec<(f64, f64)>,
    shapes: Vec<Shape>,
    /// The waves of each layer.
    rays: Vec<Vec<Ray>>,
}

impl Rays {
    /// The rays of a scene up to `t_end`, with the walls' reflections (`walls`) or
    /// without (the free field the incident ends carry); `Err(count)` once more
    /// than `cap` would be needed.
    fn build(scene: &Scene, t_end: f64, walls: bool, cap: usize) -> Result<Self, usize> {
        let m = &scene.medium;
        let bounds: Vec<f64> = m.layers.iter().map(|l| l.x_start).collect();
        let mut media = vec![(m.c0, m.rho0 * m.c0)];
        media.extend(m.layers.iter().map(|l| (l.c0, l.rho0 * l.c0)));
        let mut out = Self {
            rays: vec![Vec::new(); media.len()],
            bounds,
            media,
            shapes: Vec::new(),
        };
        let mut queue: Vec<(usize, Ray)> = Vec::new();
        let x0 = scene.wave.x0;
        let j0 = out.layer(x0);
        if let Some(shape) = Shape::of(scene, out.media[j0].0) {
            out.shapes.push(shape);
            let start = |a, d| Ray {
                shape: 0,
                a,
                m: 1.0,
                q: -x0,
                d,
            };
            match scene.wave.direction {
                Direction::Right => queue.push((j0, start(1.0, 1.0))),
                Direction::Left => queue.push((j0, start(1.0, -1.0))),
                Direction::Standing => {
                    queue.push((j0, start(0.5, 1.0)));
                    queue.push((j0, start(0.5, -1.0)));
                }
            }
        }
        for (_, wave) in sources(scene) {
            let j = out.layer(wave.x0);
            out.shapes.push(wave.shape);
            queue.push((
                j,
                Ray {
                    shape: out.shapes.len() - 1,
                    a: 1.0,
                    m: 1.0,
                    q: -wave.x0,
                    d: wave.dir,
                },
            ));
        }
        let (a_wall, b_wall) = (scene.domain.x_min, scene.domain.x_max);
        let r_wall = |kind: BoundaryKind| if walls { kind.reflection() } else { 0.0 };
        let (ra, rb) = (
            r_wall(scene.boundary.left.kind),
            r_wall(scene.boundary.right.kind),
        );
        let mut count = 0usize;
        while let Some((j, ray)) = queue.pop() {
            count += 1;
            if count > cap {
                return Err(cap);
            }
            out.rays[j].push(ray);
            let (c, z) = out.media[j];
            let (lo, hi) = out.shapes[ray.shape].support();
            // The leading edge of the wave's support at t = 0, in its direction.
            let ends = [(lo - ray.q) / ray.m, (hi - ray.q) / ray.m];
            let edge = if ray.d > 0.0 {
                ends[0].max(ends[1])
            } else {
                ends[0].min(ends[1])
            };
            // What it meets next: an interface, or the wall at the domain's end.
            let (xb, next) = if ray.d > 0.0 {
                match out.bounds.get(j) {
                    Some(&b) => (b, Some(j + 1)),
                    None => (b_wall, None),
                }
            } else if j > 0 {
                (out.bounds[j - 1], Some(j - 1))
            } else {
                (a_wall, None)
            };
            let t_hit = (xb - edge) * ray.d / c;
            if t_hit > t_end {
                continue;
            }
            // Reflected: the same layer, the other way, mirrored about xb.
            let reflected = |coef: f64| Ray {
                a: ray.a * coef,
                m: -ray.m,
                q: ray.q + 2.0 * ray.m * xb,
                d: -ray.d,
                ..ray
            };
            match next {
                None => {
                    let r = if ray.d > 0.0 { rb } else { ra };
                    if r != 0.0 {
                        queue.push((j, reflected(r)));
                    }
                }
                Some(k) => {
                    let (c2, z2) = out.media[k];
                    let r = (z2 - z) / (z2 + z);
                    if r != 0.0 {
                        queue.push((j, reflected(r)));
                    }
                    // Transmitted: the argument matches at xb for all t, so it is
                    // stretched by c2 / c.
                    let m2 = ray.m * c / c2;
                    queue.push((
                        k,
                        Ray {
                            a: ray.a * (1.0 + r),
                            m: m2,
                            q: ray.q + (ray.m - m2) * xb,
                            ..ray
                        },
                    ));
                }
            }
        }
        Ok(out)
    }

    /// The layer of `x` (an interface belongs to the layer it starts).
    fn layer(&self, x: f64) -> usize {
        self.bounds.partition_point(|&b| b <= x)
    }

    /// Number of waves.
    fn count(&self) -> usize {
        self.rays.iter().map(Vec::len).sum()
    }

    /// The largest sum of |a| over one layer's waves: a bound on how much they add.
    fn gain(&self) -> f64 {
        self.rays
            .iter()
            .map(|rays| rays.iter().map(|r| r.a.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    }

    /// The wave as it starts, in its layer (for the energy scale).
    fn starting_waves(&self, scene: &Scene) -> Vec<FreeWave> {
        let x0 = scene.wave.x0;
        let (c0, rho0) = scene.medium.at(x0);
        let wave = (scene.wave.kind != WaveKind::None).then(|| self.shapes[0]);
        wave.map(|shape| FreeWave {
            shape,
            c0,
            rho0,
            impedance: rho0 * c0,
            x0,
            dir: if scene.wave.direction == Direction::Left {
                -1.0
            } else {
                1.0
            },
            standing: scene.wave.direction == Direction::Standing,
        })
        .into_iter()
        .chain(sources(scene).into_iter().map(|(_, w)| w))
        .collect()
    }

    /// Sound pressure, Pa.
    pub fn p(&self, x: f64, t: f64) -> f64 {
        let j = self.layer(x);
        let c = self.media[j].0;
        self.rays[j]
            .iter()
            .map(|r| r.a * self.shapes[r.shape].at(r.m * (x - r.d * c * t) + r.q))
            .sum()
    }

    /// [`Rays::p`] (the same sum) and its slope dp/dx in the layer of `x`; on an
    /// interface, where the slope jumps, the mean of the two sides' (the limit of
    /// central differences).
    pub fn p_and_slope(&self, x: f64, t: f64) -> (f64, f64) {
        let j = self.layer(x);
        let (p, g) = self.in_layer(j, x, t);
        if j > 0 && self.bounds[j - 1] == x {
            return (p, 0.5 * (g + self.in_layer(j - 1, x, t).1));
        }
        (p, g)
    }

    /// p and dp/dx of layer j's waves at `x`.
    fn in_layer(&self, j: usize, x: f64, t: f64) -> (f64, f64) {
        let c = self.media[j].0;
        pair_sum(&self.rays[j], |r| {
            let (f, df) = self.shapes[r.shape].at_and_slope(r.m * (x - r.d * c * t) + r.q);
            (r.a * f, r.a * r.m * df)
        })
    }

    /// Particle velocity, m/s.
    pub fn v(&self, x: f64, t: f64) -> f64 {
        let j = self.layer(x);
        let (c, z) = self.media[j];
        self.rays[j]
            .iter()
            .map(|r| r.d * r.a * self.shapes[r.shape].at(r.m * (x - r.d * c * t) + r.q))
            .sum::<f64>()
            / z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exact_of(scene: &ValidScene) -> Exact {
        Exact::of(scene.scene())
    }
    use crate::scene::{case, Limits, ValidScene};

    /// `Exact::p_and_v` is `(Exact::p, Exact::v)` to the bit: every 1D case
    /// (images of rigid and soft walls, the bounce's many, an interface's rays),
    /// standing and left-going waves, at points over the domain and beyond, at
    /// several times.
    #[test]
    fn p_and_v_are_p_and_v_to_the_bit() {
        use crate::scene::resolve;
        use serde_json::json;
        let mut compared = 0;
        let cases = crate::scene::CASES.iter().filter(|c| !c.ends_with("2d"));
        for &name in cases {
            for dir in [None, Some("standing"), Some("left")] {
                let mut sets = Vec::new();
                if let Some(d) = dir {
                    if name != "pulse" {
                        continue;
                    }
                    sets.push(("wave.direction".to_string(), json!(d)));
                }
                let scene =
                    resolve(case(name).unwrap().to_value(), &sets, &Limits::default()).unwrap();
                let exact = exact_of(&scene);
                let d = &scene.scene().domain;
                for i in 0..=400 {
                    let x = d.x_min - 20.0 + (d.x_max - d.x_min + 40.0) * i as f64 / 400.0;
                    for t in [0.0, 0.013, 0.25, 0.6] {
                        let (p, v) = exact.p_and_v(x, t);
                        let (ep, ev) = (exact.p(x, t), exact.v(x, t));
                        assert_eq!(
                            (p.to_bits(), v.to_bits()),
                            (ep.to_bits(), ev.to_bits()),
                            "{name} {dir:?} x {x} t {t}: ({p}, {v}) against ({ep}, {ev})"
                        );
                        compared += usize::from(p != 0.0);
                    }
                }
            }
        }
        assert!(compared > 5_000, "{compared} nonzero values compared");
    }

    fn exact(name: &str) -> Exact {
        exact_of(&ValidScene::new(case(name).unwrap(), &Limits::default()).unwrap())
    }

    /// `Exact::p_and_slope` is `Exact::p` to the bit and its slope dp/dx to 1e-8
    /// of the amplitude per metre, against fourth-order central differences of p:
    /// every 1D case (images, the bounce's many, rays), every shape in every
    /// direction in free field and between walls, every source signal with and
    /// without a layer. Points where p is not smooth at the differences' scale
    /// (a source's front, an interface) have no slope to check: the two step
    /// sizes disagree there, and they must be rare.
    #[test]
    fn p_and_slope_are_p_and_its_slope() {
        use serde_json::json;
        let mut scenes: Vec<ValidScene> = crate::scene::CASES
            .iter()
            .filter(|c| !c.ends_with("2d"))
            .map(|&name| ValidScene::new(case(name).unwrap(), &Limits::default()).unwrap())
            .collect();
        for name in ["pulse", "soft", "rigid"] {
            for wave in shapes() {
                scenes.push(scene_with(name, json!({ "wave": wave })));
            }
        }
        scenes.extend(source_scenes().into_iter().map(|(_, scene)| scene));
        let (mut compared, mut rough) = (0, 0);
        for scene in &scenes {
            let e = exact_of(scene);
            let d = &scene.scene().domain;
            let tol = 1e-8 * e.amplitude();
            let diff = |x: f64, t: f64, h: f64| {
                let p = |k: f64| e.p(x + k * h, t);
                (8.0 * (p(1.0) - p(-1.0)) - (p(2.0) - p(-2.0))) / (12.0 * h)
            };
            for i in 0..=300 {
                let x = d.x_min + (d.x_max - d.x_min) * i as f64 / 300.0 + 1e-3 * (i % 7) as f64;
                for t in [0.0, 0.013, 0.1, 0.25, 0.37] {
                    let (p, g) = e.p_and_slope(x, t);
                    let ep = e.p(x, t);
                    assert_eq!(p.to_bits(), ep.to_bits(), "{x} {t}: p {p} against {ep}");
                    let (coarse, fine) = (diff(x, t, 2e-3), diff(x, t, 1e-3));
                    if (coarse - fine).abs() > tol {
                        rough += 1;
                        continue;
                    }
                    assert!(
                        (g - fine).abs() < tol,
                        "{:?} x {x} t {t}: slope {g} against {fine}",
                        scene.scene().wave.kind
                    );
                    compared += usize::from(g.abs() > 1e3 * tol);
                }
            }
        }
        assert!(compared > 20_000, "{compared} slopes compared");
        assert!(rough < compared / 500, "{rough} points not smooth");
        // On an interface: the mean of the one-sided slopes (second order, h 1e-4).
        let e = layered(two_layers(), "rigid", 0.6);
        let (x, h, mut kinks) = (50.0, 1e-4, 0);
        for t in [0.0870, 0.0876, 0.0882, 0.0888, 0.0894] {
            let p = |k: f64| e.p(x + k * h, t);
            let right = (-3.0 * p(0.0) + 4.0 * p(1.0) - p(2.0)) / (2.0 * h);
            let left = (3.0 * p(0.0) - 4.0 * p(-1.0) + p(-2.0)) / (2.0 * h);
            let g = e.p_and_slope(x, t).1;
            let tol = 1e-6 * e.amplitude();
            assert!(
                (g - 0.5 * (left + right)).abs() < tol,
                "t {t}: {g} vs {left} {right}"
            );
            kinks += usize::from((left - right).abs() > 1e3 * tol);
        }
        assert!(
            kinks >= 3,
            "the slope jumps at the interface at {kinks} times"
        );
    }

    /// A standing wave's skipped half changes no bit: p and v against both halves
    /// summed, for the modulated pulse and the Gaussian (one of them down in the
    /// subnormals), from where the halves overlap to far past either's reach; and
    /// the skip does happen.
    #[test]
    fn a_swamped_half_is_skipped_to_the_bit() {
        let shapes = [
            Shape::GaussianModulated { k: 1.0, scale: 1.0 },
            Shape::GaussianModulated {
                k: 0.37,
                scale: -2.5e-3,
            },
            Shape::Gaussian {
                amplitude: 3.0,
                alpha: 0.05,
            },
            Shape::Gaussian {
                amplitude: 1e-300,
                alpha: 2.0,
            },
        ];
        for shape in shapes {
            let w = FreeWave {
                shape,
                c0: 340.0,
                rho0: 1.2,
                impedance: 408.0,
                x0: 1.5,
                dir: 1.0,
                standing: true,
            };
            let mut skipped = 0;
            for i in -400..=400 {
                for j in 0..=200 {
                    let (x, t) = (i as f64 * 0.7331, j as f64 * 1.3e-3);
                    let (xi, ct) = (x - w.x0, w.c0 * t);
                    let (a, b) = (shape.at(xi - ct), shape.at(xi + ct));
                    let at = format!("{shape:?} at x {x}, t {t}");
                    assert_eq!(w.p(x, t).to_bits(), (0.5 * (a + b)).to_bits(), "p {at}");
                    let v = 0.5 * (a - b) / w.impedance;
                    assert_eq!(w.v(x, t).to_bits(), v.to_bits(), "v {at}");
                    skipped += usize::from(
                        shape.swamps(xi - ct, xi + ct) || shape.swamps(xi + ct, xi - ct),
                    );
                }
            }
            assert!(skipped > 1_000, "{shape:?}: {skipped} skipped");
        }
    }

    /// The incident ends' quiet test: true only where the wave is below the
    /// stated 1e-40 of its peak, false once either half comes within reach.
    #[test]
    fn a_free_wave_is_quiet_only_beyond_its_reach() {
        let scene = ValidScene::new(case("pulse").unwrap(), &Limits::default()).unwrap();
        let w = FreeWave::of(scene.scene()).unwrap();
        let peak = w.shape.peak();
        // k = 1: reach 260 m; the pulse goes right at 340 m/s from x = 0.
        assert!(!w.standing && w.dir > 0.0);
        assert!(w.quiet_over(300.0, 301.0, 0.0));
        assert!(w.quiet_over(-301.0, -300.0, 0.1));
        for x in [300.0, 300.5, 301.0] {
            assert!(w.p(x, 0.0).abs() < 1e-40 * peak);
            assert!(w.p(-x, 0.1).abs() < 1e-40 * peak);
        }
        // It comes within reach of x = 300 at t = 40 / 340, and leaves x = -300
        // further behind.
        assert!(!w.quiet_over(300.0, 301.0, 0.2));
        assert!(w.quiet_over(-301.0, -300.0, 0.2));
        assert!(!w.quiet_over(-1.0, 1.0, 0.0));
    }

    #[test]
    fn pulse_peak_and_travel() {
        let e = exact("pulse");
        // eq. 39 at k = 1: 2 * (3 + 2) at the centre.
        assert!((e.p(0.0, 0.0) - 10.0).abs() < 1e-12);
        assert!((e.p(85.0, 0.25) - 10.0).abs() < 1e-12);
        assert!((e.v(85.0, 0.25) - 10.0 / 340.0).abs() < 1e-15);
        assert_eq!(e.parts[0].images.len(), 1);
    }

    #[test]
    fn satisfies_the_wave_equations() {
        // dp/dt = -rho0 c0^2 dv/dx and dv/dt = -(1/rho0) dp/dx, by central differences.
        for name in ["pulse", "soft", "rigid"] {
            let e = exact(name);
            let (c2, h) = (340.0f64 * 340.0, 1e-4);
            for &(x, t) in &[(3.0, 0.01), (140.0, 0.45), (149.0, 0.5), (120.0, 0.6)] {
                let dpdt = (e.p(x, t + h / 340.0) - e.p(x, t - h / 340.0)) / (2.0 * h / 340.0);
                let dvdx = (e.v(x + h, t) - e.v(x - h, t)) / (2.0 * h);
                let dvdt = (e.v(x, t + h / 340.0) - e.v(x, t - h / 340.0)) / (2.0 * h / 340.0);
                let dpdx = (e.p(x + h, t) - e.p(x - h, t)) / (2.0 * h);
                assert!((dpdt + c2 * dvdx).abs() < 1e-5 * c2, "{name} {x} {t}");
                assert!((dvdt + dpdx).abs() < 1e-5, "{name} {x} {t}");
            }
        }
    }

    #[test]
    fn walls_hold_their_conditions() {
        let soft = exact("soft");
        let rigid = exact("rigid");
        for t in [0.3, 0.44, 0.5, 0.7] {
            assert!(soft.p(150.0, t).abs() < 1e-12);
            assert!(rigid.v(150.0, t).abs() < 1e-14);
            let h = 1e-5;
            assert!(((rigid.p(150.0 + h, t) - rigid.p(150.0 - h, t)) / (2.0 * h)).abs() < 1e-6);
        }
        // Soft reflects inverted, rigid upright: after the bounce the pulse centre is
        // at 2*150 - 340*0.8 = 28 m.
        assert!((soft.p(28.0, 0.8) + 10.0).abs() < 1e-9);
        assert!((rigid.p(28.0, 0.8) - 10.0).abs() < 1e-9);
        assert!((exact("absorbing").p(28.0, 0.8)).abs() < 1e-9);
    }

    #[test]
    fn two_rigid_walls_conserve_the_pulse() {
        let mut s = case("rigid").unwrap();
        s.boundary.left.kind = crate::scene::BoundaryKind::Rigid;
        s.domain.x_min = -60.0;
        s.numerics.t_end = 5.0;
        s.output.times = vec![5.0];
        let e = exact_of(&ValidScene::new(s, &Limits::default()).unwrap());
        // Both walls hold at late times, after many bounces.
        for t in [2.0, 4.9] {
            assert!(e.v(-60.0, t).abs() < 1e-13);
            assert!(e.v(150.0, t).abs() < 1e-13);
        }
        // Period of the round trip is 2L/c: the field repeats.
        let period = 2.0 * 210.0 / 340.0;
        for x in [-40.0, 0.0, 77.0, 149.0] {
            assert!((e.p(x, 0.3) - e.p(x, 0.3 + 3.0 * period)).abs() < 1e-9);
        }
    }

    /// A scene from a built-in case with fields changed.
    fn scene_with(name: &str, patch: serde_json::Value) -> ValidScene {
        let mut v = case(name).unwrap().to_value();
        // A wave given is the whole wave (as `--set wave=...`), not merged.
        if let Some(wave) = patch.get("wave") {
            v["wave"] = wave.clone();
        }
        crate::scene::merge(&mut v, &patch);
        ValidScene::new(
            crate::scene::Scene::from_value(v).unwrap(),
            &Limits::default(),
        )
        .unwrap()
    }

    /// Every shape with its own fields (widths a few metres, so 1e-4 m differences
    /// resolve it), in every direction.
    fn shapes() -> Vec<serde_json::Value> {
        use serde_json::json;
        let mut out = Vec::new();
        for wave in [
            json!({"kind": "gaussian-modulated"}),
            json!({"kind": "gaussian", "amplitude": 2.0, "half_width": 3.0}),
            json!({"kind": "packet", "amplitude": 1.5, "wavelength": 4.0, "cycles": 3.0}),
            json!({"kind": "ricker", "amplitude": 0.7, "peak_wavenumber": 0.8}),
        ] {
            for direction in ["right", "left", "standing"] {
                let mut w = wave.clone();
                w["direction"] = json!(direction);
                w["x0"] = json!(60.0);
                out.push(w);
            }
        }
        out
    }

    #[test]
    fn every_shape_starts_as_its_formula() {
        use std::f64::consts::{LN_2, PI};
        let z = 340.0;
        for wave in shapes() {
            let e = exact_of(&scene_with("pulse", serde_json::json!({ "wave": wave })));
            let xi: f64 = 1.3;
            let want = match wave["kind"].as_str().unwrap() {
                "gaussian-modulated" => {
                    2.0 * (3.0 + 2.0 * xi.cos()) * (-LN_2 / 200.0 * xi * xi).exp()
                }
                "gaussian" => 2.0 * (-LN_2 * xi * xi / 9.0).exp(),
                "packet" => {
                    1.5 * (2.0 * PI * xi / 4.0).sin() * (-4.0 * LN_2 * xi * xi / 144.0).exp()
                }
                "ricker" => {
                    let k2 = 0.64 * xi * xi;
                    0.7 * (1.0 - k2 / 2.0) * (-k2 / 4.0).exp()
                }
                other => panic!("{other}"),
            };
            let p = e.p(60.0 + xi, 0.0);
            assert!(
                (p - want).abs() < 1e-12 * want.abs().max(1.0),
                "{wave}: {p} vs {want}"
            );
            let v = e.v(60.0 + xi, 0.0);
            let v_want = match wave["direction"].as_str().unwrap() {
                "right" => want / z,
                "left" => -want / z,
                _ => 0.0,
            };
            assert!((v - v_want).abs() < 1e-15, "{wave}: v {v} vs {v_want}");
        }
        // Standing: two halves, one each way.
        let mut w = shapes()[5].clone();
        w["direction"] = serde_json::json!("standing");
        let e = exact_of(&scene_with("pulse", serde_json::json!({ "wave": w })));
        let g = scene_with(
            "pulse",
            serde_json::json!({"wave": {"kind": "gaussian", "amplitude": 2.0, "half_width": 3.0, "x0": 60.0}}),
        );
        let right = exact_of(&g);
        let t = 0.05;
        for x in [40.0, 43.0, 60.0, 77.0, 80.0] {
            let half = 0.5 * (right.p(x, t) + right.p(2.0 * 60.0 - x, t));
            assert!((e.p(x, t) - half).abs() < 1e-12, "{x}");
        }
    }

    /// dp/dt, dv/dx, dv/dt and dp/dx at `(x, t)` by central differences, 1e-4 m
    /// apart in space and as far as sound of speed `c` goes in time.
    fn differences(e: &Exact, x: f64, t: f64, c: f64) -> [f64; 4] {
        let h = 1e-4;
        let dt = h / c;
        [
            (e.p(x, t + dt) - e.p(x, t - dt)) / (2.0 * dt),
            (e.v(x + h, t) - e.v(x - h, t)) / (2.0 * h),
            (e.v(x, t + dt) - e.v(x, t - dt)) / (2.0 * dt),
            (e.p(x + h, t) - e.p(x - h, t)) / (2.0 * h),
        ]
    }

    #[test]
    fn every_shape_satisfies_the_wave_equations() {
        // dp/dt = -rho0 c0^2 dv/dx and dv/dt = -(1/rho0) dp/dx, by central
        // differences, in free field and between walls.
        let c2 = 340.0f64 * 340.0;
        for name in ["pulse", "soft", "rigid"] {
            for wave in shapes() {
                let e = exact_of(&scene_with(name, serde_json::json!({ "wave": wave })));
                for &(x, t) in &[(63.0, 0.01), (140.0, 0.25), (149.0, 0.3), (120.0, 0.33)] {
                    let [dpdt, dvdx, dvdt, dpdx] = differences(&e, x, t, 340.0);
                    let scale = e.amplitude();
                    assert!(
                        (dpdt + c2 * dvdx).abs() < 1e-5 * c2 * scale,
                        "{name} {wave} {x} {t}"
                    );
                    assert!((dvdt + dpdx).abs() < 1e-5 * scale, "{name} {wave} {x} {t}");
                }
            }
        }
    }

    #[test]
    fn every_shape_holds_the_wall_conditions() {
        for wave in shapes() {
            let soft = exact_of(&scene_with("soft", serde_json::json!({ "wave": wave })));
            let rigid = exact_of(&scene_with("rigid", serde_json::json!({ "wave": wave })));
            let scale = soft.amplitude();
            for t in [0.2, 0.25, 0.27, 0.3] {
                assert!(soft.p(150.0, t).abs() < 1e-12 * scale, "{wave} {t}");
                assert!(rigid.v(150.0, t).abs() < 1e-14 * scale, "{wave} {t}");
                let h = 1e-5;
                let dpdx = (rigid.p(150.0 + h, t) - rigid.p(150.0 - h, t)) / (2.0 * h);
                assert!(dpdx.abs() < 1e-6 * scale, "{wave} {t}");
            }
        }
    }

    /// A layered scene: a Gaussian pulse from x0 = 20 m crossing the `layers`.
    fn layered(layers: serde_json::Value, right: &str, t_end: f64) -> Exact {
        exact_of(&scene_with(
            "interface",
            serde_json::json!({
                "medium": {"layers": layers},
                "wave": {"kind": "gaussian", "amplitude": 1.0, "half_width": 1.0, "x0": 20.0},
                "boundary": {"right": {"kind": right}},
                "numerics": {"t_end": t_end},
                "output": {"times": [t_end]},
            }),
        ))
    }

    fn two_layers() -> serde_json::Value {
        serde_json::json!([{"x_start": 50.0, "c0": 680.0, "rho0": 2.0}])
    }

    fn three_layers() -> serde_json::Value {
        serde_json::json!([
            {"x_start": 40.0, "c0": 680.0, "rho0": 2.0},
            {"x_start": 60.0, "c0": 200.0, "rho0": 0.5},
        ])
    }

    #[test]
    fn an_interface_reflects_and_transmits_by_the_impedances() {
        let e = layered(two_layers(), "incident", 0.15);
        let (z1, z2): (f64, f64) = (340.0, 1360.0);
        let (r, t) = ((z2 - z1) / (z2 + z1), 2.0 * z2 / (z1 + z2));
        assert!((r - 0.6).abs() < 1e-15 && (t - 1.6).abs() < 1e-15);
        // The pulse reaches the interface at 30 / 340 s; 0.05 s later the reflected
        // peak is 17 m back, the transmitted one 34 m on, twice as wide.
        let t1 = 30.0 / 340.0 + 0.05;
        assert!((e.p(50.0 - 17.0, t1) - r).abs() < 1e-12);
        assert!((e.p(50.0 + 34.0, t1) - t).abs() < 1e-12);
        let half = e.p(50.0 + 34.0 + 2.0, t1) / t;
        assert!((half - 0.5).abs() < 1e-12, "stretched by c2/c1: {half}");
        // Each travels with v = +-p / Z of its layer.
        assert!((e.v(50.0 - 17.0, t1) + r / z1).abs() < 1e-15);
        assert!((e.v(50.0 + 34.0, t1) - t / z2).abs() < 1e-15);
    }

    /// p and v continuous at every interface, the wave equations with each
    /// layer's c0 and rho0 everywhere else, a rigid wall's v = 0: the rays are the
    /// exact solution, multiple reflections included.
    #[test]
    fn layered_solutions_hold_the_interface_and_wave_equations() {
        for (layers, bounds) in [
            (two_layers(), vec![50.0]),
            (three_layers(), vec![40.0, 60.0]),
        ] {
            let e = layered(layers.clone(), "rigid", 0.6);
            let media = |x: f64| {
                let j = bounds.iter().filter(|&&b| b <= x).count();
                let l = layers.as_array().unwrap();
                if j == 0 {
                    (340.0, 1.0)
                } else {
                    (
                        l[j - 1]["c0"].as_f64().unwrap(),
                        l[j - 1]["rho0"].as_f64().unwrap(),
                    )
                }
            };
            let eps = 1e-7;
            for i in 0..120 {
                let t = 0.005 * i as f64;
                for &b in &bounds {
                    let (pl, pr) = (e.p(b - eps, t), e.p(b + eps, t));
                    let (vl, vr) = (e.v(b - eps, t), e.v(b + eps, t));
                    assert!((pl - pr).abs() < 1e-6, "p jumps at {b}, t {t}: {pl} {pr}");
                    assert!((vl - vr).abs() < 1e-8, "v jumps at {b}, t {t}: {vl} {vr}");
                }
                assert!(e.v(100.0, t).abs() < 1e-15, "rigid wall at t {t}");
                for x in [10.0, 33.0, 45.5, 55.0, 71.0, 95.0] {
                    let (c, rho) = media(x);
                    let [dpdt, dvdx, dvdt, dpdx] = differences(&e, x, t, c);
                    assert!(
                        (dpdt + rho * c * c * dvdx).abs() < 1e-5 * rho * c * c,
                        "{x} {t}"
                    );
                    assert!((dvdt + dpdx / rho).abs() < 1e-5, "{x} {t}");
                }
            }
        }
    }

    #[test]
    fn the_rays_start_as_the_initial_wave_and_are_refused_past_their_bound() {
        let e = layered(three_layers(), "rigid", 0.3);
        let g = |x: f64| (-std::f64::consts::LN_2 * (x - 20.0) * (x - 20.0)).exp();
        for x in [15.0, 19.0, 20.0, 22.5, 45.0, 80.0] {
            assert!((e.p(x, 0.0) - g(x)).abs() < 1e-15, "{x}");
            assert!((e.v(x, 0.0) - g(x) / 340.0).abs() < 1e-15, "{x}");
        }
        // Between two rigid walls and two interfaces the waves double with every
        // crossing: a long run needs more than the solver sums.
        let mut v = case("interface").unwrap().to_value();
        v["wave"] = serde_json::json!({"kind": "gaussian", "half_width": 1.0, "x0": 20.0});
        crate::scene::merge(
            &mut v,
            &serde_json::json!({"medium": {"layers": three_layers()},
                "boundary": {"left": {"kind": "rigid"}, "right": {"kind": "rigid"}},
                "numerics": {"t_end": 5.0, "dx": 0.5}, "output": {"times": [5.0]}}),
        );
        let err = ValidScene::new(
            crate::scene::Scene::from_value(v).unwrap(),
            &Limits::default(),
        )
        .unwrap_err();
        assert_eq!(err.field, "medium.layers", "{err}");
    }

    /// A source of each signal at the left wall, a rigid right one at 50 m, with
    /// and without a layer from 30 m: `(signal, scene)`.
    fn source_scenes() -> Vec<(serde_json::Value, ValidScene)> {
        use serde_json::json;
        let mut out = Vec::new();
        for signal in [
            json!({"kind": "harmonic", "frequency": 100.0, "ramp": 1.5}),
            json!({"kind": "ricker", "frequency": 85.0}),
            json!({"kind": "gaussian", "half_width": 0.003}),
        ] {
            for layers in [
                json!([]),
                json!([{"x_start": 30.0, "c0": 680.0, "rho0": 2.0}]),
            ] {
                let scene = scene_with(
                    "source",
                    json!({"boundary": {"left": {"kind": "source", "signal": signal},
                                        "right": {"kind": "rigid"}},
                           "domain": {"x_max": 50.0}, "medium": {"layers": layers},
                           "numerics": {"t_end": 0.4}, "output": {"times": [0.4]}}),
                );
                out.push((signal.clone(), scene));
            }
        }
        out
    }

    /// A source's exact solution is the wave it launches: the signal at the wall,
    /// the wave equations everywhere, a rigid far wall's v = 0, its images; the
    /// same through an interface (rays).
    #[test]
    fn a_source_launches_its_signal() {
        for (signal, scene) in source_scenes() {
            let e = exact_of(&scene);
            let source = Source::of(&scene.scene().boundary.left.signal.unwrap());
            for i in 0..80 {
                let t = 0.005 * i as f64;
                assert!((e.p(0.0, t) - source.at(t)).abs() < 1e-12, "{signal} {t}");
                assert!(e.v(50.0, t).abs() < 1e-14, "{signal} {t}");
                for x in [3.0, 17.0, 41.0] {
                    let (c, rho) = scene.scene().medium.at(x);
                    let [dpdt, dvdx, dvdt, dpdx] = differences(&e, x, t, c);
                    let k = rho * c * c;
                    assert!((dpdt + k * dvdx).abs() < 1e-4 * k, "{signal} {x} {t}");
                    assert!((dvdt + dpdx / rho).abs() < 1e-4, "{signal} {x} {t}");
                }
            }
            // Before its front arrives the fluid is at rest.
            assert_eq!(e.p(40.0, 0.01), 0.0);
        }
    }

    /// `Exact::initial` is `Exact::of` at t = 0 to the bit (a zero's sign aside:
    /// `==`) over the particles and far beyond, for every shape and direction
    /// between two walls of each kind and a source, with fewer images once t_end
    /// is far; its free waves and amplitude are the same, and `source_terms`
    /// counts `source_images`.
    #[test]
    fn the_initial_field_is_the_exact_solutions_at_t_0() {
        use serde_json::json;
        let walls = [("rigid", "rigid"), ("soft", "rigid"), ("soft", "soft")];
        let mut scenes = Vec::new();
        for wave in shapes() {
            for (left, right) in walls {
                scenes.push(scene_with(
                    "pulse",
                    json!({"wave": wave, "domain": {"x_min": 0.0, "x_max": 120.0},
                           "boundary": {"left": {"kind": left}, "right": {"kind": right}},
                           "numerics": {"t_end": 8.0, "dx": 0.5}, "output": {"times": [8.0]}}),
                ));
            }
        }
        let uniform = source_scenes()
            .into_iter()
            .filter(|(_, s)| s.scene().medium.layers.is_empty());
        scenes.extend(uniform.map(|(_, s)| {
            let mut v = s.scene().to_value();
            v["numerics"]["t_end"] = json!(4.0);
            v["output"]["times"] = json!([4.0]);
            ValidScene::new(
                crate::scene::Scene::from_value(v).unwrap(),
                &Limits::default(),
            )
            .unwrap()
        }));
        let mut fewer = 0;
        for scene in &scenes {
            let s = scene.scene();
            let (of, initial) = (Exact::of(s), Exact::initial(s));
            assert_eq!(of.amplitude().to_bits(), initial.amplitude().to_bits());
            assert_eq!(of.free, initial.free);
            let count = |e: &Exact| e.parts.iter().map(|p| p.images.len()).sum::<usize>();
            if s.medium.layers.is_empty() {
                assert_eq!(count(&initial), initial_image_count(s));
                assert_eq!(count(&of), image_count(s, s.numerics.t_end));
            }
            fewer += usize::from(count(&initial) < count(&of));
            for (part, other) in of.parts.iter().zip(&initial.parts) {
                assert_eq!(part.terms, part.images.len());
                assert_eq!(part.terms, other.terms);
            }
            let (a, b) = (s.domain.x_min, s.domain.x_max);
            for i in 0..=4000 {
                // The domain and 20 m beyond either end (the virtual layers).
                let x = a - 20.0 + (b - a + 40.0) * i as f64 / 4000.0;
                let (p, v) = of.p_and_v(x, 0.0);
                let (q, w) = initial.p_and_v(x, 0.0);
                assert!(
                    p == q && v == w,
                    "{:?} at {x}: {p:e} {v:e} vs {q:e} {w:e}",
                    s.wave
                );
            }
        }
        // Every scene's t_end is past its horizon: each lists fewer.
        assert_eq!(fewer, scenes.len());
        for (_, scene) in source_scenes() {
            let s = scene.scene();
            for len in [0, 1, 2, 7] {
                for (left, right) in [("source", "rigid"), ("source", "absorbing")] {
                    let mut s = s.clone();
                    s.boundary.left.kind = serde_json::from_value(json!(left)).unwrap();
                    s.boundary.right.kind = serde_json::from_value(json!(right)).unwrap();
                    assert_eq!(
                        source_terms(&s, End::Left, len),
                        source_images(&s, End::Left, len).len()
                    );
                    for lengths in [[len, 0], [0, len], [len, 3]] {
                        assert_eq!(image_terms(&s, lengths), images_of(&s, lengths).len());
                    }
                }
            }
        }
    }
}
