//! The exact solution in space: the Gaussian pulse at rest spreads as a
//! spherical wave with the closed form of d'Alembert's for `r p` (Pierce,
//! "Acoustics", sec. 4.3): with `f` the initial profile (even in r),
//!
//! `p(r, t) = [(r - c0 t) f(|r - c0 t|) + (r + c0 t) f(r + c0 t)] / (2 r)`,
//!
//! and at the centre its limit `f(c0 t) + c0 t f'(c0 t)`. Walls add images (rigid:
//! same sign; soft: opposite), axis by axis (`super::images`).

use crate::scene::schema::{space_sides, BoundaryKind, Scene};

use super::images::{images_1d, Mirror};

/// `p0 = amplitude exp(-ln2 r^2 / half_width^2)`, at rest, in free space.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphericalPulse {
    /// Peak pressure at t = 0, Pa.
    pub amplitude: f64,
    /// Half width b, m.
    pub half_width: f64,
    /// Sound speed, m/s.
    pub c0: f64,
}

impl SphericalPulse {
    /// The initial profile `f(s)` and `g'(s)` for `g(s) = s f(s)`.
    fn f(&self, s: f64) -> (f64, f64) {
        let a = std::f64::consts::LN_2 / (self.half_width * self.half_width);
        let f = self.amplitude * (-a * s * s).exp();
        (f, f * (1.0 - 2.0 * a * s * s))
    }

    /// Below this radius (in half widths) the centre's limit is taken: the
    /// closed form's cancellation costs 1e-16 / r there, the limit's error is
    /// O(r^2), both below 1e-10.
    const CENTRE: f64 = 1e-5;

    /// `(p, dp/dr)` at distance `r` from the centre at time `t`.
    pub fn at(&self, r: f64, t: f64) -> (f64, f64) {
        let ct = self.c0 * t;
        if r < Self::CENTRE * self.half_width {
            return (self.f(ct).1, 0.0);
        }
        let ((fa, ga), (fb, gb)) = (self.f(r - ct), self.f(r + ct));
        let p = ((r - ct) * fa + (r + ct) * fb) / (2.0 * r);
        (p, (ga + gb) / (2.0 * r) - p / r)
    }

    /// The distance from the centre beyond which p is below 1e-19 of the
    /// amplitude at time t (eight half widths beyond the front).
    pub fn reach(&self, t: f64) -> f64 {
        self.c0 * t + 8.0 * self.half_width
    }
}

/// A 3D scene's pulse.
pub fn pulse_of(s: &Scene) -> SphericalPulse {
    SphericalPulse {
        amplitude: s.wave.amplitude(),
        half_width: s.wave.half_width(),
        c0: s.medium.c0,
    }
}

/// The walls of a 3D scene by axis, `[lo, hi]` each, `None` for a side that is
/// not a wall.
fn walls(s: &Scene) -> [[Option<(f64, Mirror)>; 2]; 3] {
    let d = &s.domain;
    let at = [d.x_min, d.x_max, d.y_min(), d.y_max(), d.z_min(), d.z_max()];
    let sides = space_sides(s);
    let wall = |k: usize| match sides[k].1.kind {
        BoundaryKind::Rigid => Some((at[k], Mirror::Rigid)),
        BoundaryKind::Soft => Some((at[k], Mirror::Soft)),
        _ => None,
    };
    std::array::from_fn(|a| [wall(2 * a), wall(2 * a + 1)])
}

fn centre(s: &Scene) -> [f64; 3] {
    [
        s.wave.x0,
        s.wave.y0.unwrap_or(0.0),
        s.wave.z0.unwrap_or(0.0),
    ]
}

/// Terms of a 3D scene's exact solution by `t_end`: the images within the
/// pulse's reach of the box (Euclidean, so a box's far corners of images drop).
/// Counted per axis first, so a pulse with millions of images is refused without
/// listing them.
pub(crate) fn image_count(s: &Scene, t_end: f64) -> usize {
    let axes = axis_images(s, t_end);
    let product = axes
        .iter()
        .map(Vec::len)
        .fold(1usize, |n, k| n.saturating_mul(k));
    if product > 1_000_000 {
        return product;
    }
    images(s, t_end).len()
}

