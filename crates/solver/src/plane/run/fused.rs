//! The fused 2D step on the lattice's constant stencil: one pass over the rows
//! updates p and then v, the kick `pad` rows behind the update of p (where every
//! row of p it reads is new and no row of v the update still reads has been
//! overwritten). Each row's left and right side lines are set as the row is
//! done (a line across a left or right side lies in one row), the bottom and
//! top sides as soon as the rows they read are. So a step reads and writes each
//! field once instead of twice, has one parallel region instead of two, and
//! sets the sides in the threads rather than on the caller, with the bits of
//! the two-pass step (`tests` below: every side rule, one to three threads).
//!
//! In parallel the fluid rows split into one block a thread, and each block
//! owns its rows of every field and of the left and right sides' state (the
//! first block also the bottom side's, the last the top's): it updates p where
//! the stencil of v lies in its rows (all but `pad` rows at each seam between
//! blocks) and v where the stencil of p does (all but `2 pad`), so no block
//! reads a row another writes. The rows about the seams are done after, on the
//! caller.

use std::ops::Range;

use rayon::prelude::*;

use super::{
    cut, divergence_row, gradient_row, remember_lines, Fields, LineState, Ops, Part, Plane,
    SideState, Update,
};

/// Rows a block updates between setting the sides' lines of those rows: one
/// call a side for each run rather than each row.
const CHUNK: usize = 8;

/// One side's state for a run of lines, by field: `old` and `inc` (empty where
/// the rule keeps none), the run's first line `first`.
struct Lines<'a> {
    first: usize,
    old: [&'a mut [f64]; 3],
    inc: [&'a mut [f64]; 3],
}

impl<'a> Lines<'a> {
    fn all(st: &'a mut SideState) -> Self {
        let [o0, o1, o2] = &mut st.old;
        let [i0, i1, i2] = &mut st.inc;
        Self {
            first: 0,
            old: [o0, o1, o2],
            inc: [i0, i1, i2],
        }
    }

    /// Splits off the lines before `line` (`width` values a line).
    fn split_before(self, line: usize, width: usize) -> (Self, Self) {
        let at = (line - self.first) * width;
        let cut = |v: &'a mut [f64]| -> (&'a mut [f64], &'a mut [f64]) {
            if v.is_empty() {
                (&mut [], v)
            } else {
                v.split_at_mut(at)
            }
        };
        let [o0, o1, o2] = self.old.map(cut);
        let [i0, i1, i2] = self.inc.map(cut);
        (
            Self {
                first: self.first,
                old: [o0.0, o1.0, o2.0],
                inc: [i0.0, i1.0, i2.0],
            },
            Self {
                first: line,
                old: [o0.1, o1.1, o2.1],
                inc: [i0.1, i1.1, i2.1],
            },
        )
    }

    /// Lines `lines`' share.
    fn lines(&mut self, lines: Range<usize>, width: usize) -> LineState<'_> {
        let run = (lines.start - self.first) * width..(lines.end - self.first) * width;
        let [o0, o1, o2] = &mut self.old;
        let [i0, i1, i2] = &mut self.inc;
        LineState {
            old: [cut(o0, &run), cut(o1, &run), cut(o2, &run)],
            inc: [cut(i0, &run), cut(i1, &run), cut(i2, &run)],
        }
    }
}

/// The rows a block owns: fluid rows `rows` (with the virtual rows below for
/// the first block and above for the last), `off` the particle index of each
/// field's element 0; the left and right sides' state of those rows, and the
/// bottom and top sides' when it holds them.
struct Block<'a> {
    sys: &'a Plane,
    rows: Range<usize>,
    off: usize,
    p: &'a mut [f64],
    vx: &'a mut [f64],
    vy: &'a mut [f64],
    /// p's x part in the layers (`Plane::px`'s rows), empty without layers.
    px: &'a mut [f64],
    /// A row's layer values before its update (p, or v_x then v_y), for the
    /// layers' damping; empty without layers.
    old: Vec<f64>,
    left_right: [Lines<'a>; 2],
    bottom: Option<Lines<'a>>,
    top: Option<Lines<'a>>,
    up_p: &'a Update<'a>,
    up_v: &'a Update<'a>,
}

