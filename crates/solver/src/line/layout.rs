//! The 1D particle layout and the operators over it.
//!
//! In 1D the particles are one sorted array, the fluid in the middle and `K`
//! layers of virtual particles beyond each end (`boundary`), so every operator is
//! a banded matrix over contiguous index windows (`operators`). [`Layout`] places
//! the particles (lattice, seeded jitter, virtual layers, volumes) and owns the
//! two ends; [`Operators`] is the pair of derivative operators a method uses,
//! built over that layout.
//!
//! The plane (`crate::plane`) and the lattice in any dimension (`crate::space`)
//! have layouts of their own; what they share with this one is the engine
//! (`crate::engine`: the loop, the blow-up watch, snapshots) and the report.

use std::ops::Range;

use super::boundary::{End, Side};
use crate::kernel::CubicSpline;
use crate::operators::{half_bandwidth, lattice_tolerance, Banded, Operator};
use crate::scene::{Kinematics, Method, ValidScene};

/// Lagrangian runs size the neighbour band for particles this much closer than dx
/// (a strain far beyond any linear-acoustic pulse; the drift check reports a run
/// that compresses further as diverged rather than silently dropping neighbours).
const LAGRANGIAN_SQUEEZE: f64 = 0.02;

/// Where the particles are and what they stand for.
pub(crate) struct Layout {
    /// All particles' positions, m: left virtual layers, fluid, right virtual
    /// layers, in order.
    pub(crate) x: Vec<f64>,
    /// Volumes `V_j`, m (per unit cross-section): dx, or for `cspm-adjoint` half
    /// the distance between the neighbours.
    pub(crate) vol: Vec<f64>,
    /// Index of the first fluid particle (= K, the virtual layers per end).
    pub(crate) first: usize,
    /// Stepped particles: the fluid and a `pml` end's layer.
    pub(crate) n: usize,
    /// The fluid's particles (the domain, layers excluded): what snapshots and
    /// energies read.
    pub(crate) region: Range<usize>,
    /// The ends' rules for the virtual particles, with the state they keep.
    pub(crate) left: End,
    pub(crate) right: End,
}

impl Layout {
    /// Places the particles of `scene` with room for `kernel`'s support, and
    /// returns the half bandwidth K the operators need.
    pub(super) fn new(scene: &ValidScene, kernel: &CubicSpline) -> (Self, usize) {
        let s = scene.scene();
        let dx = scene.dx();
        let lagrangian = s.numerics.kinematics == Kinematics::Lagrangian;
        // Jittered neighbours can be 2 * jitter * dx closer than dx.
        let squeeze = 2.0 * s.numerics.jitter + if lagrangian { LAGRANGIAN_SQUEEZE } else { 0.0 };
        let min_gap = dx * (1.0 - squeeze);
        let half = half_bandwidth(kernel.support(), min_gap);
        // A `pml` end's layer: rows beyond the end, stepped as the fluid's
        // (`crate::pml`), closed by a rigid end.
        let layer = [&s.boundary.left, &s.boundary.right].map(crate::pml::Layer::end_rows);
        let n = scene.particles() + layer[0] + layer[1];
        let first = half;
        let total = n + 2 * half;
        let x_lo = s.domain.x_min - layer[0] as f64 * dx;
        let mut x = vec![0.0; total];
        for i in 0..n {
            x[first + i] = x_lo + i as f64 * dx;
        }
        // The boundary particles sit on the walls exactly (dx divides the domain).
        x[first + layer[0]] = s.domain.x_min;
        x[first + n - 1 - layer[1]] = s.domain.x_max;
        x[first + n - 1] = s.domain.x_max + layer[1] as f64 * dx;
        if s.numerics.jitter > 0.0 {
            use rand_core::{Rng, SeedableRng};
            let mut rng = rand_xorshift::XorShiftRng::seed_from_u64(s.numerics.seed);
            for xi in &mut x[first + 1..first + n - 1] {
                // 53 random bits to a uniform number in [-1, 1).
                let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
                *xi += s.numerics.jitter * dx * u;
            }
        }
        let closing = |b: &crate::scene::Boundary, at: f64| {
            (b.kind == crate::scene::BoundaryKind::Pml).then_some(at)
        };
        let left = End::new(Side::Left, &s.boundary.left, scene, first, half)
            .closing(closing(&s.boundary.left, x_lo));
        let right = End::new(Side::Right, &s.boundary.right, scene, first + n - 1, half)
            .closing(closing(&s.boundary.right, x[first + n - 1]));
        left.place_lattice(&mut x, dx);
        right.place_lattice(&mut x, dx);
        let mut layout = Self {
            x,
            vol: vec![dx; total],
            first,
            n,
            region: first + layer[0]..first + n - layer[1],
            left,
            right,
        };
        layout.mirror();
        if s.numerics.method == Method::CspmAdjoint {
            // The adjoint is a consistent derivative only with the particles' own
            // volumes: half the distance between their neighbours.
            let Self { x, vol, .. } = &mut layout;
            for j in 1..total - 1 {
                vol[j] = 0.5 * (x[j + 1] - x[j - 1]);
            }
        }
        (layout, half)
    }

