//! Exact solutions in the plane: the CAA workshop's Gaussian pulse in free field
//! (Tam & Webb 1993), its images about straight rigid or soft walls (a duct, a
//! rectangle), tabulated once per time in the distance to each image.
//!
//! With alpha = ln 2 / b^2, the pulse `p0 = A exp(-alpha r^2)`, `v0 = 0` spreads as
//! `p(r, t) = A / (2 alpha) int_0^inf exp(-xi^2 / (4 alpha)) cos(c0 xi t) J0(xi r) xi dxi`
//! and, from `rho0 dv/dt = -grad p`, the radial velocity is
//! `v_r(r, t) = A / (2 alpha rho0 c0) int_0^inf exp(-xi^2 / (4 alpha)) sin(c0 xi t) J1(xi r) xi dxi`.
//! The integrals are evaluated by composite Gauss-Legendre quadrature up to where
//! the Gaussian factor falls below 1e-17, with panels of about two radians of the
//! oscillating factors, so the quadrature error is far below the solver's.
//!
//! [`Field`] is a 2D scene's exact solution: that pulse with its images, or a
//! plane wave (the 1D shapes of `crate::exact` along a direction).

use crate::scene::schema::{plane_sides, BoundaryKind, Direction, Scene, WaveKind};

/// Gauss-Legendre nodes and weights on [-1, 1] with `n` points (Newton on the
/// Legendre polynomial from Tricomi's first guess).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            // P_n(x) and P_n'(x) by the three-term recurrence.
            let (mut p0, mut p1) = (1.0, x);
            for k in 2..=n {
                let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                p0 = p1;
                p1 = p2;
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let step = p1 / dp;
            x -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        out.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    out
}

/// Nodes per panel of the composite rule.
const NODES: usize = 8;

/// The free Gaussian pulse of the plane.
#[derive(Debug, Clone, PartialEq)]
pub struct GaussianPulse {
    /// Peak pressure at t = 0, Pa.
    pub amplitude: f64,
    /// Half width b, m: p0 falls to half the amplitude at r = b.
    pub half_width: f64,
    /// Speed of sound, m/s.
    pub c0: f64,
    /// Density at rest, kg/m^3.
    pub rho0: f64,
}

impl GaussianPulse {
    fn alpha(&self) -> f64 {
        std::f64::consts::LN_2 / (self.half_width * self.half_width)
    }

    /// `(p, v_r)` at distance `r` from the centre at time `t`, by quadrature.
    pub fn at(&self, r: f64, t: f64) -> (f64, f64) {
        if t == 0.0 {
            return (self.amplitude * (-self.alpha() * r * r).exp(), 0.0);
        }
        self.sum(&self.rule(self.panels(r, t), t), r)
    }

    /// exp(-xi^2 / (4 alpha)) < 1e-17 beyond it.
    fn xi_max(&self) -> f64 {
        (4.0 * self.alpha() * 39.2).sqrt()
    }

    /// Panels of the quadrature at `(r, t)`: enough for the oscillations of
    /// cos(c0 xi t) J0(xi r) over [0, xi_max].
    fn panels(&self, r: f64, t: f64) -> usize {
        let omega = self.c0 * t.abs() + r;
        ((self.xi_max() * omega / 2.0).ceil() as usize).max(8)
    }

    /// The quadrature's nodes over `panels` panels at time `t`, with the parts of
    /// the integrand that do not depend on r: `(xi, g cos(c0 xi t), g sin(c0 xi
    /// t))`, g the Gaussian's weight. Radii with the same panel count share them.
    fn rule(&self, panels: usize, t: f64) -> Rule {
        let alpha = self.alpha();
        let width = self.xi_max() / panels as f64;
        let gl = gauss_legendre(NODES);
        let mut nodes = Vec::with_capacity(panels * NODES);
        for k in 0..panels {
            let mid = (k as f64 + 0.5) * width;
            for &(x, w) in &gl {
                let xi = mid + 0.5 * width * x;
                let g = w * (-xi * xi / (4.0 * alpha)).exp() * xi;
                let (s, c) = (self.c0 * xi * t).sin_cos();
                nodes.push((xi, g * c, g * s));
            }
        }
        Rule { width, nodes }
    }

