//! The 2D run: the lattice with its virtual rows, the sides' rules by field, the
//! derivative operators (the lattice's constant stencil, or per-row weights on
//! jittered particles), and the staggered leap-frog on (p, v_x, v_y), driven by
//! `run`'s shared loop ([`crate::engine::drive`]: the blow-up watch, the caller's
//! hooks, the snapshots) through its `State` and `Stepper` traits.
//!
//! Time levels as in 1D (`run` module doc): p at whole steps, v at half steps
//! after a half kick; `p^{n+1} = p^n - dt rho0 c0^2 (D_x v_x + D_y v_y)^{n+1/2}`,
//! `v^{n+3/2} = v^{n+1/2} - dt / rho0 G p^{n+1}`. After each field's update the
//! sides set its virtual rows: images (soft and rigid), the exact wave (incident)
//! or first-order Mur (absorbing), left and right over the fluid's rows first,
//! then bottom and top over every column, so a corner takes the double image.
//!
//! A `pml` side adds its perfectly matched layer's rows to the lattice
//! (`layers`): stepped with the fluid's stencil, each row's layer particles
//! then damped by the split field, the layer closed by a rigid side (images).
//! What a run reports (snapshots, energies, `particles`) is the domain's fluid
//! (`Plane::region`), never a layer's.

use std::ops::Range;

use rayon::prelude::*;

mod fused;
mod layers;

use crate::engine::{
    drive, lattice_weights, max_abs, Control, Drifted, Look, Monitor, RunOutput, Sampled, Snapshot,
    State, Stepper,
};
use crate::kernel::CubicSpline;
use crate::metrics::{l_error, m_error, shift};
use crate::scene::{BoundaryKind, BoundaryVariant, Method, ValidScene};

use super::exact::{Field, Mirror};
use super::lattice::{mirror_line, Lattice};
use super::operators::{CellList, Cloud, Derivative, Pairs, Weights};
use super::stable;
use crate::operators::lattice_tolerance;

/// Fluid particles from which a step is split over the caller's rayon pool, by
/// lattice rows. `benches/plane.py` on this project's 2-core AVX2 EPYC host, from
/// the runs' own solve times, finds two threads 10 % faster or more from 1,681
/// particles at h/dx 1.0 and 1.45 (16-30 % there), and level at 441, in two
/// sessions with the fused step and the paired stencil (BENCHMARKS.md "2D: the
/// lattice stencil in opposite pairs"); the two-pass step had it from 19,881.
/// It only decides the split: the results are the same either way.
const PARALLEL_MIN_FLUID: usize = 1_600;

/// Weights below this fraction of a stencil's largest are its exact zeros (a
/// lattice's cancelled moments, 1e-17 of the rest) and are not stored.
const ZERO_WEIGHT: f64 = 1e-14;

/// What a side's virtual rows hold.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Rule {
    /// Images of the fluid about the wall row.
    Image(Mirror),
    /// The exact wave (a plane wave's incident side, variant `exact`).
    Exact,
    /// First-order Mur, outward row by row, on the field less the incoming wave
    /// (`incoming`: an incident side's default, variant `mur`, as in 1D) or on
    /// the field itself (absorbing).
    Mur { incoming: bool },
}

/// One side: its rule and its lines, each `2 pad + 1` particle indices across
/// the wall from the innermost fluid row (`line[0]`) through the wall row
/// (`line[pad]`) to the outermost virtual one (`line[2 pad]`).
struct Side {
    rule: Rule,
    lines: Vec<usize>,
    /// The lines along the fluid (all without layers). Where an incident side
    /// runs along a perfectly matched layer the wave there is the layer's:
    /// its lines carry the free wave times its decay in the continuum's layer
    /// (`layers::Layers::decay`), so no undamped wave is fed in along it.
    open: Range<usize>,
}

/// What a side's rule keeps from step to step, by field (p, v_x, v_y), a line's
/// `2 pad + 1` values after another's; empty where the rule keeps nothing.
#[derive(Default)]
struct SideState {
    /// Mur: the lines' values before the field's last update, less the incoming
    /// wave.
    old: [Vec<f64>; 3],
    /// Mur with an incoming wave: that wave at the lines' points at the time the
    /// field was last set.
    inc: [Vec<f64>; 3],
}

impl SideState {
    fn of(side: &Side) -> Self {
        let n = side.lines.len();
        let (old, inc) = match side.rule {
            Rule::Mur { incoming } => (n, if incoming { n } else { 0 }),
            _ => (0, 0),
        };
        Self {
            old: std::array::from_fn(|_| vec![0.0; old]),
            inc: std::array::from_fn(|_| vec![0.0; inc]),
        }
    }

    /// Lines `lines`' share (`width` values a line).
    fn lines(&mut self, lines: Range<usize>, width: usize) -> LineState<'_> {
        let run = lines.start * width..lines.end * width;
        let [o0, o1, o2] = &mut self.old;
        let [i0, i1, i2] = &mut self.inc;
        LineState {
            old: [cut(o0, &run), cut(o1, &run), cut(o2, &run)],
            inc: [cut(i0, &run), cut(i1, &run), cut(i2, &run)],
        }
    }
}

/// Elements `run` of a side's state `v`, or `v` itself when the rule keeps
/// none.
fn cut<'v>(v: &'v mut [f64], run: &Range<usize>) -> &'v mut [f64] {
    if v.is_empty() {
        v
    } else {
        &mut v[run.clone()]
    }
}

/// A run of lines' share of a [`SideState`], by field.
struct LineState<'s> {
    old: [&'s mut [f64]; 3],
    inc: [&'s mut [f64]; 3],
}

/// The field a side rule reads and sets: p, or (v_x, v_y); element 0 is
/// particle `off`.
enum Fields<'f> {
    P(&'f mut [f64]),
    V(&'f mut [f64], &'f mut [f64]),
}

impl<'f> Fields<'f> {
    fn of(part: Part, p: &'f mut [f64], vx: &'f mut [f64], vy: &'f mut [f64]) -> Self {
        match part {
            Part::P => Fields::P(p),
            Part::V => Fields::V(vx, vy),
        }
    }

    /// `(field number, values)`: 0 for p, 1 and 2 for v_x and v_y.
    fn each(&mut self) -> impl Iterator<Item = (usize, &mut [f64])> {
        let (a, b) = match self {
            Fields::P(p) => (&mut **p, None),
            Fields::V(vx, vy) => (&mut **vx, Some(&mut **vy)),
        };
        let first = if b.is_some() { 1 } else { 0 };
        std::iter::once((first, a)).chain(b.map(|b| (2, b)))
    }
}

/// Keeps lines `lines` of `side`'s values of `fields` (element 0: particle
/// `off`; `st` the state of those lines), less the incoming wave, for Mur's
/// next update.
fn remember_lines(
    side: &Side,
    st: &mut LineState,
    lines: Range<usize>,
    width: usize,
    fields: &mut Fields,
    off: usize,
) {
    if !matches!(side.rule, Rule::Mur { .. }) {
        return;
    }
    let points = &side.lines[lines.start * width..lines.end * width];
    for (kf, f) in fields.each() {
        let inc = &*st.inc[kf];
        for (j, (old, &i)) in st.old[kf].iter_mut().zip(points).enumerate() {
            *old = f[i - off] - inc.get(j).copied().unwrap_or(0.0);
        }
    }
}

/// The most particles a side's line holds, `2 pad + 1`: h/dx is at most 4
/// (scene validation), so the support 2h reaches `pad` = 8 rows.
const MAX_WIDTH: usize = 17;

/// What a side's lines are set from at one update, besides the fields.
struct Update<'a> {
    /// The exact wave at the time the field is set (incident sides).
    frame: Option<&'a super::exact::Frame<'a>>,
    /// The time the field advanced by, `None` at t = 0 (Mur sides keep the
    /// initial field).
    step: Option<f64>,
}