    /// Particle indices of the fluid.
    pub(crate) fn fluid(&self) -> Range<usize> {
        self.first..self.first + self.n
    }

    /// Image ends: their virtual particles' positions follow the fluid's.
    pub(super) fn mirror(&mut self) {
        if self.left.mirrors() {
            self.left.mirror_positions(&mut self.x);
        }
        if self.right.mirrors() {
            self.right.mirror_positions(&mut self.x);
        }
    }

    /// `(sum_i p_i^2, sum_i (p_{i+1} - 2 p_i + p_{i-1})^2)` over the fluid particles
    /// (the second differences reach one particle beyond the ends): the blow-up
    /// watch's measure of grid-scale content.
    pub(super) fn roughness(&self, p: &[f64]) -> (f64, f64) {
        let fl = self.region.clone();
        let p = &p[fl.start - 1..fl.end + 1];
        let square: f64 = p[1..p.len() - 1].iter().map(|p| p * p).sum();
        let rough: f64 = p
            .windows(3)
            .map(|w| {
                let d = w[2] - 2.0 * w[1] + w[0];
                d * d
            })
            .sum();
        (square, rough)
    }
}

/// The pressure-gradient and velocity-divergence operators of a method, over the
/// fluid rows. Which matrices a method has is its variant, so no operator is ever
/// missing where one is read.
pub(crate) enum Operators {
    /// CSPM (eq. 29): one matrix serves both.
    Cspm(Banded),
    /// SPH's gradient (eq. 19) and divergence (eq. 17, sign corrected),
    /// linearised. `sph-printed`'s step builds its own operator (`printed`); these
    /// serve the active region's reach and the checks of the shared loop.
    Sph {
        /// Pressure gradient.
        grad: Banded,
        /// Velocity divergence.
        div: Banded,
    },
    /// `cspm-adjoint`: the CSPM gradient and its negative adjoint.
    Adjoint {
        /// Pressure gradient (CSPM).
        grad: Banded,
        /// Velocity divergence, `D_ij = -(V_j/V_i) G_ji`.
        div: Banded,
    },
}

impl Operators {
    /// `method`'s operators over `layout` with half bandwidth `half`; with
    /// `uniform`, switched to constant stencils where every row is equal.
    pub(super) fn new(
        method: Method,
        kernel: &CubicSpline,
        layout: &Layout,
        half: usize,
        uniform: bool,
    ) -> Self {
        let zeros = || Banded::zeros(half, layout.first, layout.n);
        let mut ops = match method {
            // The full 2x2 matrix is the 1x1 one on a line (refused in 1D scenes).
            Method::Cspm | Method::CspmFull | Method::CspmStable => Self::Cspm(zeros()),
            Method::Sph | Method::SphPrinted => Self::Sph {
                grad: zeros(),
                div: zeros(),
            },
            Method::CspmAdjoint => Self::Adjoint {
                grad: zeros(),
                div: zeros(),
            },
        };
        ops.rebuild(kernel, &layout.x, &layout.vol, 0..layout.n);
        if uniform {
            // Rounding of the positions, not the method, sets how alike the rows are.
            let x_max = layout.x.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let dx = layout.x[layout.first + 1] - layout.x[layout.first];
            let tol = lattice_tolerance(x_max, dx);
            for m in ops.each_mut() {
                m.detect_uniform_within(tol);
            }
        }
        ops
    }