    /// `(p, v_r)` at `r` from a rule of this pulse's.
    fn sum(&self, rule: &Rule, r: f64) -> (f64, f64) {
        let (mut p, mut v) = (0.0, 0.0);
        for &(xi, gc, gs) in &rule.nodes {
            p += gc * libm::j0(xi * r);
            v += gs * libm::j1(xi * r);
        }
        let scale = 0.5 * rule.width * self.amplitude / (2.0 * self.alpha());
        (scale * p, scale * v / (self.rho0 * self.c0))
    }

    /// The distance beyond which p and v are below 1e-10 of the amplitude up to
    /// time t (the pulse's reach: its front plus six half widths).
    pub fn reach(&self, t: f64) -> f64 {
        self.c0 * t.abs() + 6.0 * self.half_width
    }
}

/// A composite Gauss-Legendre rule over [0, xi_max] for one panel count.
struct Rule {
    width: f64,
    nodes: Vec<(f64, f64, f64)>,
}

/// `(p, v_r)` of a pulse at one time, tabulated in r and read by cubic Lagrange
/// interpolation (fourth order: at the default spacing of b / 200 the
/// interpolation error is below 1e-9 of the amplitude, tested).
#[derive(Debug, Clone)]
pub struct RadialTable {
    dr: f64,
    p: Vec<f64>,
    v: Vec<f64>,
}

impl RadialTable {
    /// The pulse at time `t` on [0, r_max] at spacing `dr`. The radii are
    /// independent quadratures, shared over the caller's rayon pool: a 2D run's
    /// snapshot spends more here than in its steps (about 0.12 s at t 0.02 s on
    /// one core), and each value is the same on any number of threads.
    pub fn new(pulse: &GaussianPulse, t: f64, r_max: f64, dr: f64) -> Self {
        use rayon::prelude::*;
        let n = (r_max / dr).ceil() as usize + 4;
        if t == 0.0 {
            let (p, v) = (0..n).map(|i| pulse.at(i as f64 * dr, t)).unzip();
            return Self { dr, p, v };
        }
        // The panel count grows with r, one more every 2 / xi_max (about 40
        // radii at dr = b / 200): each run of radii with one count shares a
        // rule, whose exp and sin_cos are then paid once, not once a radius
        // (the same values: `GaussianPulse::at` sums the same rule). A rule
        // lives only while its run is summed.
        let panels = |i: usize| pulse.panels(i as f64 * dr, t);
        let mut runs = vec![0];
        runs.extend((1..n).filter(|&i| panels(i) != panels(i - 1)));
        runs.push(n);
        let values: Vec<Vec<(f64, f64)>> = runs
            .par_windows(2)
            .map(|w| {
                let rule = pulse.rule(panels(w[0]), t);
                (w[0]..w[1])
                    .map(|i| pulse.sum(&rule, i as f64 * dr))
                    .collect()
            })
            .collect();
        let (p, v) = values.into_iter().flatten().unzip();
        Self { dr, p, v }
    }

    /// `(p, v_r)` at r (zero beyond the table: the pulse has not reached there).
    pub fn at(&self, r: f64) -> (f64, f64) {
        let u = r / self.dr;
        let i = u.floor() as usize;
        if i + 2 >= self.p.len() {
            return (0.0, 0.0);
        }
        // Nodes i-1..=i+2, mirrored about r = 0 (p is even in r, v_r odd).
        let start = i as isize - 1;
        let s = u - start as f64;
        let w = [
            -(s - 1.0) * (s - 2.0) * (s - 3.0) / 6.0,
            s * (s - 2.0) * (s - 3.0) / 2.0,
            -s * (s - 1.0) * (s - 3.0) / 2.0,
            s * (s - 1.0) * (s - 2.0) / 6.0,
        ];
        let (mut p, mut v) = (0.0, 0.0);
        for (k, wk) in w.iter().enumerate() {
            let j = start + k as isize;
            let (pj, vj) = if j < 0 {
                (self.p[(-j) as usize], -self.v[(-j) as usize])
            } else {
                (self.p[j as usize], self.v[j as usize])
            };
            p += wk * pj;
            v += wk * vj;
        }
        (p, v)
    }
}

pub use crate::space::images::{images_1d, Mirror};