/// The derivatives: one constant stencil per component on an undisturbed
/// lattice, else per-row weights over the fluid rows.
enum Ops {
    /// Opposite neighbours in pairs (`operators::Pairs`): each pair costs one
    /// difference and, per sum, one multiply and one add, where the two terms
    /// cost two of each (56 operations a particle-step at h/dx 1.0 became 34).
    Uniform {
        grad: GradPairs,
        /// `(o, w)` of the divergence's x and y parts: `sum w (v[i + o] - v[i - o])`.
        div: [Vec<(usize, f64)>; 2],
    },
    Rows {
        grad: Weights,
        /// `None`: the gradient's weights serve (cspm, cspm-full).
        div: Option<Weights>,
    },
}

/// The gradient's pairs `(o, w)`, `sum w (p[i + o] - p[i - o])`, by the sums
/// they feed: where both weights are nonzero one difference of p serves both.
/// A sum takes `both`'s terms, then its own.
#[derive(Debug, Clone, PartialEq)]
struct GradPairs {
    both: Vec<(usize, f64, f64)>,
    x: Vec<(usize, f64)>,
    y: Vec<(usize, f64)>,
}

impl GradPairs {
    /// Sorts the pairs, dropping weights below [`ZERO_WEIGHT`] of the largest.
    fn of(pairs: &Pairs) -> Self {
        let scale = pairs
            .wx
            .iter()
            .chain(&pairs.wy)
            .fold(0.0f64, |m, w| m.max(w.abs()));
        let zero = |w: f64| w.abs() <= ZERO_WEIGHT * scale;
        let mut out = Self {
            both: Vec::new(),
            x: Vec::new(),
            y: Vec::new(),
        };
        for ((&o, &wx), &wy) in pairs.offsets.iter().zip(&pairs.wx).zip(&pairs.wy) {
            let o = o as usize;
            match (zero(wx), zero(wy)) {
                (false, false) => out.both.push((o, wx, wy)),
                (false, true) => out.x.push((o, wx)),
                (true, false) => out.y.push((o, wy)),
                (true, true) => {}
            }
        }
        out
    }
}

impl Ops {
    /// The scratch a row of `len` sums needs: only the per-row weights sum into
    /// one before adding.
    fn scratch(&self, len: usize) -> usize {
        match self {
            Ops::Uniform { .. } => 0,
            Ops::Rows { .. } => len,
        }
    }
}

/// The state of a 2D run.
pub(crate) struct Plane {
    /// The stepped lattice: the fluid and the perfectly matched layers beyond
    /// its `pml` sides.
    lat: Lattice,
    cloud: Cloud,
    /// The stepped particles (fluid and layers), row by row.
    fluid: Vec<usize>,
    /// The fluid particles (the scene's domain, layers excluded), row by row:
    /// what snapshots, energies and reports read.
    region: Vec<usize>,
    /// The perfectly matched layers, `None` without a `pml` side.
    layers: Option<layers::Layers>,
    /// p's x part on the layers' particles (`layers`), empty without.
    px: Vec<f64>,
    sides: [Side; 4],
    /// What the sides keep from step to step.
    state: [SideState; 4],
    ops: Ops,
    field: Field,
    /// Sound pressure and velocity of every particle, Pa and m/s.
    p: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    rho0: f64,
    /// Bulk modulus rho0 c0^2, Pa.
    k: f64,
    c0: f64,
    dt: f64,
    /// What every exact frame must cover: the farthest particle from an image's
    /// centre, m.
    r_max: f64,
    parallel: bool,
    /// Each fluid particle's share of its cell inside the domain (`region`'s
    /// order): 1, a half on a wall row, a quarter in a wall corner.
    weight: Vec<f64>,
    /// Scratch of one lattice row.
    scratch: Vec<f64>,
    /// The cloud's own Courant limit, where the lattice's does not hold
    /// (cspm-stable on a disordered cloud).
    cfl_limit: Option<f64>,
}

/// The two velocity components at one time level.
pub(crate) struct Velocity {
    vx: Vec<f64>,
    vy: Vec<f64>,
}

