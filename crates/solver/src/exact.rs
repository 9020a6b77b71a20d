//! Exact solutions: the free travelling pulse of eq. 39 and, with walls, its images.
//!
//! A soft wall reflects with inverted sign, a rigid one with the same sign, an
//! absorbing or open end not at all. With walls at both ends the images form the
//! infinite reflection group of the interval; [`Exact`] enumerates the words of that
//! group whose image pulses can reach the domain by the requested time.

use crate::scene::{Direction, Scene, ValidScene};

/// Below this, exp(-ln2/200 s^2) is under 1e-40: nothing a double can tell from 0
/// next to a 10 Pa pulse. In units of k xi.
pub(crate) const ENVELOPE_REACH: f64 = 260.0;

/// Most wall images an exact solution may sum: each exact value costs this many
/// pulse evaluations, so a pulse much wider than the domain between two walls
/// (a tiny `wave.omega`) is refused rather than left to run for hours.
pub(crate) const MAX_IMAGES: usize = 1000;

/// Reflections in each of the two words of the reflection group (first at x_max,
/// first at x_min) that can reach the domain by `t_end`.
fn words(scene: &Scene, t_end: f64) -> [usize; 2] {
    let (a, b) = (scene.domain.x_min, scene.domain.x_max);
    let (ra, rb) = (
        scene.boundary.left.kind.reflection(),
        scene.boundary.right.kind.reflection(),
    );
    // Each reflection moves the image source by up to 2L further away; stop once it
    // is further than the pulse can travel plus its envelope.
    let l = b - a;
    let reach = ENVELOPE_REACH * scene.medium.c0 / scene.wave.omega;
    let x0 = scene.wave.x0;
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
    let [from_b, from_a] = words(scene, t_end);
    1usize.saturating_add(from_b).saturating_add(from_a)
}

/// The free wave of eq. 39 travelling in one direction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeWave {
    /// Wavenumber k = omega / c0, 1/m.
    pub k: f64,
    /// Speed of sound, m/s.
    pub c0: f64,
    /// Impedance rho0 c0, kg/(m^2 s).
    pub impedance: f64,
    /// Dimensionless amplitude factor.
    pub scale: f64,
    /// Centre at t = 0, m.
    pub x0: f64,
    /// +1 right-going, -1 left-going.
    pub dir: f64,
}

impl FreeWave {
    /// The scene's free wave.
    pub fn of(scene: &ValidScene) -> Self {
        let s = scene.scene();
        Self {
            k: s.wave.omega / s.medium.c0,
            c0: s.medium.c0,
            impedance: s.medium.rho0 * s.medium.c0,
            scale: s.wave.scale,
            x0: s.wave.x0,
            dir: match s.wave.direction {
                Direction::Right => 1.0,
                Direction::Left => -1.0,
            },
        }
    }

    /// Sound pressure of eq. 39, Pa.
    #[inline]
    pub fn p(&self, x: f64, t: f64) -> f64 {
        let s = self.k * (x - self.x0 - self.dir * self.c0 * t);
        self.scale
            * 2.0
            * self.k
            * self.k
            * (3.0 + 2.0 * s.cos())
            * (-std::f64::consts::LN_2 / 200.0 * s * s).exp()
    }

    /// Particle velocity, m/s: p / (rho0 c0) along the direction of travel.
    #[inline]
    pub fn v(&self, x: f64, t: f64) -> f64 {
        self.dir * self.p(x, t) / self.impedance
    }

    /// Half-width of the pulse's non-negligible envelope, m.
    pub fn reach(&self) -> f64 {
        ENVELOPE_REACH / self.k
    }
}

/// One image: the free wave evaluated at `sign * x + shift`, weighted by `coef`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Image {
    sign: f64,
    shift: f64,
    coef: f64,
}

/// The exact solution of a scene: free wave plus wall images.
#[derive(Debug, Clone, PartialEq)]
pub struct Exact {
    wave: FreeWave,
    images: Vec<Image>,
}

impl Exact {
    /// The exact solution of a scene, valid for `0 <= t <= t_end`.
    pub fn of(scene: &ValidScene) -> Self {
        let s = scene.scene();
        let wave = FreeWave::of(scene);
        let (a, b) = (s.domain.x_min, s.domain.x_max);
        let (ra, rb) = (
            s.boundary.left.kind.reflection(),
            s.boundary.right.kind.reflection(),
        );
        let mut images = vec![Image {
            sign: 1.0,
            shift: 0.0,
            coef: 1.0,
        }];
        // Words of the reflection group alternate R_a and R_b.
        let lengths = words(s, s.numerics.t_end);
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
        Self { wave, images }
    }

    /// The free wave this solution is built from.
    pub fn free_wave(&self) -> &FreeWave {
        &self.wave
    }

    /// Exact sound pressure, Pa.
    pub fn p(&self, x: f64, t: f64) -> f64 {
        self.images
            .iter()
            .map(|im| im.coef * self.wave.p(im.sign * x + im.shift, t))
            .sum()
    }

    /// Exact particle velocity, m/s (a mirrored image travels the other way).
    pub fn v(&self, x: f64, t: f64) -> f64 {
        self.images
            .iter()
            .map(|im| im.coef * im.sign * self.wave.v(im.sign * x + im.shift, t))
            .sum()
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
        assert_eq!(e.images.len(), 1);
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
}
