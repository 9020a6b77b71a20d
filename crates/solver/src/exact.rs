//! Exact solutions: the free wave of the scene's shape (eq. 39, a Gaussian, a
//! sine packet, a Ricker wavelet; travelling, or standing as two halves) and,
//! with walls, its images.
//!
//! A soft wall reflects with inverted sign, a rigid one with the same sign, an
//! absorbing or open end not at all. With walls at both ends the images form the
//! infinite reflection group of the interval; [`Exact`] enumerates the words of that
//! group whose image pulses can reach the domain by the requested time. Images
//! are of the whole free wave, so they hold for every shape and direction.

use crate::scene::{Direction, Scene, ValidScene, WaveKind};

/// Below this, exp(-ln2/200 s^2) is under 1e-40: nothing a double can tell from 0
/// next to a 10 Pa pulse. In units of k xi.
pub(crate) const ENVELOPE_REACH: f64 = 260.0;

/// The other shapes' reach: where their Gaussian envelope `exp(-e)` has fallen to
/// `e = 50` (2e-22 of the peak, below the rounding of any field it is summed into).
const ENVELOPE_EXPONENT: f64 = 50.0;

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
        }
    }

    /// Half-width of the non-negligible part, m.
    pub fn reach(&self) -> f64 {
        match *self {
            Shape::GaussianModulated { k, .. } => ENVELOPE_REACH / k,
            Shape::Gaussian { alpha, .. } => (ENVELOPE_EXPONENT / alpha).sqrt(),
            Shape::Packet { beta, .. } => (ENVELOPE_EXPONENT / beta).sqrt(),
            Shape::Ricker { q, .. } => (ENVELOPE_EXPONENT / q).sqrt(),
        }
    }

    /// The largest |f|, Pa (an upper bound for the packet: its envelope's peak).
    pub fn peak(&self) -> f64 {
        match *self {
            Shape::GaussianModulated { .. } => self.at(0.0).abs(),
            Shape::Gaussian { amplitude, .. }
            | Shape::Packet { amplitude, .. }
            | Shape::Ricker { amplitude, .. } => amplitude.abs(),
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
    [len(rb, ra), len(ra, rb)]
}

/// Number of terms (the free wave and its wall images) in the exact solution of a
/// scene up to `t_end`, computed without building them.
pub(crate) fn image_count(scene: &Scene, t_end: f64) -> usize {
    if scene.wave.kind == WaveKind::None {
        return 0;
    }
    let [from_b, from_a] = words(scene, t_end, scene.wave.x0, pulse_reach(scene));
    1usize.saturating_add(from_b).saturating_add(from_a)
}

/// The free wave of a shape: travelling in one direction, or standing (two
/// halves, one each way).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeWave {
    /// The pulse.
    pub shape: Shape,
    /// Speed of sound, m/s.
    pub c0: f64,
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
    /// The scene's free wave (`None` for `wave.kind = none`).
    pub fn of(scene: &ValidScene) -> Option<Self> {
        let s = scene.scene();
        let shape = Shape::of(s, s.medium.c0)?;
        Some(Self {
            shape,
            c0: s.medium.c0,
            impedance: s.medium.rho0 * s.medium.c0,
            x0: s.wave.x0,
            dir: match s.wave.direction {
                Direction::Right | Direction::Standing => 1.0,
                Direction::Left => -1.0,
            },
            standing: s.wave.direction == Direction::Standing,
        })
    }

    /// Sound pressure, Pa.
    #[inline]
    pub fn p(&self, x: f64, t: f64) -> f64 {
        if self.standing {
            let xi = x - self.x0;
            let ct = self.c0 * t;
            0.5 * (self.shape.at(xi - ct) + self.shape.at(xi + ct))
        } else {
            self.shape.at(x - self.x0 - self.dir * self.c0 * t)
        }
    }

    /// Particle velocity, m/s: p / (rho0 c0) along the direction of travel (the
    /// standing wave's halves each carry their own).
    #[inline]
    pub fn v(&self, x: f64, t: f64) -> f64 {
        if self.standing {
            let xi = x - self.x0;
            let ct = self.c0 * t;
            0.5 * (self.shape.at(xi - ct) - self.shape.at(xi + ct)) / self.impedance
        } else {
            self.dir * self.p(x, t) / self.impedance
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
}

impl Free {
    /// Free sound pressure, Pa.
    #[inline]
    pub fn p(&self, x: f64, t: f64) -> f64 {
        match self.waves.as_slice() {
            [w] => w.p(x, t),
            waves => waves.iter().map(|w| w.p(x, t)).sum(),
        }
    }

    /// Free particle velocity, m/s.
    #[inline]
    pub fn v(&self, x: f64, t: f64) -> f64 {
        match self.waves.as_slice() {
            [w] => w.v(x, t),
            waves => waves.iter().map(|w| w.v(x, t)).sum(),
        }
    }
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
}

impl Part {
    fn p(&self, x: f64, t: f64) -> f64 {
        self.images
            .iter()
            .map(|im| im.coef * self.wave.p(im.sign * x + im.shift, t))
            .sum()
    }

    /// A mirrored image travels the other way.
    fn v(&self, x: f64, t: f64) -> f64 {
        self.images
            .iter()
            .map(|im| im.coef * im.sign * self.wave.v(im.sign * x + im.shift, t))
            .sum()
    }
}

/// The exact solution of a scene: free waves plus wall images.
#[derive(Debug, Clone, PartialEq)]
pub struct Exact {
    parts: Vec<Part>,
    free: Free,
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

impl Exact {
    /// The exact solution of a scene, valid for `0 <= t <= t_end`.
    pub fn of(scene: &ValidScene) -> Self {
        let s = scene.scene();
        let mut parts = Vec::new();
        if let Some(wave) = FreeWave::of(scene) {
            let lengths = words(s, s.numerics.t_end, s.wave.x0, pulse_reach(s));
            parts.push(Part {
                wave,
                images: images_of(s, lengths),
            });
        }
        let free = Free {
            waves: parts.iter().map(|p| p.wave).collect(),
        };
        Self { parts, free }
    }

    /// The free field the incident ends carry.
    pub fn free(&self) -> &Free {
        &self.free
    }

    /// Exact sound pressure, Pa.
    pub fn p(&self, x: f64, t: f64) -> f64 {
        match self.parts.as_slice() {
            [part] => part.p(x, t),
            parts => parts.iter().map(|part| part.p(x, t)).sum(),
        }
    }

    /// Exact particle velocity, m/s.
    pub fn v(&self, x: f64, t: f64) -> f64 {
        match self.parts.as_slice() {
            [part] => part.v(x, t),
            parts => parts.iter().map(|part| part.v(x, t)).sum(),
        }
    }

    /// The pulse amplitude the blow-up watch and the active region measure
    /// against, Pa: the largest free wave's peak.
    pub fn amplitude(&self) -> f64 {
        self.parts
            .iter()
            .map(|part| match part.wave.shape {
                // Eq. 39's peak as it was always taken: p at the centre at t = 0.
                Shape::GaussianModulated { .. } => part.wave.p(part.wave.x0, 0.0).abs(),
                shape => shape.peak(),
            })
            .fold(0.0, f64::max)
    }

    /// The free waves.
    pub(crate) fn waves(&self) -> impl Iterator<Item = &FreeWave> {
        self.parts.iter().map(|p| &p.wave)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{case, Limits, ValidScene};

    fn exact(name: &str) -> Exact {
        Exact::of(&ValidScene::new(case(name).unwrap(), &Limits::default()).unwrap())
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
        let e = Exact::of(&ValidScene::new(s, &Limits::default()).unwrap());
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
            let e = Exact::of(&scene_with("pulse", serde_json::json!({ "wave": wave })));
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
        let e = Exact::of(&scene_with("pulse", serde_json::json!({ "wave": w })));
        let g = scene_with(
            "pulse",
            serde_json::json!({"wave": {"kind": "gaussian", "amplitude": 2.0, "half_width": 3.0, "x0": 60.0}}),
        );
        let right = Exact::of(&g);
        let t = 0.05;
        for x in [40.0, 43.0, 60.0, 77.0, 80.0] {
            let half = 0.5 * (right.p(x, t) + right.p(2.0 * 60.0 - x, t));
            assert!((e.p(x, t) - half).abs() < 1e-12, "{x}");
        }
    }

    #[test]
    fn every_shape_satisfies_the_wave_equations() {
        // dp/dt = -rho0 c0^2 dv/dx and dv/dt = -(1/rho0) dp/dx, by central
        // differences, in free field and between walls.
        let (c2, h) = (340.0f64 * 340.0, 1e-4);
        for name in ["pulse", "soft", "rigid"] {
            for wave in shapes() {
                let e = Exact::of(&scene_with(name, serde_json::json!({ "wave": wave })));
                for &(x, t) in &[(63.0, 0.01), (140.0, 0.25), (149.0, 0.3), (120.0, 0.33)] {
                    let dt = h / 340.0;
                    let dpdt = (e.p(x, t + dt) - e.p(x, t - dt)) / (2.0 * dt);
                    let dvdx = (e.v(x + h, t) - e.v(x - h, t)) / (2.0 * h);
                    let dvdt = (e.v(x, t + dt) - e.v(x, t - dt)) / (2.0 * dt);
                    let dpdx = (e.p(x + h, t) - e.p(x - h, t)) / (2.0 * h);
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
            let soft = Exact::of(&scene_with("soft", serde_json::json!({ "wave": wave })));
            let rigid = Exact::of(&scene_with("rigid", serde_json::json!({ "wave": wave })));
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
}