/// A 2D scene's exact solution: the radial pulse and its images about the walls,
/// or a plane wave (any 1D shape along `wave.direction_deg`).
#[derive(Debug, Clone)]
pub(crate) enum Field {
    /// `wave.kind = gaussian`: the CAA pulse, summed over its images `(x, y,
    /// sign)` (the pulse itself first); `terms` counts those of the exact
    /// solution by t_end ([`Field::initial`] may list fewer).
    Pulse {
        pulse: GaussianPulse,
        images: Vec<(f64, f64, f64)>,
        terms: usize,
    },
    /// The 1D free wave along the unit vector `dir`, its coordinate `s = x
    /// dir.0 + y dir.1`.
    Plane {
        wave: crate::exact::FreeWave,
        dir: (f64, f64),
    },
}

/// The distance beyond which the pulse is below 1e-19 of its amplitude by time t
/// (eight half widths beyond the front): images farther than this from the
/// domain are left out of the sum.
fn quiet_reach(pulse: &GaussianPulse, t: f64) -> f64 {
    pulse.c0 * t + 8.0 * pulse.half_width
}

/// The walls of a 2D scene as `[(x_min, left), (x_max, right), (y_min, bottom),
/// (y_max, top)]` image rules, `None` for a side that is not a wall.
fn walls(s: &Scene) -> [Option<(f64, Mirror)>; 4] {
    let d = &s.domain;
    let at = [d.x_min, d.x_max, d.y_min(), d.y_max()];
    let sides = plane_sides(s);
    std::array::from_fn(|k| match sides[k].1.kind {
        BoundaryKind::Rigid => Some((at[k], Mirror::Rigid)),
        BoundaryKind::Soft => Some((at[k], Mirror::Soft)),
        _ => None,
    })
}

fn pulse_of(s: &Scene) -> GaussianPulse {
    GaussianPulse {
        amplitude: s.wave.amplitude(),
        half_width: s.wave.half_width(),
        c0: s.medium.c0,
        rho0: s.medium.rho0,
    }
}

/// The images of the scene's pulse that reach the domain by `t_end`.
fn pulse_images(s: &Scene, t_end: f64) -> Vec<(f64, f64, f64)> {
    images_within(s, quiet_reach(&pulse_of(s), t_end))
}

/// Each axis's images of the scene's pulse within `reach` of the domain.
fn axis_images(s: &Scene, reach: f64) -> [Vec<(f64, f64, bool)>; 2] {
    let w = walls(s);
    [
        images_1d(s.wave.x0, w[0], w[1], reach),
        images_1d(s.wave.y0.unwrap_or(0.0), w[2], w[3], reach),
    ]
}

/// How far beyond the domain [`Field::initial`] keeps images: where the pulse
/// at t = 0, `A exp(-alpha r^2)`, is exactly 0 ([`crate::exact::ZERO_EXPONENT`])
/// from every stored particle (the virtual rows reach 2h and a spacing beyond
/// the walls), or the exact solution's reach by t_end where that is less.
fn initial_reach(s: &Scene) -> f64 {
    let pulse = pulse_of(s);
    let zero = (crate::exact::ZERO_EXPONENT / pulse.alpha()).sqrt();
    let rows = (2.0 * s.numerics.h_ratio + 1.0) * s.numerics.dx;
    (zero + rows).min(quiet_reach(&pulse, s.numerics.t_end))
}

/// The images of the scene's pulse within `reach` of the domain (along each
/// axis: their product), the pulse itself first. A smaller reach lists a
/// subsequence of a larger one's, in the same order.
fn images_within(s: &Scene, reach: f64) -> Vec<(f64, f64, f64)> {
    let [xs, ys] = axis_images(s, reach);
    let mut out = Vec::with_capacity(xs.len() * ys.len());
    for &(x, sx, _) in &xs {
        for &(y, sy, _) in &ys {
            out.push((x, y, sx * sy));
        }
    }
    out
}

/// Terms of a 2D scene's exact solution by `t_end` (1 for a plane wave).
pub(crate) fn image_count(s: &Scene, t_end: f64) -> usize {
    count_within(s, |pulse| quiet_reach(pulse, t_end))
}