impl Plane {
    fn new(scene: &ValidScene, parallel_from: usize) -> Self {
        let s = scene.scene();
        let grid = scene.plane().expect("a 2D scene");
        let dx = scene.dx();
        let h = scene.h();
        let kernel = CubicSpline::plane(h);
        let pad = (kernel.support() / dx).ceil() as usize;
        assert!(
            2 * pad < MAX_WIDTH,
            "h/dx {} past validation's bound",
            h / dx
        );
        // A `pml` side's layer: rows of particles beyond the side, stepped as
        // the fluid's.
        let [tl, tr, tb, tt] =
            crate::scene::schema::plane_sides(s).map(|(_, b)| crate::pml::Layer::rows(&b));
        let lat = Lattice {
            nx: grid.nx + tl + tr,
            ny: grid.ny + tb + tt,
            pad,
            dx,
            x_min: s.domain.x_min - tl as f64 * dx,
            y_min: s.domain.y_min() - tb as f64 * dx,
        };
        let layers = layers::Layers::of(scene, lat.nx, lat.ny);
        let mut cloud = lat.cloud();
        super::cloud::place(&mut cloud, &lat, &s.numerics);
        let fluid = lat.fluid();
        let region = (0..grid.ny as isize)
            .flat_map(|iy| {
                let lat = &lat;
                (0..grid.nx as isize).map(move |ix| lat.index(ix + tl as isize, iy + tb as isize))
            })
            .collect::<Vec<usize>>();
        let sides = make_sides(scene, &lat);
        // cspm-stable on a disordered cloud: the walls' virtual rows move to
        // the reflections of the particles they copy (on a lattice they are
        // there already, and the operator is cspm-full's).
        let mirrors =
            (s.numerics.method == Method::CspmStable && !s.numerics.on_lattice()).then(|| {
                let lines = sides.each_ref().map(|side| stable::SideLines {
                    mirrors: matches!(side.rule, Rule::Image(_)),
                    lines: &side.lines,
                });
                let mirrors = stable::place_images(&lat, lines, &mut cloud);
                stable::voronoi_volumes(&mut cloud, dx);
                mirrors
            });
        let (g_op, d_op) = Derivative::of(s.numerics.method);
        let cells = CellList::new(&cloud, kernel.support());
        let skips = s.numerics.skip.resolve();
        let ops = if let Some(mirrors) = &mirrors {
            let grad = crate::space::stable::build(&kernel, &cloud, &cells, &fluid, mirrors, dx);
            Ops::Rows {
                grad: grad.weights,
                div: None,
            }
        } else if skips.uniform_stencil && s.numerics.on_lattice() {
            // Every fluid row of an undisturbed lattice has the same neighbours
            // (the virtual rows complete each support): one row's weights are
            // every row's.
            // (A lattice's stencil is antisymmetric to within the rounding of
            // the positions; should one not be, the per-row weights serve.)
            let one = [fluid[fluid.len() / 2]];
            let reach = cloud.pos[0]
                .iter()
                .chain(&cloud.pos[1])
                .fold(0.0f64, |m, x| m.max(x.abs()));
            let tol = lattice_tolerance(reach, dx);
            let pairs = |op| {
                Weights::build(op, &kernel, &cloud, &cells, &one)
                    .uniform()
                    .and_then(|s| s.antisymmetric(tol))
            };
            match (pairs(g_op), pairs(d_op.unwrap_or(g_op))) {
                (Some(g), Some(d)) => {
                    let nonzero = |w: &[f64]| {
                        let scale = w.iter().fold(0.0f64, |m, w| m.max(w.abs()));
                        d.offsets
                            .iter()
                            .zip(w)
                            .filter(|(_, w)| w.abs() > ZERO_WEIGHT * scale)
                            .map(|(&o, &w)| (o as usize, w))
                            .collect::<Vec<_>>()
                    };
                    Ops::Uniform {
                        grad: GradPairs::of(&g),
                        div: [nonzero(&d.wx), nonzero(&d.wy)],
                    }
                }
                _ => Ops::Rows {
                    grad: Weights::build(g_op, &kernel, &cloud, &cells, &fluid),
                    div: d_op.map(|op| Weights::build(op, &kernel, &cloud, &cells, &fluid)),
                },
            }
        } else {
            Ops::Rows {
                grad: Weights::build(g_op, &kernel, &cloud, &cells, &fluid),
                div: d_op.map(|op| Weights::build(op, &kernel, &cloud, &cells, &fluid)),
            }
        };
        // A layer's closing wall is no wall of the domain.
        let thick = [tl, tr, tb, tt];
        let wall = |k: usize| matches!(sides[k].rule, Rule::Image(_)) && thick[k] == 0;
        let weight = (0..grid.ny)
            .flat_map(|iy| (0..grid.nx).map(move |ix| (ix, iy)))
            .map(|(ix, iy)| {
                let half = |on: bool| if on { 0.5 } else { 1.0 };
                half((ix == 0 && wall(0)) || (ix + 1 == grid.nx && wall(1)))
                    * half((iy == 0 && wall(2)) || (iy + 1 == grid.ny && wall(3)))
            })
            .collect::<Vec<f64>>();
        // A disordered cloud's particles stand for their Voronoi cells (the
        // operator's norm): the energy weighs each by its cell over dx^2.
        let weight = if mirrors.is_some() {
            let vol = |r: usize| cloud.vol[fluid[r]] / (dx * dx);
            weight.iter().enumerate().map(|(r, w)| w * vol(r)).collect()
        } else {
            weight
        };
        let cfl_limit = match (&mirrors, &ops) {
            (Some(_), Ops::Rows { grad, .. }) => {
                Some(stable::cfl_limit(&lat, grad, &weight, |mut p, mut v| {
                    for (k, side) in sides.iter().enumerate() {
                        if let Rule::Image(m) = side.rule {
                            let v = v.as_mut().map(|(vx, vy)| (&mut **vx, &mut **vy));
                            lat.mirror_side(k, m, p.as_deref_mut(), v);
                        }
                    }
                }))
            }
            _ => None,
        };
        // Validation keeps layers to the lattice's constant stencil.
        let layers = layers.map(|l| match &ops {
            Ops::Uniform { div, .. } => l.with_stencil(&div[0]),
            Ops::Rows { .. } => unreachable!("layers on per-row weights"),
        });
        let field = Field::for_run(scene.scene());
        let d = &s.domain;
        let margin = (pad + tl.max(tr).max(tb).max(tt)) as f64 * dx;
        let corners = [
            (d.x_min - margin, d.y_min() - margin),
            (d.x_max + margin, d.y_min() - margin),
            (d.x_min - margin, d.y_max() + margin),
            (d.x_max + margin, d.y_max() + margin),
        ];
        let r_max = match &field {
            Field::Pulse { images, .. } => images
                .iter()
                .flat_map(|&(cx, cy, _)| corners.iter().map(move |&(x, y)| (x - cx).hypot(y - cy)))
                .fold(0.0, f64::max),
            Field::Plane { .. } => 0.0,
        };
        let total = cloud.pos[0].len();
        let m = &s.medium;
        Self {
            cfl_limit,
            parallel: fluid.len() >= parallel_from && rayon::current_num_threads() > 1,
            weight,
            scratch: vec![0.0; ops.scratch(lat.nx)],
            px: if layers.is_some() {
                vec![0.0; total]
            } else {
                Vec::new()
            },
            layers,
            lat,
            cloud,
            fluid,
            region,
            state: std::array::from_fn(|k| SideState::of(&sides[k])),
            sides,
            ops,
            field,
            p: vec![0.0; total],
            vx: vec![0.0; total],
            vy: vec![0.0; total],
            rho0: m.rho0,
            k: m.rho0 * m.c0 * m.c0,
            c0: m.c0,
            dt: scene.dt(),
            r_max,
        }
    }

    /// The exact field at t = 0 on every particle, then the sides' rules.
    fn initial(&mut self) {
        let frame = self.field.frame(0.0, self.r_max);
        for i in 0..self.cloud.pos[0].len() {
            let (p, vx, vy) = frame.at(self.cloud.pos[0][i], self.cloud.pos[1][i]);
            self.p[i] = p;
            self.vx[i] = vx;
            self.vy[i] = vy;
        }
        if let Some(l) = &self.layers {
            let (w, pad, nx) = (self.lat.width(), self.lat.pad, self.lat.nx);
            for r in 0..self.lat.ny {
                let row = (r + pad) * w + pad..(r + pad) * w + pad + nx;
                let (p, vx, vy) = (
                    &self.p[row.clone()],
                    &self.vx[row.clone()],
                    &self.vy[row.clone()],
                );
                l.split(r, p, vx, vy, &mut self.px[row]);
            }
        }
        // Mur sides start from the exact field they were given; images follow
        // the fluid.
        self.bound(Part::P, 0.0, None);
        self.bound(Part::V, 0.0, None);
    }

    /// Keeps what Mur sides need of `part` before its update.
    fn remember(&mut self, part: Part) {
        let width = 2 * self.lat.pad + 1;
        let (mut p, mut vx, mut vy) = self.take_fields();
        let mut fields = Fields::of(part, &mut p, &mut vx, &mut vy);
        for (side, st) in self.sides.iter().zip(&mut self.state) {
            let all = 0..side.lines.len() / width;
            remember_lines(
                side,
                &mut st.lines(all.clone(), width),
                all,
                width,
                &mut fields,
                0,
            );
        }
        (self.p, self.vx, self.vy) = (p, vx, vy);
    }

    /// The three fields, moved out (to step them while reading the rest).
    fn take_fields(&mut self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        use std::mem::take;
        (take(&mut self.p), take(&mut self.vx), take(&mut self.vy))
    }