/// Each axis's images within reach: `(position, sign, distance outside the
/// domain along the axis)`.
fn axis_images(s: &Scene, t_end: f64) -> [Vec<(f64, f64, f64)>; 3] {
    let reach = pulse_of(s).reach(t_end);
    let w = walls(s);
    let c = centre(s);
    let d = &s.domain;
    let span = [
        (d.x_min, d.x_max),
        (d.y_min(), d.y_max()),
        (d.z_min(), d.z_max()),
    ];
    std::array::from_fn(|a| {
        let (lo, hi) = span[a];
        images_1d(c[a], w[a][0], w[a][1], reach)
            .into_iter()
            .map(|(x, sign, _)| (x, sign, (lo - x).max(x - hi).max(0.0)))
            .collect()
    })
}

/// The images of the scene's pulse that reach the domain by `t_end`: `(centre,
/// sign)`, the pulse itself first.
pub fn images(s: &Scene, t_end: f64) -> Vec<([f64; 3], f64)> {
    let reach = pulse_of(s).reach(t_end);
    let axes = axis_images(s, t_end);
    let mut out = Vec::new();
    for &(x, sx, dx) in &axes[0] {
        for &(y, sy, dy) in &axes[1] {
            for &(z, sz, dz) in &axes[2] {
                if (dx * dx + dy * dy + dz * dz).sqrt() <= reach {
                    out.push(([x, y, z], sx * sy * sz));
                }
            }
        }
    }
    out
}

/// The exact field of a 3D scene: the pulse summed over its images.
#[derive(Debug, Clone)]
pub struct Field {
    /// The pulse.
    pub pulse: SphericalPulse,
    /// Its images `(centre, sign)`, the pulse itself first.
    pub images: Vec<([f64; 3], f64)>,
}

impl Field {
    /// The exact solution of a validated 3D scene up to its t_end.
    pub fn of(s: &Scene) -> Self {
        Self {
            pulse: pulse_of(s),
            images: images(s, s.numerics.t_end),
        }
    }

    /// What a run without an exact solution (`output.exact = false`) needs of
    /// it: the field at t = 0 only, [`Field::of`]'s there to the bit ([`Field::at`]
    /// sums the images within the pulse's reach at t, and these are every one
    /// within its reach at t = 0 of the box, in [`Field::of`]'s order).
    pub fn initial(s: &Scene) -> Self {
        Self {
            pulse: pulse_of(s),
            images: images(s, 0.0),
        }
    }

    /// The field a run of `s` sums: [`Field::of`], or with `output.exact =
    /// false` [`Field::initial`].
    pub fn for_run(s: &Scene) -> Self {
        if s.output.exact {
            Self::of(s)
        } else {
            Self::initial(s)
        }
    }