/// Terms of [`Field::initial`] (1 for a plane wave): bounded whatever t_end.
pub(crate) fn initial_image_count(s: &Scene) -> usize {
    count_within(s, |_| initial_reach(s))
}

/// At least the images within `reach` of the domain, counted per axis first, so
/// that a pulse with millions of images is refused without listing them.
fn count_within(s: &Scene, reach: impl Fn(&GaussianPulse) -> f64) -> usize {
    if s.wave.kind != WaveKind::Gaussian {
        return 1;
    }
    let reach = reach(&pulse_of(s));
    let w = walls(s);
    let count = |c: f64, lo: Option<(f64, Mirror)>, hi: Option<(f64, Mirror)>, a: f64, b: f64| {
        match (lo, hi) {
            (Some(_), Some(_)) => ((b - a + 2.0 * reach) / (b - a)).ceil() as usize * 2 + 2,
            (None, None) => 1,
            _ => 2,
        }
        .max(if c.is_finite() { 1 } else { 0 })
    };
    let d = &s.domain;
    count(s.wave.x0, w[0], w[1], d.x_min, d.x_max).saturating_mul(count(
        s.wave.y0.unwrap_or(0.0),
        w[2],
        w[3],
        d.y_min(),
        d.y_max(),
    ))
}

impl Field {
    /// The exact solution of a validated 2D scene up to its t_end.
    pub(crate) fn of(s: &Scene) -> Self {
        if s.wave.kind == WaveKind::Gaussian {
            let images = pulse_images(s, s.numerics.t_end);
            return Field::Pulse {
                pulse: pulse_of(s),
                terms: images.len(),
                images,
            };
        }
        let a = s.wave.direction_deg.unwrap_or(0.0).to_radians();
        let dir = (a.cos(), a.sin());
        let shape =
            crate::exact::Shape::of(s, s.medium.c0).expect("a 2D scene has a wave (validated)");
        Field::Plane {
            wave: crate::exact::FreeWave {
                shape,
                c0: s.medium.c0,
                rho0: s.medium.rho0,
                impedance: s.medium.rho0 * s.medium.c0,
                x0: s.wave.x0 * dir.0 + s.wave.y0.unwrap_or(0.0) * dir.1,
                dir: if s.wave.direction == Direction::Left {
                    -1.0
                } else {
                    1.0
                },
                standing: s.wave.direction == Direction::Standing,
            },
            dir,
        }
    }

    /// What a run without an exact solution (`output.exact = false`) needs of
    /// it: the field at t = 0 only, [`Field::of`]'s there to the bit (the images
    /// it leaves out are exactly zero at every stored particle,
    /// [`initial_reach`]), with the same amplitude; its images are bounded
    /// whatever t_end. A plane wave is [`Field::of`]'s: it has no images, and an
    /// incident side carries it.
    pub(crate) fn initial(s: &Scene) -> Self {
        if s.wave.kind != WaveKind::Gaussian {
            return Field::of(s);
        }
        let pulse = pulse_of(s);
        // The exact solution's terms by t_end, for the amplitude: a product of
        // the axes' (no list of the pairs).
        let [xs, ys] = axis_images(s, quiet_reach(&pulse, s.numerics.t_end));
        Field::Pulse {
            images: images_within(s, initial_reach(s)),
            terms: xs.len().saturating_mul(ys.len()),
            pulse,
        }
    }

    /// The field a run of `s` sums: [`Field::of`], or with `output.exact =
    /// false` [`Field::initial`].
    pub(crate) fn for_run(s: &Scene) -> Self {
        if s.output.exact {
            Field::of(s)
        } else {
            Field::initial(s)
        }
    }

    /// The largest |p| the field reaches at t = 0 (the amplitude the blow-up watch
    /// measures against).
    pub(crate) fn amplitude(&self) -> f64 {
        match self {
            Field::Pulse { pulse, terms, .. } => pulse.amplitude * (*terms).min(4) as f64,
            Field::Plane { wave, .. } => wave.shape.peak(),
        }
    }