    /// The exact frame at `t` when a side takes the exact wave.
    fn side_frame(&self, t: f64) -> Option<super::exact::Frame<'_>> {
        self.sides
            .iter()
            .any(|s| matches!(s.rule, Rule::Exact | Rule::Mur { incoming: true }))
            .then(|| self.field.frame(t, self.r_max))
    }

    /// Sets the virtual rows of `part` at time `t`; `step` is the time it advanced
    /// by (Mur's coefficient), `None` at t = 0 (Mur sides keep the initial field).
    fn bound(&mut self, part: Part, t: f64, step: Option<f64>) {
        let width = 2 * self.lat.pad + 1;
        let (mut p, mut vx, mut vy) = self.take_fields();
        let mut state = std::mem::take(&mut self.state);
        {
            let mut fields = Fields::of(part, &mut p, &mut vx, &mut vy);
            let frame = self.side_frame(t);
            let up = Update {
                frame: frame.as_ref(),
                step,
            };
            for (k, (side, st)) in self.sides.iter().zip(&mut state).enumerate() {
                let all = 0..side.lines.len() / width;
                self.set_lines(
                    k,
                    side,
                    &mut st.lines(all.clone(), width),
                    all,
                    &up,
                    &mut fields,
                    0,
                );
            }
        }
        self.state = state;
        (self.p, self.vx, self.vy) = (p, vx, vy);
    }

    /// Sets lines `lines` of side `k` (their virtual particles) of `fields`,
    /// whose element 0 is particle `off`; `st` is the state of those lines.
    #[allow(clippy::too_many_arguments)]
    fn set_lines(
        &self,
        k: usize,
        side: &Side,
        st: &mut LineState,
        lines: Range<usize>,
        up: &Update,
        fields: &mut Fields,
        off: usize,
    ) {
        let pad = self.lat.pad;
        let width = 2 * pad + 1;
        let points = &side.lines[lines.start * width..lines.end * width];
        let at = |i: usize| i - off;
        match side.rule {
            Rule::Image(m) => {
                for line in points.chunks_exact(width) {
                    match fields {
                        Fields::P(p) => mirror_line(m, k < 2, line, off, Some(p), None),
                        Fields::V(vx, vy) => mirror_line(m, k < 2, line, off, None, Some((vx, vy))),
                    }
                }
            }
            Rule::Exact => {
                let frame = up.frame.expect("a frame for an exact side");
                for (j, line) in points.chunks_exact(width).enumerate() {
                    let open = side.open.contains(&(lines.start + j));
                    for &g in &line[pad + 1..] {
                        let (p, vx, vy) = self.incoming(frame, g, open);
                        match fields {
                            Fields::P(f) => f[at(g)] = p,
                            Fields::V(fx, fy) => {
                                fx[at(g)] = vx;
                                fy[at(g)] = vy;
                            }
                        }
                    }
                }
            }
            Rule::Mur { incoming } => {
                let coeff = up.step.map(|step| {
                    let (c, dx) = (self.c0 * step, self.lat.dx);
                    (c - dx) / (c + dx)
                });
                for (j, line) in points.chunks_exact(width).enumerate() {
                    // The incoming wave at the line's points, now: once for the
                    // components this part sets.
                    let open = side.open.contains(&(lines.start + j));
                    let waves = incoming.then(|| {
                        let frame = up.frame.expect("a frame for an incident side");
                        let mut waves = [[0.0; 3]; MAX_WIDTH];
                        for (w, &g) in waves.iter_mut().zip(line) {
                            let e = self.incoming(frame, g, open);
                            *w = [e.0, e.1, e.2];
                        }
                        waves
                    });
                    let own = j * width..(j + 1) * width;
                    for (kf, f) in fields.each() {
                        let inc = |a: usize| waves.as_ref().map_or(0.0, |w| w[a][kf]);
                        match coeff {
                            // t = 0: an incident side carries the wave; an
                            // absorbing one keeps the initial field it was given.
                            None if incoming => {
                                for a in pad + 1..width {
                                    f[at(line[a])] = inc(a);
                                }
                            }
                            None => {}
                            Some(coeff) => {
                                let old = &st.old[kf][own.clone()];
                                // Mur on p and the normal velocity; the scattered
                                // tangential velocity is zero in the virtual rows.
                                // Mur on it too grew a mode from the corners at
                                // every CFL and h/dx tried (energy 4x the pulse's
                                // by t = 1 s at dx 0.4), and the scattered field
                                // left behind is smaller without it (README "Two
                                // dimensions").
                                let tangential = kf != 0 && (k < 2) == (kf == 2);
                                let mut inner = f[at(line[pad])] - inc(pad);
                                for a in pad + 1..width {
                                    let now = if tangential {
                                        0.0
                                    } else {
                                        old[a - 1] + coeff * (inner - old[a])
                                    };
                                    f[at(line[a])] = now + inc(a);
                                    inner = now;
                                }
                            }
                        }
                        if let Some(waves) = &waves {
                            for (a, v) in st.inc[kf][own.clone()].iter_mut().enumerate() {
                                *v = waves[a][kf];
                            }
                        }
                    }
                }
            }
        }
    }

    /// The incoming wave (p, v_x, v_y) at particle `g` of an incident side's
    /// line: the free wave, times its decay in the layers where the line runs
    /// along one (`open` false).
    fn incoming(&self, frame: &super::exact::Frame, g: usize, open: bool) -> (f64, f64, f64) {
        let (x, y) = (self.cloud.pos[0][g], self.cloud.pos[1][g]);
        let e = frame.at(x, y);
        match (&self.layers, &self.field, open) {
            (Some(l), Field::Plane { dir, .. }, false) => {
                let f = l.decay(x, y, *dir);
                (e.0 * f, e.1 * f, e.2 * f)
            }
            _ => e,
        }
    }

    /// `v += -scale / rho0 G p` over the stepped particles (scale: the step, a
    /// whole one or the start's half), the layers then damped.
    fn kick(&mut self, scale: f64) {
        let (mut vx, mut vy) = (std::mem::take(&mut self.vx), std::mem::take(&mut self.vy));
        let old = self.layers.as_ref().map(|_| (vx.clone(), vy.clone()));
        self.kick_into(scale, &mut vx, &mut vy);
        if let (Some(l), Some((ox, oy))) = (&self.layers, old) {
            let d = if scale == self.dt { &l.step } else { &l.half };
            let (w, pad, nx) = (self.lat.width(), self.lat.pad, self.lat.nx);
            for r in 0..self.lat.ny {
                let row = (r + pad) * w + pad..(r + pad) * w + pad + nx;
                let (fx, fy) = (&mut vx[row.clone()], &mut vy[row.clone()]);
                l.damp_v(d, r, &ox[row.clone()], &oy[row], fx, fy);
            }
        }
        self.vx = vx;
        self.vy = vy;
    }

    /// `(vx, vy) += -scale / rho0 G p` over the fluid rows of the given arrays.
    fn kick_into(&self, scale: f64, vx: &mut [f64], vy: &mut [f64]) {
        let alpha = -scale / self.rho0;
        let w = self.lat.width();
        let (nx, pad) = (self.lat.nx, self.lat.pad);
        let rows = pad..pad + self.lat.ny;
        let p = &self.p;
        let ops = &self.ops;
        // The per-row weights sum into a scratch row first; the lattice stencil
        // adds into the fields and needs none.
        let scratch = ops.scratch(2 * nx);
        let row = |iy: usize, vx: &mut [f64], vy: &mut [f64], acc: &mut [f64]| match ops {
            Ops::Uniform { grad, .. } => {
                let base = iy * w + pad;
                gradient_row(
                    grad,
                    p,
                    base,
                    alpha,
                    &mut vx[pad..pad + nx],
                    &mut vy[pad..pad + nx],
                );
            }
            Ops::Rows { grad, .. } => {
                let (ax, ay) = acc.split_at_mut(nx);
                ax.fill(0.0);
                ay.fill(0.0);
                let r0 = (iy - pad) * nx;
                grad.grad_rows(r0..r0 + nx, p, alpha, ax, ay);
                for (v, a) in vx[pad..pad + nx].iter_mut().zip(ax.iter()) {
                    *v += a;
                }
                for (v, a) in vy[pad..pad + nx].iter_mut().zip(ay.iter()) {
                    *v += a;
                }
            }
        };
        if self.parallel {
            let per = rows_per_task(self.lat.ny);
            let fluid = rows.start * w..rows.end * w;
            vx[fluid.clone()]
                .par_chunks_mut(per * w)
                .zip(vy[fluid].par_chunks_mut(per * w))
                .enumerate()
                .for_each(|(task, (vx, vy))| {
                    let mut acc = vec![0.0; scratch];
                    let first = rows.start + task * per;
                    for (k, (vx, vy)) in vx.chunks_mut(w).zip(vy.chunks_mut(w)).enumerate() {
                        row(first + k, vx, vy, &mut acc);
                    }
                });
        } else {
            let mut acc = vec![0.0; scratch];
            for iy in rows {
                row(
                    iy,
                    &mut vx[iy * w..(iy + 1) * w],
                    &mut vy[iy * w..(iy + 1) * w],
                    &mut acc,
                );
            }
        }
    }

    /// `p += -dt K D v` over the stepped particles, the layers then damped.
    fn advance_p(&mut self) {
        let old = self.layers.as_ref().map(|_| self.p.clone());
        self.advance_p_undamped();
        if let (Some(l), Some(old)) = (&self.layers, old) {
            let (w, pad, nx) = (self.lat.width(), self.lat.pad, self.lat.nx);
            let alpha = -self.dt * self.k;
            let mut dpx = vec![0.0; nx];
            for r in 0..self.lat.ny {
                let at = (r + pad) * w + pad;
                let row = at..at + nx;
                let (p, px) = (&mut self.p[row.clone()], &mut self.px[row.clone()]);
                l.damp_p(&l.step, r, alpha, &old[row], p, px, &self.vx, at, &mut dpx);
            }
        }
    }

    /// `p += -dt K D v` over the stepped particles.
    fn advance_p_undamped(&mut self) {
        let alpha = -self.dt * self.k;
        let w = self.lat.width();
        let (nx, pad) = (self.lat.nx, self.lat.pad);
        let rows = pad..pad + self.lat.ny;
        let (vx, vy) = (&self.vx, &self.vy);
        let ops = &self.ops;
        let row = |iy: usize, p: &mut [f64], acc: &mut [f64]| match ops {
            Ops::Uniform { div, .. } => {
                let base = iy * w + pad;
                divergence_row(div, vx, vy, base, alpha, &mut p[pad..pad + nx]);
            }
            Ops::Rows { grad, div } => {
                let acc = &mut acc[..nx];
                acc.fill(0.0);
                let r0 = (iy - pad) * nx;
                div.as_ref()
                    .unwrap_or(grad)
                    .div_rows(r0..r0 + nx, vx, vy, alpha, acc);
                for (q, a) in p[pad..pad + nx].iter_mut().zip(acc.iter()) {
                    *q += a;
                }
            }
        };
        if self.parallel {
            let per = rows_per_task(self.lat.ny);
            let scratch = ops.scratch(nx);
            self.p[rows.start * w..rows.end * w]
                .par_chunks_mut(per * w)
                .enumerate()
                .for_each(|(task, p)| {
                    let mut acc = vec![0.0; scratch];
                    let first = rows.start + task * per;
                    for (k, p) in p.chunks_mut(w).enumerate() {
                        row(first + k, p, &mut acc);
                    }
                });
        } else {
            let acc = &mut self.scratch;
            for iy in rows {
                row(iy, &mut self.p[iy * w..(iy + 1) * w], acc);
            }
        }
    }

    /// The stored particles and weights of p at the point `at` (probes and
    /// receivers): the lattice's tensor-product cubic, or on a jittered cloud
    /// (`disordered`) the particles' own (`crate::engine::lattice_weights`).
    fn weights_at(&self, at: [f64; 2], disordered: bool) -> Vec<(usize, f64)> {
        let lat = &self.lat;
        lattice_weights(
            at,
            [lat.nx, lat.ny],
            [lat.x_min, lat.y_min],
            lat.dx,
            |[ix, iy]| {
                let i = lat.index(ix as isize, iy as isize);
                (i, [self.cloud.pos[0][i], self.cloud.pos[1][i]])
            },
            disordered,
        )
    }

    /// Acoustic energy of the fluid, J/m: `sum_i V_i (p^2 / (2 K) + rho0 |v|^2 / 2)`
    /// with the trapezoidal volumes (`weight`): a wall row's particle stands for
    /// the half of its cell inside the domain. The layers' particles are not the
    /// fluid's: what enters a layer has left.
    fn energy_of(&self, vx: &[f64], vy: &[f64]) -> f64 {
        let vol = self.lat.dx * self.lat.dx;
        let (kp, kv) = (0.5 / self.k, 0.5 * self.rho0);
        vol * self
            .region
            .iter()
            .zip(&self.weight)
            .map(|(&i, w)| w * (kp * self.p[i] * self.p[i] + kv * (vx[i] * vx[i] + vy[i] * vy[i])))
            .sum::<f64>()
    }
}