    /// `(p, dp/dr)` at `x`, time `t`: dp/dr the slope along the way the wave
    /// travels, radially out from each image's centre (the report's shift). An
    /// image farther than its reach adds below 1e-19 of the amplitude and is
    /// left out.
    pub fn at(&self, x: [f64; 3], t: f64) -> (f64, f64) {
        let reach = self.pulse.reach(t);
        let (mut p, mut slope) = (0.0, 0.0);
        for &(c, sign) in &self.images {
            let r = crate::kernel::distance([x[0] - c[0], x[1] - c[1], x[2] - c[2]]);
            if r > reach {
                continue;
            }
            let (pr, dr) = self.pulse.at(r, t);
            p += sign * pr;
            slope += sign * dr;
        }
        (p, slope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed form solves the wave equation: `(r p)_tt = c0^2 (r p)_rr`, by
    /// central differences away from the centre, and starts as the Gaussian at
    /// rest; at the centre it meets its limit.
    #[test]
    fn the_spherical_pulse_solves_the_wave_equation() {
        let pulse = SphericalPulse {
            amplitude: 1.3,
            half_width: 2.0,
            c0: 340.0,
        };
        let (h, k) = (1e-3, 1e-3 / 340.0);
        for &(r, t) in &[(0.7, 0.004), (3.0, 0.01), (5.5, 0.02), (1.9, 0.0061)] {
            let q = |r: f64, t: f64| r * pulse.at(r, t).0;
            let rr = (q(r + h, t) - 2.0 * q(r, t) + q(r - h, t)) / (h * h);
            let tt = (q(r, t + k) - 2.0 * q(r, t) + q(r, t - k)) / (k * k);
            let tt = tt / (340.0 * 340.0);
            assert!(
                (tt - rr).abs() < 1e-4 * rr.abs().max(1e-3),
                "r={r} t={t}: {tt} vs {rr}"
            );
            let (p, dr) = pulse.at(r, t);
            let fd = (pulse.at(r + 1e-6, t).0 - pulse.at(r - 1e-6, t).0) / 2e-6;
            assert!((dr - fd).abs() < 1e-6 * p.abs().max(1.0));
        }
        for r in [0.0, 0.5, 2.0] {
            let f0 = 1.3 * (-(std::f64::consts::LN_2) * r * r / 4.0).exp();
            assert!((pulse.at(r, 0.0).0 - f0).abs() < 1e-14);
            // Starting at rest: p is even in t.
            assert!((pulse.at(r, 1e-4).0 - pulse.at(r, -1e-4).0).abs() < 1e-12);
        }
        let t = 0.003;
        let near = pulse.at(1.001e-5 * 2.0, t).0;
        assert!((pulse.at(0.0, t).0 - near).abs() < 1e-9);
    }

    /// The pulse's `r p` travels out at c0: for c0 t >> b it is `g(r - c0 t) / 2`
    /// with `g(s) = s f(s)`, whose peak is at `s = b / sqrt(2 ln 2)`.
    #[test]
    fn the_outgoing_half_travels_at_c0() {
        let pulse = SphericalPulse {
            amplitude: 1.0,
            half_width: 0.5,
            c0: 340.0,
        };
        let t = 0.05;
        let peak = (0..20000)
            .map(|i| 16.0 + i as f64 * 1e-4)
            .max_by(|a, b| (a * pulse.at(*a, t).0).total_cmp(&(b * pulse.at(*b, t).0)))
            .unwrap();
        let want = 17.0 + 0.5 / (2.0 * std::f64::consts::LN_2).sqrt();
        assert!((peak - want).abs() < 2e-4, "peak at {peak}, not {want}");
    }

    /// `Field::initial` is `Field::of` at t = 0 to the bit over a box (the run
    /// evaluates it on the fluid, then images it beyond the walls), with fewer
    /// images once t_end is far.
    #[test]
    fn the_initial_field_is_the_exact_solutions_at_t_0() {
        use crate::scene::{case, resolve, Limits};
        use serde_json::json;
        let mut sets: Vec<(String, serde_json::Value)> = vec![
            ("numerics.dx".into(), json!(0.5)),
            ("numerics.t_end".into(), json!(0.03)),
            ("output.times".into(), json!([0.03])),
            ("wave.x0".into(), json!(1.0)),
            ("wave.half_width".into(), json!(1.0)),
            ("boundary.front".into(), json!({"kind": "soft"})),
        ];
        for k in ["x", "y", "z"] {
            sets.push((format!("domain.{k}_min"), json!(-4.0)));
            sets.push((format!("domain.{k}_max"), json!(3.0)));
        }
        let scene = resolve(
            case("pulse3d").unwrap().to_value(),
            &sets,
            &Limits::default(),
        )
        .unwrap();
        let s = scene.scene();
        let (of, initial) = (Field::of(s), Field::initial(s));
        assert!(initial.images.len() < of.images.len());
        assert_eq!(initial.images.len(), image_count(s, 0.0));
        for i in 0..=14 {
            for j in 0..=14 {
                for k in 0..=14 {
                    let x = [i, j, k].map(|n| -4.0 + 0.5 * n as f64);
                    let (p, q) = (of.at(x, 0.0), initial.at(x, 0.0));
                    assert!(p == q, "at {x:?}: {p:?} vs {q:?}");
                }
            }
        }
    }
}