impl Plane {
    /// Whether the fused step serves: the lattice's constant stencil, and rows
    /// enough that the bottom and top sides' rows do not meet.
    pub(super) fn fusable(&self) -> bool {
        matches!(self.ops, Ops::Uniform { .. }) && self.lat.ny >= 2 * self.lat.pad + 2
    }

    /// One step, `n` to `n + 1` (see the module doc).
    pub(super) fn fused_step(&mut self, n: u64) {
        let dt = self.dt;
        let t1 = (n + 1) as f64 * dt;
        let (mut p, mut vx, mut vy) = self.take_fields();
        let mut px = std::mem::take(&mut self.px);
        let mut state = std::mem::take(&mut self.state);
        {
            let (frame_p, frame_v) = (self.side_frame(t1), self.side_frame(t1 + 0.5 * dt));
            let up = |frame| Update {
                frame,
                step: Some(dt),
            };
            let (up_p, up_v) = (up(frame_p.as_ref()), up(frame_v.as_ref()));
            let (pad, ny) = (self.lat.pad, self.lat.ny);
            // Blocks at least 6 pad + 2 rows: the first and last then hold the
            // bottom and top sides' rows, and the seams' rows do not meet.
            let threads = if self.parallel {
                rayon::current_num_threads()
            } else {
                1
            };
            let count = threads.min(ny / (6 * pad + 2)).max(1);
            if count == 1 {
                Block::whole(
                    self,
                    [&mut p[..], &mut vx[..], &mut vy[..], &mut px[..]],
                    &mut state,
                    &up_p,
                    &up_v,
                )
                .sweep(0..ny, 0..ny);
            } else {
                let bounds: Vec<usize> = (0..=count).map(|k| k * ny / count).collect();
                let fields = [&mut p[..], &mut vx[..], &mut vy[..], &mut px[..]];
                let mut blocks =
                    Block::whole(self, fields, &mut state, &up_p, &up_v).split(&bounds[1..count]);
                blocks.par_iter_mut().for_each(|b| {
                    let (a, z) = (b.rows.start, b.rows.end);
                    let (first, last) = (a == 0, z == ny);
                    let ends =
                        |d: usize| a + if first { 0 } else { d }..z - if last { 0 } else { d };
                    b.sweep(ends(pad), ends(2 * pad));
                });
                drop(blocks);
                let fields = [&mut p[..], &mut vx[..], &mut vy[..], &mut px[..]];
                let mut whole = Block::whole(self, fields, &mut state, &up_p, &up_v);
                for &seam in &bounds[1..count] {
                    whole.update_rows(Part::P, seam - pad..seam + pad);
                    whole.update_rows(Part::V, seam - 2 * pad..seam + 2 * pad);
                }
            }
        }
        self.state = state;
        self.px = px;
        (self.p, self.vx, self.vy) = (p, vx, vy);
    }
}