/// Fluid rows a parallel step gives each task: two contiguous blocks a thread
/// (one would do; two let a thread that was held up catch up), rather than a
/// task a row. Measured no faster than a task a row on this project's host
/// (BENCHMARKS.md "2D against Devito near the stability limit", "The parallel
/// step in blocks of rows"); kept as the simpler split.
fn rows_per_task(rows: usize) -> usize {
    rows.div_ceil(2 * rayon::current_num_threads()).max(1)
}

/// Particles a lattice row's kernels take at once: the sums of a block stay in
/// registers across every term of the stencil, so each term costs one load of
/// the field and a multiply and an add per lane, never a load and store of the
/// sum (which bound the first version at one store per term). The gradient's
/// two sums take four SIMD registers each, eight independent chains of adds in
/// flight (with one, the adds' latency bound it: BENCHMARKS.md "2D step"),
/// eight of AVX2's sixteen registers; at 32 particles they took all sixteen and
/// spilled to the stack. The divergence's one sum at 32 (eight chains) ran
/// three times slower than at 16, as measured.
const WIDE: usize = if cfg!(target_feature = "avx512f") {
    32
} else {
    16
};
/// A row shorter than a block takes blocks of this, then single particles.
const NARROW: usize = WIDE / 4;

/// How a row of `n` particles splits into blocks of [`WIDE`]: `(at, width, skip)`,
/// each block adding its lanes from `skip` on. A row's tail is the row's last
/// `WIDE` particles again, adding only those no block has, so the tail runs at
/// the full width rather than in narrow blocks and single particles (the
/// gradient's rows of 251 particles 12 % faster, the divergence's the same, as
/// measured). Rows shorter than `WIDE` take blocks of [`NARROW`], then single
/// particles.
fn blocks(n: usize) -> impl Iterator<Item = (usize, usize, usize)> {
    let (full, small) = if n >= WIDE { (n / WIDE, 0) } else { (0, n) };
    let tail = (n >= WIDE && !n.is_multiple_of(WIDE)).then(|| (n - WIDE, WIDE, WIDE - n % WIDE));
    let narrow = small / NARROW * NARROW;
    (0..full)
        .map(|k| (k * WIDE, WIDE, 0))
        .chain(tail)
        .chain((0..small / NARROW).map(|k| (k * NARROW, NARROW, 0)))
        .chain((narrow..small).map(|i| (i, 1, 0)))
}