    /// p at one point `(x, y)`, time `t`: each image's pulse by its own
    /// quadrature (no table: probes and receivers ask for a few points at a
    /// time), those beyond the reach of a frame's table left out as there.
    pub(crate) fn p_at(&self, x: f64, y: f64, t: f64) -> f64 {
        match self {
            Field::Pulse { pulse, images, .. } => {
                let reach = quiet_reach(pulse, t);
                images
                    .iter()
                    .map(|&(cx, cy, sign)| {
                        let r = (x - cx).hypot(y - cy);
                        if t != 0.0 && r > reach {
                            0.0
                        } else {
                            sign * pulse.at(r, t).0
                        }
                    })
                    .sum()
            }
            Field::Plane { wave, dir } => wave.p(x * dir.0 + y * dir.1, t),
        }
    }

    /// The field at time `t` over points within `r_max` of every image's centre
    /// (a pulse is tabulated once in r for the frame).
    pub(crate) fn frame(&self, t: f64, r_max: f64) -> Frame<'_> {
        match self {
            Field::Pulse { pulse, images, .. } => {
                let table = (t != 0.0).then(|| {
                    let r = r_max.min(quiet_reach(pulse, t));
                    RadialTable::new(pulse, t, r, pulse.half_width / 200.0)
                });
                Frame::Pulse {
                    pulse,
                    images,
                    table,
                }
            }
            Field::Plane { wave, dir } => Frame::Plane { wave, dir: *dir, t },
        }
    }
}

/// The exact field at one time.
pub(crate) enum Frame<'a> {
    Pulse {
        pulse: &'a GaussianPulse,
        images: &'a [(f64, f64, f64)],
        /// `None` at t = 0, where the pulse is the Gaussian itself.
        table: Option<RadialTable>,
    },
    Plane {
        wave: &'a crate::exact::FreeWave,
        dir: (f64, f64),
        t: f64,
    },
}