    /// The pressure gradient G.
    pub(crate) fn grad(&self) -> &Banded {
        match self {
            Self::Cspm(g) | Self::Sph { grad: g, .. } | Self::Adjoint { grad: g, .. } => g,
        }
    }

    /// The velocity divergence D.
    pub(crate) fn div(&self) -> &Banded {
        match self {
            Self::Cspm(d) | Self::Sph { div: d, .. } | Self::Adjoint { div: d, .. } => d,
        }
    }

    /// Half bandwidth K.
    pub(crate) fn half(&self) -> usize {
        self.grad().half()
    }

    /// Each distinct matrix once.
    #[cfg(test)]
    pub(super) fn each(&self) -> impl Iterator<Item = &Banded> {
        match self {
            Self::Cspm(g) => [Some(g), None],
            Self::Sph { grad, div } | Self::Adjoint { grad, div } => [Some(grad), Some(div)],
        }
        .into_iter()
        .flatten()
    }

    fn each_mut(&mut self) -> impl Iterator<Item = &mut Banded> {
        match self {
            Self::Cspm(g) => [Some(g), None],
            Self::Sph { grad, div } | Self::Adjoint { grad, div } => [Some(grad), Some(div)],
        }
        .into_iter()
        .flatten()
    }

    /// Rebuilds `rows` from the positions `x` and volumes `vol`.
    pub(super) fn rebuild(
        &mut self,
        kernel: &CubicSpline,
        x: &[f64],
        vol: &[f64],
        rows: Range<usize>,
    ) {
        match self {
            Self::Cspm(g) => g.build(Operator::Cspm, kernel, x, vol, rows),
            Self::Adjoint { grad, div } => {
                grad.build(Operator::Cspm, kernel, x, vol, rows.clone());
                // Row i of the adjoint reads rows i-K..=i+K of the gradient.
                let k = grad.half();
                let wider = rows.start.saturating_sub(k)..(rows.end + k).min(grad.rows());
                div.build_negative_adjoint(grad, vol, wider);
            }
            Self::Sph { grad, div } => {
                grad.build(Operator::SphGradient, kernel, x, vol, rows.clone());
                div.build(Operator::SphDivergence, kernel, x, vol, rows);
            }
        }
    }

    /// Sets row `i` of every matrix to the antisymmetric stencil `c` (`c_1..=c_K`).
    pub(super) fn set_row(&mut self, i: usize, c: &[f64]) {
        for m in self.each_mut() {
            m.set_row(i, c);
        }
    }

    /// The operator whose antisymmetric rows both matrices share on a lattice, or
    /// None for the adjoint: its rows depend on its neighbours' gradient rows and
    /// on volumes, so it keeps per-row weights everywhere.
    pub(super) fn odd_operator(&self) -> Option<Operator> {
        match self {
            Self::Cspm(_) => Some(Operator::Cspm),
            Self::Sph { .. } => Some(Operator::SphGradient),
            Self::Adjoint { .. } => None,
        }
    }

    /// Whether a row may take symmetric offsets off the lattice (`RowKind::Odd`):
    /// CSPM's rows sum to zero whatever the offsets, SPH's do not (see
    /// `RowKind::Odd`).
    pub(super) fn takes_odd_rows(&self) -> bool {
        matches!(self, Self::Cspm(_))
    }
}