/// `vx[i] += alpha sum_k wx_k (p[base + i + o_k] - p[base + i - o_k])` and `vy`
/// likewise, over a row of `vx.len()` particles ([`GradPairs`]). Every particle's sum takes the terms in the same
/// order, whatever block it falls in, and is scaled and added as one value, so
/// a value depends neither on where a row splits nor on the block width.
fn gradient_row(
    st: &GradPairs,
    p: &[f64],
    base: usize,
    alpha: f64,
    vx: &mut [f64],
    vy: &mut [f64],
) {
    let n = vx.len();
    assert_eq!(vy.len(), n, "both components of a row");
    for (i, width, skip) in blocks(n) {
        match width {
            WIDE => {
                let (ax, ay) = gradient_sums::<WIDE>(st, p, base + i);
                let vx: &mut [f64; WIDE] = (&mut vx[i..i + WIDE]).try_into().expect("a block");
                let vy: &mut [f64; WIDE] = (&mut vy[i..i + WIDE]).try_into().expect("a block");
                if skip == 0 {
                    for l in 0..WIDE {
                        vx[l] += alpha * ax[l];
                        vy[l] += alpha * ay[l];
                    }
                } else {
                    for l in skip..WIDE {
                        vx[l] += alpha * ax[l];
                        vy[l] += alpha * ay[l];
                    }
                }
            }
            NARROW => {
                let (ax, ay) = gradient_sums::<NARROW>(st, p, base + i);
                for l in 0..NARROW {
                    vx[i + l] += alpha * ax[l];
                    vy[i + l] += alpha * ay[l];
                }
            }
            _ => {
                let (ax, ay) = gradient_sums::<1>(st, p, base + i);
                vx[i] += alpha * ax[0];
                vy[i] += alpha * ay[0];
            }
        }
    }
}

/// The gradient's two sums over the `B` particles from `at`.
#[inline(always)]
fn gradient_sums<const B: usize>(st: &GradPairs, p: &[f64], at: usize) -> ([f64; B], [f64; B]) {
    let (mut ax, mut ay) = ([0.0; B], [0.0; B]);
    for &(o, wx, wy) in &st.both {
        let d = difference::<B>(p, at, o);
        for l in 0..B {
            ax[l] += wx * d[l];
            ay[l] += wy * d[l];
        }
    }
    for (a, terms) in [(&mut ax, &st.x), (&mut ay, &st.y)] {
        for &(o, w) in terms {
            let d = difference::<B>(p, at, o);
            for l in 0..B {
                a[l] += w * d[l];
            }
        }
    }
    (ax, ay)
}

/// `f[at + o + l] - f[at - o + l]` for the `B` lanes `l`.
#[inline(always)]
fn difference<const B: usize>(f: &[f64], at: usize, o: usize) -> [f64; B] {
    let hi: &[f64; B] = f[at + o..][..B].try_into().expect("a block");
    let lo: &[f64; B] = f[at - o..][..B].try_into().expect("a block");
    let mut d = [0.0; B];
    for l in 0..B {
        d[l] = hi[l] - lo[l];
    }
    d
}

/// `p[i] += alpha (sum_k wx_k (vx[base + i + o_k] - vx[base + i - o_k]) + the
/// y pairs on vy)`, blocked as [`gradient_row`].
fn divergence_row(
    st: &[Vec<(usize, f64)>; 2],
    vx: &[f64],
    vy: &[f64],
    base: usize,
    alpha: f64,
    p: &mut [f64],
) {
    for (i, width, skip) in blocks(p.len()) {
        match width {
            WIDE => {
                let a = divergence_sum::<WIDE>(st, vx, vy, base + i);
                let p: &mut [f64; WIDE] = (&mut p[i..i + WIDE]).try_into().expect("a block");
                if skip == 0 {
                    for l in 0..WIDE {
                        p[l] += alpha * a[l];
                    }
                } else {
                    for l in skip..WIDE {
                        p[l] += alpha * a[l];
                    }
                }
            }
            NARROW => {
                let a = divergence_sum::<NARROW>(st, vx, vy, base + i);
                for l in 0..NARROW {
                    p[i + l] += alpha * a[l];
                }
            }
            _ => p[i] += alpha * divergence_sum::<1>(st, vx, vy, base + i)[0],
        }
    }
}

/// The divergence's sum over the `B` particles from `at`: the x terms, then
/// the y terms.
#[inline(always)]
fn divergence_sum<const B: usize>(
    st: &[Vec<(usize, f64)>; 2],
    vx: &[f64],
    vy: &[f64],
    at: usize,
) -> [f64; B] {
    let mut a = [0.0; B];
    for (terms, f) in st.iter().zip([vx, vy]) {
        for &(o, w) in terms {
            let d = difference::<B>(f, at, o);
            for l in 0..B {
                a[l] += w * d[l];
            }
        }
    }
    a
}

/// Which fields a side rule sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    P,
    V,
}

fn make_sides(scene: &ValidScene, lat: &Lattice) -> [Side; 4] {
    let sides = crate::scene::schema::plane_sides(scene.scene());
    let (nx, ny, pad) = (lat.nx as isize, lat.ny as isize, lat.pad as isize);
    std::array::from_fn(|k| {
        let rule = match sides[k].1.kind {
            BoundaryKind::Rigid => Rule::Image(Mirror::Rigid),
            BoundaryKind::Soft => Rule::Image(Mirror::Soft),
            BoundaryKind::Incident if sides[k].1.variant == Some(BoundaryVariant::Exact) => {
                Rule::Exact
            }
            BoundaryKind::Incident => Rule::Mur { incoming: true },
            BoundaryKind::Absorbing | BoundaryKind::Source => Rule::Mur { incoming: false },
            // The layer ends on a rigid wall (images about its outermost row):
            // what reaches it has crossed the layer twice on the way back.
            BoundaryKind::Pml => Rule::Image(Mirror::Rigid),
        };
        let mut lines = Vec::new();
        // Lines along a layer (`open`'s complement): the layers across this
        // side's ends, counted in its lines.
        let layer = |k: usize| crate::pml::Layer::rows(&sides[k].1);
        let open = match k {
            0 | 1 => layer(2)..ny as usize - layer(3),
            // Beyond a side's end without a layer its corner's columns stay open,
            // as they were before layers.
            _ => {
                let (l, r) = (layer(0), layer(1));
                let lo = if l == 0 { 0 } else { pad as usize + l };
                let hi = (nx + 2 * pad) as usize - if r == 0 { 0 } else { pad as usize + r };
                lo..hi
            }
        };
        // Across the wall: from pad rows inside to pad rows outside.
        let across = |out: isize| (-pad..=pad).map(move |a| a * out);
        match k {
            0 | 1 => {
                let (wall, out) = if k == 0 { (0, -1) } else { (nx - 1, 1) };
                for iy in 0..ny {
                    lines.extend(across(out).map(|a| lat.index(wall + a, iy)));
                }
            }
            _ => {
                let (wall, out) = if k == 2 { (0, -1) } else { (ny - 1, 1) };
                for ix in -pad..nx + pad {
                    lines.extend(across(out).map(|a| lat.index(ix, wall + a)));
                }
            }
        }
        Side { rule, lines, open }
    })
}