impl Frame<'_> {
    /// `(p, v_x, v_y)` at `(x, y)`.
    pub(crate) fn at(&self, x: f64, y: f64) -> (f64, f64, f64) {
        match self {
            Frame::Pulse {
                pulse,
                images,
                table,
            } => {
                let (mut p, mut vx, mut vy) = (0.0, 0.0, 0.0);
                for &(cx, cy, sign) in *images {
                    let (ex, ey) = (x - cx, y - cy);
                    let r = ex.hypot(ey);
                    let (pr, vr) = match table {
                        Some(t) => t.at(r),
                        None => pulse.at(r, 0.0),
                    };
                    p += sign * pr;
                    if r > 0.0 {
                        vx += sign * vr * ex / r;
                        vy += sign * vr * ey / r;
                    }
                }
                (p, vx, vy)
            }
            Frame::Plane { wave, dir, t } => {
                let s = x * dir.0 + y * dir.1;
                let v = wave.v(s, *t);
                (wave.p(s, *t), v * dir.0, v * dir.1)
            }
        }
    }

    /// The slope of p along the way the wave travels at `(x, y)`: radially out
    /// from each image's centre, or along a plane wave's direction (what the
    /// report's signed shift is measured along), by central differences of `eps`.
    pub(crate) fn slope(&self, x: f64, y: f64, eps: f64) -> f64 {
        match self {
            Frame::Pulse {
                pulse,
                images,
                table,
            } => images
                .iter()
                .map(|&(cx, cy, sign)| {
                    let r = (x - cx).hypot(y - cy);
                    let p = |r: f64| match table {
                        Some(t) => t.at(r.abs()).0,
                        None => pulse.at(r.abs(), 0.0).0,
                    };
                    sign * (p(r + eps) - p(r - eps)) / (2.0 * eps)
                })
                .sum(),
            Frame::Plane { wave, dir, t } => {
                let s = x * dir.0 + y * dir.1;
                (wave.p(s + eps, *t) - wave.p(s - eps, *t)) / (2.0 * eps)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pulse() -> GaussianPulse {
        GaussianPulse {
            amplitude: 1.0,
            half_width: 2.0,
            c0: 340.0,
            rho0: 1.2,
        }
    }

    #[test]
    fn the_quadrature_gives_the_initial_pulse() {
        // The t = 0 shortcut aside, the quadrature at a tiny t is the Gaussian.
        let p = pulse();
        for r in [0.0, 0.7, 2.0, 5.0] {
            let (q, v) = p.at(r, 1e-12);
            let want = (-std::f64::consts::LN_2 * r * r / 4.0).exp();
            assert!((q - want).abs() < 1e-12, "r {r}: {q} against {want}");
            assert!(v.abs() < 1e-9);
        }
        assert!(
            (p.at(2.0, 0.0).0 - 0.5).abs() < 1e-15,
            "half the amplitude at r = b"
        );
    }

    #[test]
    fn it_satisfies_the_wave_equations() {
        // p_t = -rho0 c0^2 (v_r' + v_r / r), rho0 v_t = -p_r, by central
        // differences at a few points behind and on the front.
        let g = pulse();
        let (c2, rho0) = (g.c0 * g.c0, g.rho0);
        let (e, et) = (1e-3, 1e-3 / g.c0);
        for (r, t) in [(3.0, 0.01), (6.8, 0.02), (1.5, 0.015)] {
            let p = |r: f64, t: f64| g.at(r, t).0;
            let v = |r: f64, t: f64| g.at(r, t).1;
            let p_t = (p(r, t + et) - p(r, t - et)) / (2.0 * et);
            let div = (v(r + e, t) - v(r - e, t)) / (2.0 * e) + v(r, t) / r;
            let v_t = (v(r, t + et) - v(r, t - et)) / (2.0 * et);
            let p_r = (p(r + e, t) - p(r - e, t)) / (2.0 * e);
            let scale = p_r.abs().max(1e-3) * g.c0;
            assert!(
                (p_t + rho0 * c2 * div).abs() < 1e-4 * scale,
                "continuity at r {r}, t {t}"
            );
            assert!(
                (rho0 * v_t + p_r).abs() < 1e-4 * p_r.abs().max(1e-3),
                "momentum at r {r}, t {t}"
            );
        }
    }

    #[test]
    fn a_table_reads_the_pulse_to_a_billionth() {
        let g = pulse();
        let t = 0.02;
        let table = RadialTable::new(&g, t, 20.0, g.half_width / 200.0);
        for r in [0.0, 0.003, 1.234, 6.8, 9.87, 19.5] {
            let (p, v) = table.at(r);
            let (pe, ve) = g.at(r, t);
            assert!(
                (p - pe).abs() < 1e-9 && (v - ve).abs() < 1e-9,
                "r {r}: {p} {pe}"
            );
        }
        assert_eq!(table.at(25.0), (0.0, 0.0));
    }

    /// The table's nodes, whose radii share one rule per panel count, are
    /// `GaussianPulse::at` to the bit at every node, at t = 0 and later.
    #[test]
    fn a_table_node_is_the_pulse_to_the_bit() {
        let g = pulse();
        for t in [0.0, 0.004, 0.02] {
            let dr = g.half_width / 200.0;
            let table = RadialTable::new(&g, t, 20.0, dr);
            let mut runs = 1;
            for (i, (&p, &v)) in table.p.iter().zip(&table.v).enumerate() {
                let r = i as f64 * dr;
                let (pe, ve) = g.at(r, t);
                assert_eq!(
                    (p.to_bits(), v.to_bits()),
                    (pe.to_bits(), ve.to_bits()),
                    "t {t} r {r}"
                );
                runs += usize::from(i > 0 && t > 0.0 && g.panels(r, t) != g.panels(r - dr, t));
            }
            assert!(t == 0.0 || runs > 10, "t {t}: {runs} panel counts");
        }
    }

    #[test]
    fn images_between_two_walls_alternate_as_the_walls_say() {
        let far = 100.0;
        let (a, b) = (0.0, 10.0);
        let rigid = images_1d(3.0, Some((a, Mirror::Rigid)), Some((b, Mirror::Rigid)), far);
        let soft = images_1d(3.0, Some((a, Mirror::Soft)), Some((b, Mirror::Soft)), far);
        let mixed = images_1d(3.0, Some((a, Mirror::Rigid)), Some((b, Mirror::Soft)), far);
        let find = |set: &[(f64, f64, bool)], y: f64| {
            set.iter().find(|i| (i.0 - y).abs() < 1e-12).map(|i| i.1)
        };
        // The first images: -3 (about a), 17 (about b), 23 (about b then a).
        assert_eq!(
            (find(&rigid, -3.0), find(&rigid, 17.0), find(&rigid, 23.0)),
            (Some(1.0), Some(1.0), Some(1.0))
        );
        assert_eq!(
            (find(&soft, -3.0), find(&soft, 17.0), find(&soft, 23.0)),
            (Some(-1.0), Some(-1.0), Some(1.0))
        );
        assert_eq!(
            (find(&mixed, -3.0), find(&mixed, 17.0), find(&mixed, 23.0)),
            (Some(1.0), Some(-1.0), Some(-1.0))
        );
        // Out to the reach, each once.
        assert!(rigid.iter().all(|i| i.0 >= a - far && i.0 <= b + far));
        let mut ys: Vec<i64> = rigid.iter().map(|i| (i.0 * 1e6).round() as i64).collect();
        ys.sort_unstable();
        ys.dedup();
        assert_eq!(ys.len(), rigid.len());
        // 3 + 20k and -3 + 20k within [-100, 110]: k = -5..=5 and -4..=5.
        assert_eq!(rigid.len(), 21);
        // The wall condition: a rigid wall's images make p even about it.
        let p = |set: &[(f64, f64, bool)], y: f64| -> f64 {
            set.iter()
                .map(|(c, s, _)| s * (-(y - c) * (y - c)).exp())
                .sum()
        };
        assert!((p(&rigid, 0.5) - p(&rigid, -0.5)).abs() < 1e-12);
        assert!(p(&soft, 10.0).abs() < 1e-12, "p vanishes on a soft wall");
    }

    /// `Field::initial` is `Field::of` at t = 0 to the bit on a lattice and its
    /// virtual rows, between walls of each kind, with fewer images once t_end
    /// is far, and the same amplitude; `initial_image_count` bounds its count.
    #[test]
    fn the_initial_field_is_the_exact_solutions_at_t_0() {
        use crate::scene::{case, resolve, Limits};
        use serde_json::json;
        for (kind, half_width, t_end) in [
            ("rigid", 1.5, 0.16),
            ("soft", 1.0, 0.12),
            ("rigid", 0.5, 0.08),
        ] {
            let side = json!({ "kind": kind });
            let sets: Vec<(String, serde_json::Value)> = vec![
                ("domain.x_min".into(), json!(-8.0)),
                ("domain.x_max".into(), json!(8.0)),
                ("domain.y_min".into(), json!(-6.0)),
                ("domain.y_max".into(), json!(4.0)),
                ("wave.x0".into(), json!(1.3)),
                ("wave.y0".into(), json!(-0.7)),
                ("wave.half_width".into(), json!(half_width)),
                ("numerics.dx".into(), json!(0.5)),
                ("numerics.t_end".into(), json!(t_end)),
                ("output.times".into(), json!([t_end])),
                ("boundary.left".into(), side.clone()),
                ("boundary.right".into(), side.clone()),
                ("boundary.bottom".into(), json!({"kind": "rigid"})),
                ("boundary.top".into(), side),
            ];
            let scene = resolve(
                case("pulse2d").unwrap().to_value(),
                &sets,
                &Limits::default(),
            )
            .unwrap();
            let s = scene.scene();
            let (of, initial) = (Field::of(s), Field::initial(s));
            let images = |f: &Field| match f {
                Field::Pulse { images, .. } => images.len(),
                Field::Plane { .. } => 1,
            };
            assert!(images(&initial) < images(&of), "{kind} {half_width}");
            // The counts validation holds to are bounds of the lists.
            assert!(images(&of) <= image_count(s, t_end));
            assert!(images(&initial) <= initial_image_count(s));
            assert_eq!(of.amplitude().to_bits(), initial.amplitude().to_bits());
            let (a, b) = (of.frame(0.0, f64::INFINITY), initial.frame(0.0, 1.0));
            // The lattice and eight rows beyond each wall (h/dx 4 at most).
            for i in -8..=40 {
                for j in -8..=28 {
                    let (x, y) = (-8.0 + 0.5 * i as f64, -6.0 + 0.5 * j as f64);
                    let (p, q) = (a.at(x, y), b.at(x, y));
                    assert!(p == q, "{kind} {half_width} at ({x}, {y}): {p:?} vs {q:?}");
                }
            }
        }
    }
}