impl<'a> Block<'a> {
    /// Every row of the fields (p, v_x, v_y, p's x part in the layers), and
    /// every side's state.
    fn whole(
        sys: &'a Plane,
        [p, vx, vy, px]: [&'a mut [f64]; 4],
        state: &'a mut [SideState; 4],
        up_p: &'a Update<'a>,
        up_v: &'a Update<'a>,
    ) -> Self {
        let [left, right, bottom, top] = state;
        Block {
            sys,
            rows: 0..sys.lat.ny,
            off: 0,
            p,
            vx,
            vy,
            px,
            old: Block::scratch(sys),
            left_right: [Lines::all(left), Lines::all(right)],
            bottom: Some(Lines::all(bottom)),
            top: Some(Lines::all(top)),
            up_p,
            up_v,
        }
    }

    /// p over fluid rows `advance`, v over `kicks`, each kick as soon as the rows
    /// of p it reads are new, both in runs of [`CHUNK`] rows; the bottom and
    /// top sides when this block holds them.
    fn sweep(&mut self, advance: Range<usize>, kicks: Range<usize>) {
        let pad = self.sys.lat.pad;
        // The bottom and top sides' lines hold values of rows this block updates
        // first: kept before any is.
        for k in [2, 3] {
            if self.holds(k) {
                self.side_lines(k, Part::P, false);
                self.side_lines(k, Part::V, false);
            }
        }
        let mut next = kicks.start;
        for start in advance.clone().step_by(CHUNK) {
            let end = (start + CHUNK).min(advance.end);
            self.update_rows(Part::P, start..end);
            // Row q's kick reads p of rows q - pad..=q + pad.
            let ready = end.saturating_sub(pad).min(kicks.end);
            if ready > next {
                self.update_rows(Part::V, next..ready);
                next = ready;
            }
        }
        if next < kicks.end {
            self.update_rows(Part::V, next..kicks.end);
        }
    }

    /// Whether this block holds side `k` (2: bottom, 3: top).
    fn holds(&self, k: usize) -> bool {
        if k == 2 {
            self.bottom.is_some()
        } else {
            self.top.is_some()
        }
    }

    /// `part` (p: the divergence's update, v: the gradient's kick) of fluid rows
    /// `rows`, their left and right lines kept before and set after; then the
    /// bottom or top side once its rows are all new, when this block holds it.
    fn update_rows(&mut self, part: Part, rows: Range<usize>) {
        let sys = self.sys;
        let Ops::Uniform { grad, div } = &sys.ops else {
            unreachable!("fusable")
        };
        let (w, nx, pad, ny) = (sys.lat.width(), sys.lat.nx, sys.lat.pad, sys.lat.ny);
        self.row_lines(rows.clone(), part, false);
        for r in rows.clone() {
            let iy = r + pad;
            let around = (iy - pad) * w - self.off..(iy + pad + 1) * w - self.off;
            let row = iy * w + pad - self.off..iy * w + pad + nx - self.off;
            let centre = pad * w + pad;
            match part {
                Part::P => {
                    let alpha = -sys.dt * sys.k;
                    if let Some(l) = &sys.layers {
                        l.keep(r, &self.p[row.clone()], &mut self.old);
                    }
                    let (vx, vy) = (&self.vx[around.clone()], &self.vy[around]);
                    divergence_row(div, vx, vy, centre, alpha, &mut self.p[row.clone()]);
                    if let Some(l) = &sys.layers {
                        let (p, px) = (&mut self.p[row.clone()], &mut self.px[row]);
                        let (old, dpx) = self.old.split_at_mut(nx);
                        l.damp_p(&l.step, r, alpha, old, p, px, vx, centre, dpx);
                    }
                }
                Part::V => {
                    let half = self.old.len() / 2;
                    let (ox, oy) = self.old.split_at_mut(half);
                    if let Some(l) = &sys.layers {
                        l.keep(r, &self.vx[row.clone()], ox);
                        l.keep(r, &self.vy[row.clone()], oy);
                    }
                    let (vx, vy) = (&mut self.vx[row.clone()], &mut self.vy[row]);
                    gradient_row(grad, &self.p[around], centre, -sys.dt / sys.rho0, vx, vy);
                    if let Some(l) = &sys.layers {
                        l.damp_v(&l.step, r, ox, oy, vx, vy);
                    }
                }
            }
        }
        self.row_lines(rows.clone(), part, true);
        if rows.contains(&pad) && self.holds(2) {
            self.side_lines(2, part, true);
        }
        if rows.contains(&(ny - 1)) && self.holds(3) {
            self.side_lines(3, part, true);
        }
    }

    /// The left and right sides' lines of fluid rows `rows` of `part`: kept for
    /// Mur (`set` false) or set.
    fn row_lines(&mut self, rows: Range<usize>, part: Part, set: bool) {
        let (w, pad) = (self.sys.lat.width(), self.sys.lat.pad);
        let span = (rows.start + pad) * w..(rows.end + pad) * w;
        for k in 0..2 {
            self.lines(k, rows.clone(), part, set, span.clone());
        }
    }

    /// All of side `k`'s lines (2: bottom, 3: top) of `part`, kept or set.
    fn side_lines(&mut self, k: usize, part: Part, set: bool) {
        let (w, pad, ny) = (self.sys.lat.width(), self.sys.lat.pad, self.sys.lat.ny);
        let span = if k == 2 {
            0..(2 * pad + 1) * w
        } else {
            (ny - 1) * w..(ny + 2 * pad) * w
        };
        let count = self.sys.sides[k].lines.len() / (2 * pad + 1);
        self.lines(k, 0..count, part, set, span);
    }

    /// Lines `lines` of side `k`, their particles all in `span`.
    fn lines(&mut self, k: usize, lines: Range<usize>, part: Part, set: bool, span: Range<usize>) {
        let sys = self.sys;
        let width = 2 * sys.lat.pad + 1;
        let local = span.start - self.off..span.end - self.off;
        let mut fields = match part {
            Part::P => Fields::P(&mut self.p[local]),
            Part::V => Fields::V(&mut self.vx[local.clone()], &mut self.vy[local]),
        };
        let up = match part {
            Part::P => self.up_p,
            Part::V => self.up_v,
        };
        let state = match k {
            0 | 1 => &mut self.left_right[k],
            2 => self.bottom.as_mut().expect("held"),
            _ => self.top.as_mut().expect("held"),
        };
        let side = &sys.sides[k];
        let mut st = state.lines(lines.clone(), width);
        if set {
            sys.set_lines(k, side, &mut st, lines, up, &mut fields, span.start);
        } else {
            remember_lines(side, &mut st, lines, width, &mut fields, span.start);
        }
    }

    /// A row's worth of each field for the layers' values before an update
    /// (two rows: v_x and v_y), nothing without layers.
    fn scratch(sys: &Plane) -> Vec<f64> {
        vec![
            0.0;
            if sys.layers.is_some() {
                2 * sys.lat.nx
            } else {
                0
            }
        ]
    }

    /// This block split at fluid rows `seams` (ascending, inside its rows).
    fn split(self, seams: &[usize]) -> Vec<Block<'a>> {
        let (w, pad) = (self.sys.lat.width(), self.sys.lat.pad);
        let width = 2 * pad + 1;
        let mut out = Vec::new();
        let mut rest = self;
        for &seam in seams {
            let at = (seam + pad) * w - rest.off;
            let (p0, p1) = rest.p.split_at_mut(at);
            let (x0, x1) = rest.vx.split_at_mut(at);
            let (y0, y1) = rest.vy.split_at_mut(at);
            let (q0, q1) = if rest.px.is_empty() {
                (&mut [][..], rest.px)
            } else {
                rest.px.split_at_mut(at)
            };
            let [l, r] = rest.left_right;
            let ((l0, l1), (r0, r1)) = (l.split_before(seam, width), r.split_before(seam, width));
            out.push(Block {
                sys: rest.sys,
                rows: rest.rows.start..seam,
                off: rest.off,
                p: p0,
                vx: x0,
                vy: y0,
                px: q0,
                old: Block::scratch(rest.sys),
                left_right: [l0, r0],
                bottom: rest.bottom,
                top: None,
                up_p: rest.up_p,
                up_v: rest.up_v,
            });
            rest = Block {
                sys: rest.sys,
                rows: seam..rest.rows.end,
                off: (seam + pad) * w,
                p: p1,
                vx: x1,
                vy: y1,
                px: q1,
                old: Block::scratch(rest.sys),
                left_right: [l1, r1],
                bottom: None,
                top: rest.top,
                up_p: rest.up_p,
                up_v: rest.up_v,
            };
        }
        out.push(rest);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::plane;
    use super::super::{Leapfrog2, Plane};
    use crate::engine::Stepper;
    use serde_json::{json, Value};

    /// Ten steps fused and ten in two passes, on one to three threads, give the
    /// same bits everywhere (virtual particles too), for every side rule:
    /// absorbing (Mur), incident (Mur on the scattered field, and the exact
    /// wave), rigid and soft images with their corners, perfectly matched
    /// layers.
    #[test]
    fn the_fused_step_is_the_two_pass_step_to_the_bit() {
        let box_of = |x: f64, y: f64| {
            vec![
                ("domain.x_min", json!(-x)),
                ("domain.x_max", json!(x)),
                ("domain.y_min", json!(-y)),
                ("domain.y_max", json!(y)),
            ]
        };
        let mut cases: Vec<(&str, Vec<(&str, Value)>)> = Vec::new();
        cases.push((
            "pulse2d",
            [box_of(3.0, 2.4), vec![("numerics.dx", json!(0.1))]].concat(),
        ));
        let walls = [
            ("boundary.left", json!({"kind": "rigid"})),
            ("boundary.right", json!({"kind": "soft"})),
            ("boundary.bottom", json!({"kind": "soft"})),
            ("boundary.top", json!({"kind": "rigid"})),
        ];
        cases.push((
            "pulse2d",
            [
                box_of(2.0, 2.8),
                vec![
                    ("numerics.dx", json!(0.1)),
                    ("numerics.h_ratio", json!(1.0)),
                ],
                walls.to_vec(),
            ]
            .concat(),
        ));
        cases.push((
            "plane2d",
            vec![
                ("numerics.dx", json!(0.5)),
                ("numerics.h_ratio", json!(1.2)),
            ],
        ));
        cases.push((
            "plane2d",
            vec![
                ("numerics.dx", json!(0.5)),
                (
                    "boundary.left",
                    json!({"kind": "incident", "variant": "exact"}),
                ),
                ("boundary.bottom", json!({"kind": "absorbing"})),
            ],
        ));
        cases.push((
            "duct2d",
            vec![("numerics.dx", json!(0.25)), ("method", json!("sph"))],
        ));
        // Perfectly matched layers on three sides (one thin), a wall on the
        // fourth: the layers' rows and corners, in the blocks and at the seams.
        cases.push((
            "pulse2d",
            [
                box_of(2.0, 2.4),
                vec![
                    ("numerics.dx", json!(0.1)),
                    ("boundary.left", json!({"kind": "pml", "thickness": 6})),
                    ("boundary.right", json!({"kind": "pml", "thickness": 3})),
                    ("boundary.bottom", json!({"kind": "pml"})),
                    ("boundary.top", json!({"kind": "rigid"})),
                ],
            ]
            .concat(),
        ));
        // And a plane wave's incident sides along a layer.
        cases.push((
            "plane2d",
            vec![
                ("numerics.dx", json!(0.5)),
                ("boundary.right", json!({"kind": "pml", "thickness": 4})),
            ],
        ));
        for (name, sets) in &cases {
            for threads in [1, 2, 3] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let (mut a, mut b) = (plane(name, sets, 0), plane(name, sets, 0));
                    assert!(a.fusable(), "{name}");
                    let rows = a.lat.ny / (6 * a.lat.pad + 2);
                    assert!(threads == 1 || rows >= 2, "{name}: {rows} blocks");
                    let (mut sa, mut sb) = (Leapfrog2::start(&mut a), Leapfrog2::start(&mut b));
                    for n in 0..10 {
                        sa.step_with(&mut a, n, false);
                        sb.step_with(&mut b, n, true);
                    }
                    let _ = (&mut sa, &mut sb);
                    for (x, y, what) in [
                        (&a.p, &b.p, "p"),
                        (&a.vx, &b.vx, "vx"),
                        (&a.vy, &b.vy, "vy"),
                    ] {
                        let same = x.iter().zip(y).all(|(x, y)| x.to_bits() == y.to_bits());
                        assert!(same, "{name} {sets:?}, {threads} threads: {what} differs");
                    }
                    assert!(a.p.iter().any(|&p| p != 0.0), "{name}: a field to compare");
                    let _ = Stepper::<Plane>::whole_step_v(&mut sa, &a);
                });
            }
        }
    }
}