impl State for Plane {
    type V = Velocity;

    fn dt(&self) -> f64 {
        self.dt
    }

    fn max_abs_p(&self) -> Option<f64> {
        let (w, nx, pad) = (self.lat.width(), self.lat.nx, self.lat.pad);
        let mut m = 0.0f64;
        for iy in pad..pad + self.lat.ny {
            let row = max_abs(&self.p[iy * w + pad..iy * w + pad + nx])?;
            m = if row > m { row } else { m };
        }
        Some(m)
    }

    fn watch_energy(&self) -> f64 {
        self.energy_of(&self.vx, &self.vy)
    }

    fn roughness(&self) -> (f64, f64) {
        let w = self.lat.width() as isize;
        let (mut square, mut rough) = (0.0, 0.0);
        for &i in &self.region {
            let p = &self.p;
            let c = p[i];
            let at = |o: isize| p[(i as isize + o) as usize];
            let (ddx, ddy) = (at(1) - 2.0 * c + at(-1), at(w) - 2.0 * c + at(-w));
            square += c * c;
            rough += ddx * ddx + ddy * ddy;
        }
        (square, rough)
    }

    fn snapshot(&self, v: &Velocity, t: f64, fields: bool, exact: bool) -> Snapshot {
        if !exact {
            // No exact frame: the fields as they are, nothing to measure.
            let at = |k: usize| {
                fields.then(|| self.region.iter().map(|&i| self.cloud.pos[k][i]).collect())
            };
            return Snapshot::unmeasured(
                t,
                self.energy_of(&v.vx, &v.vy),
                [at(0), at(1), None],
                fields.then(|| self.region.iter().map(|&i| self.p[i]).collect()),
            );
        }
        let frame = self.field.frame(t, self.r_max);
        let eps = 1e-3 * self.lat.dx;
        let n = self.region.len();
        let (mut x, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut p, mut exact, mut slope) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for &i in &self.region {
            let (xi, yi) = (self.cloud.pos[0][i], self.cloud.pos[1][i]);
            x.push(xi);
            y.push(yi);
            p.push(self.p[i]);
            exact.push(frame.at(xi, yi).0);
            slope.push(frame.slope(xi, yi, eps));
        }
        Snapshot {
            t,
            l_error: l_error(&p, &exact),
            m_error: m_error(&p, &exact),
            shift: shift(&p, &exact, &slope),
            energy: self.energy_of(&v.vx, &v.vy),
            x: fields.then_some(x),
            y: fields.then_some(y),
            z: None,
            p: fields.then_some(p),
            p_exact: fields.then_some(exact),
        }
    }

    fn sampled(&self) -> Sampled<'_> {
        Sampled::Stored(&self.p)
    }
}

/// The staggered leap-frog in the plane: after each step v is half a step ahead
/// of p.
struct Leapfrog2 {
    whole: Velocity,
}

impl Leapfrog2 {
    /// The half kick to `v^{1/2}` from the state at t = 0 with its sides set.
    fn start(sys: &mut Plane) -> Self {
        let half = 0.5 * sys.dt;
        sys.remember(Part::V);
        sys.kick(half);
        sys.bound(Part::V, half, Some(half));
        Self {
            whole: Velocity {
                vx: Vec::new(),
                vy: Vec::new(),
            },
        }
    }
}

impl Leapfrog2 {
    /// Step `n` to `n + 1`, in one pass over the rows (`fused`, which needs
    /// [`Plane::fusable`]) or in two: p over every row, its sides, then v.
    fn step_with(&mut self, sys: &mut Plane, n: u64, fused: bool) {
        if fused {
            return sys.fused_step(n);
        }
        let dt = sys.dt;
        let t1 = (n + 1) as f64 * dt;
        sys.remember(Part::P);
        sys.advance_p();
        sys.bound(Part::P, t1, Some(dt));
        sys.remember(Part::V);
        sys.kick(dt);
        sys.bound(Part::V, t1 + 0.5 * dt, Some(dt));
    }
}

impl Stepper<Plane> for Leapfrog2 {
    fn step(&mut self, sys: &mut Plane, n: u64) -> Result<(), Drifted> {
        let fused = sys.fusable();
        self.step_with(sys, n, fused);
        Ok(())
    }

    fn settle(&mut self, _sys: &mut Plane, _done: u64, _look: Look) {}

    fn whole_step_v(&mut self, sys: &Plane) -> &Velocity {
        // v^{n+1/2} + dt / (2 rho0) G p^n over the fluid.
        let w = &mut self.whole;
        w.vx.clear();
        w.vx.extend_from_slice(&sys.vx);
        w.vy.clear();
        w.vy.extend_from_slice(&sys.vy);
        sys.kick_into(-0.5 * sys.dt, &mut w.vx, &mut w.vy);
        &self.whole
    }
}

/// Runs a validated 2D scene (see [`crate::run::run`], which calls it).
pub(crate) fn run(scene: &ValidScene, control: &Control) -> RunOutput {
    let mut sys = Plane::new(scene, control.parallel_from.unwrap_or(PARALLEL_MIN_FLUID));
    sys.initial();
    let s = scene.scene();
    let amplitude = sys.max_abs_p().unwrap_or(0.0).max(sys.field.amplitude());
    let energy0 = sys.watch_energy();
    // Incident sides may bring a plane wave in later: the most the domain can
    // hold is then its area full of the amplitude.
    let area = (s.domain.x_max - s.domain.x_min) * (s.domain.y_max() - s.domain.y_min());
    let energy_ref = match sys.field {
        Field::Pulse { .. } => energy0,
        Field::Plane { .. } => energy0.max(area * amplitude * amplitude / sys.k),
    };
    let mut monitor = Monitor::plain(scene, control, amplitude, energy_ref)
        .with_points(scene, |at| {
            sys.weights_at([at[0], at[1]], !s.numerics.on_lattice())
        });
    // The snapshot at t = 0 reads v at p's level, which the state holds until
    // the half kick: lent, not copied (the copy was on the solve's clock).
    let v0 = Velocity {
        vx: std::mem::take(&mut sys.vx),
        vy: std::mem::take(&mut sys.vy),
    };
    monitor.record(&sys, &v0, 0, 0.0);
    (sys.vx, sys.vy) = (v0.vx, v0.vy);
    let mut stepper = Leapfrog2::start(&mut sys);
    // A parallel run steps on a thread of the pool: each step's first block is
    // then that thread's own and the other blocks are taken by the pool's other
    // threads, so a block tends to stay on one core from step to step, and the
    // caller does not sleep and wake at every step. Measured: 30 steps of
    // pulse2d at dx 0.12 on two threads, 5.1-5.7 ms of steps against 5.6-6.3
    // ms (and up to 15 ms on a disturbed run) from the caller's thread.
    let (status, done) = if sys.parallel {
        let (sys, stepper, monitor) = (&mut sys, &mut stepper, &mut monitor);
        rayon::scope(move |_| drive(sys, stepper, monitor))
    } else {
        drive(&mut sys, &mut stepper, &mut monitor)
    };
    let sizes = (sys.region.len(), sys.cloud.len() - sys.fluid.len());
    let cfl_limit = sys.cfl_limit;
    let mut out = monitor.fixed_output(scene, (status, done), sizes, energy0, |at, t| {
        sys.field.p_at(at[0], at[1], t)
    });
    out.cfl_limit = cfl_limit;
    out.layer_particles = sys.fluid.len() - sys.region.len();
    out
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::scene::{case, resolve, Limits};
    use serde_json::{json, Value};

    /// Scene `name` with `sets`, its t = 0 fields set, stepping on the pool from
    /// `parallel_from` fluid particles.
    pub(in crate::plane::run) fn plane(
        name: &str,
        sets: &[(&str, Value)],
        parallel_from: usize,
    ) -> Plane {
        let sets: Vec<(String, Value)> = sets
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect();
        let s = resolve(case(name).unwrap().to_value(), &sets, &Limits::default()).unwrap();
        let mut sys = Plane::new(&s, parallel_from);
        sys.initial();
        sys
    }

    /// On a lattice every method's stencil, at every h/dx, goes in opposite
    /// pairs, and its derivatives are the per-row weights' to their rounding, on
    /// rough fields where nothing cancels.
    #[test]
    fn the_lattice_pairs_are_the_per_row_weights_to_rounding() {
        let rough = |n: usize, k: usize| {
            (0..n)
                .map(|i| ((i * 7 + k) as f64 * 0.37).sin())
                .collect::<Vec<f64>>()
        };
        let apart = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let far = a
                .iter()
                .zip(b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            far / scale
        };
        for method in ["cspm", "cspm-full", "sph"] {
            for h in [0.8, 1.0, 1.2, 1.45, 2.0, 3.0] {
                let sets = [
                    ("domain.x_min", json!(-1.3)),
                    ("domain.x_max", json!(1.1)),
                    ("domain.y_min", json!(-0.9)),
                    ("domain.y_max", json!(1.0)),
                    ("numerics.dx", json!(0.1)),
                    ("numerics.method", json!(method)),
                    ("numerics.h_ratio", json!(h)),
                ];
                let mut a = plane("pulse2d", &sets, usize::MAX);
                let mut off = sets.to_vec();
                off.push(("numerics.skip", json!({"uniform_stencil": false})));
                let mut b = plane("pulse2d", &off, usize::MAX);
                let Ops::Uniform { grad, div } = &a.ops else {
                    panic!("{method} h/dx {h}: no pairs");
                };
                assert!(matches!(b.ops, Ops::Rows { .. }));
                let terms = grad.both.len() + div[0].len() + div[1].len();
                assert!(terms >= 4, "{method} h/dx {h}: {terms} pairs");
                let n = a.p.len();
                for sys in [&mut a, &mut b] {
                    (sys.p, sys.vx, sys.vy) = (rough(n, 0), rough(n, 1), rough(n, 2));
                }
                let kick = |sys: &Plane| {
                    let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
                    sys.kick_into(sys.rho0, &mut vx, &mut vy);
                    (vx, vy)
                };
                let ((ax, ay), (bx, by)) = (kick(&a), kick(&b));
                a.advance_p();
                b.advance_p();
                for (what, far) in [
                    ("dp/dx", apart(&ax, &bx)),
                    ("dp/dy", apart(&ay, &by)),
                    ("div v", apart(&a.p, &b.p)),
                ] {
                    assert!(far <= 1e-12, "{method} h/dx {h}: {what} {far:e} apart");
                }
            }
        }
    }

    /// The blocked row kernels give every particle the bits of the plain sum in
    /// the stencil's order, whatever the row's length (shorter than a narrow
    /// block, than a block, a block and a tail), and touch nothing outside the
    /// row.
    #[test]
    fn blocked_rows_are_the_plain_sums_at_every_length() {
        let w = 3 * WIDE + 9;
        let field = |k: usize| {
            (0..5 * w)
                .map(|i| ((i * 7 + k) as f64 * 0.37).sin())
                .collect::<Vec<f64>>()
        };
        let (p, vx, vy) = (field(0), field(1), field(2));
        let grad = GradPairs {
            both: vec![(1 + w, 0.2, 0.3), (w - 1, -0.25, 0.35)],
            x: vec![(1, 0.6)],
            y: vec![(w, -0.7), (2 * w, 0.1)],
        };
        let div = [vec![(1, 0.5), (2, -0.1)], vec![(w, -0.4), (w - 1, 0.45)]];
        let alpha = -1.3;
        for n in (0..=2 * WIDE + 3).chain([3 * WIDE, w - 2]) {
            let base = 2 * w + 1;
            let (mut gx, mut gy, mut d) = (field(3), field(4), field(5));
            let (want_x, want_y, want_d) = (gx.clone(), gy.clone(), d.clone());
            gradient_row(&grad, &p, base, alpha, &mut gx[..n], &mut gy[..n]);
            divergence_row(&div, &vx, &vy, base, alpha, &mut d[..n]);
            for i in 0..5 * w {
                let (mut sx, mut sy, mut sd) = (0.0, 0.0, 0.0);
                if i < n {
                    let at = |f: &[f64], o: usize| f[base + i + o] - f[base + i - o];
                    for &(o, wx, wy) in &grad.both {
                        sx += wx * at(&p, o);
                        sy += wy * at(&p, o);
                    }
                    for &(o, wx) in &grad.x {
                        sx += wx * at(&p, o);
                    }
                    for &(o, wy) in &grad.y {
                        sy += wy * at(&p, o);
                    }
                    for (terms, f) in div.iter().zip([&vx, &vy]) {
                        for &(o, wt) in terms {
                            sd += wt * at(f, o);
                        }
                    }
                }
                let add = |old: f64, s: f64| if i < n { old + alpha * s } else { old };
                assert_eq!(
                    gx[i].to_bits(),
                    add(want_x[i], sx).to_bits(),
                    "vx, n {n}, i {i}"
                );
                assert_eq!(
                    gy[i].to_bits(),
                    add(want_y[i], sy).to_bits(),
                    "vy, n {n}, i {i}"
                );
                assert_eq!(
                    d[i].to_bits(),
                    add(want_d[i], sd).to_bits(),
                    "p, n {n}, i {i}"
                );
            }
        }
    }
}
