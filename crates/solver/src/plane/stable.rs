//! `cspm-stable` in the plane: the images of a disordered cloud placed where
//! they mirror (the virtual rows of a wall hold the reflections of the fluid's
//! jittered particles, not lattice points), the operator of
//! [`crate::space::stable`] over them, and the cloud's own stability limit.

use super::lattice::Lattice;
use super::operators::{Cloud, Weights};
use crate::space::stable::{self, Image, Mirrors, Wall};

/// One side as the images see it: whether it mirrors, and its lines across
/// the wall (`2 pad + 1` particles each, the wall particle in the middle).
pub(super) struct SideLines<'a> {
    pub mirrors: bool,
    pub lines: &'a [usize],
}

/// Moves the virtual particles of the mirroring sides (`[left, right, bottom,
/// top]`, filled in that order as the fields are, so a corner between two
/// walls takes the double image) to the reflections of the particles they
/// copy, and says which particle each mirrors.
pub(super) fn place_images(lat: &Lattice, sides: [SideLines; 4], cloud: &mut Cloud) -> Mirrors<2> {
    let pad = lat.pad;
    let width = 2 * pad + 1;
    let mut m = Mirrors::none(cloud.len());
    for (k, side) in sides.iter().enumerate() {
        if !side.mirrors {
            continue;
        }
        let axis = if k < 2 { 0 } else { 1 };
        let wall = if k % 2 == 0 { Wall::Low } else { Wall::High };
        let at = cloud.pos[axis][side.lines[pad]];
        m.walls[axis][wall as usize] = Some(at);
        for line in side.lines.chunks_exact(width) {
            for a in 1..=pad {
                let (g, f) = (line[pad + a], line[pad - a]);
                cloud.pos[axis][g] = 2.0 * at - cloud.pos[axis][f];
                cloud.pos[1 - axis][g] = cloud.pos[1 - axis][f];
                let from = match m.of[f] {
                    Some(img) => Some(img),
                    // A fluid particle (the virtual ones of other sides are
                    // not rows).
                    None if is_fluid(lat, f) => Some(Image {
                        src: f,
                        across: [None; 2],
                    }),
                    // The image of a particle a side sets otherwise: its
                    // values follow that side, not a fluid particle.
                    None => None,
                };
                m.of[g] = from.map(|mut img| {
                    img.across[axis] = Some(wall);
                    img
                });
            }
        }
    }
    m
}

/// Whether particle `i` of the lattice is a fluid one.
fn is_fluid(lat: &Lattice, i: usize) -> bool {
    let (w, p) = (lat.width(), lat.pad);
    let (ix, iy) = (i % w, i / w);
    (p..p + lat.nx).contains(&ix) && (p..p + lat.ny).contains(&iy)
}

/// Lanczos steps for the cloud's stability limit: on a jittered patch the
/// largest eigenvalue after 60 steps is within 1e-3 of that after 250
/// (`space::stable`'s tests); Lanczos approaches it from below, so the limit
/// errs high by under 0.05 %.
const LANCZOS_STEPS: usize = 60;

/// The cloud's Courant limit (`c0 dt / dx`) for the staggered leap-frog:
/// `2 / (dx sqrt(lambda_max))`, `lambda_max` the largest eigenvalue of `-D G`
/// with the mirroring sides' images and the other sides' virtual rows at
/// zero. `images(p, v)` fills the images of the fields it is given.
pub(super) fn cfl_limit(
    lat: &Lattice,
    weights: &Weights,
    mass: &[f64],
    images: impl Fn(Option<&mut [f64]>, Option<(&mut [f64], &mut [f64])>),
) -> f64 {
    let total = lat.width() * lat.height();
    let fluid = &weights.rows;
    let n = fluid.len();
    let lambda = stable::largest_eigenvalue(
        n,
        mass,
        |x| {
            let mut p = vec![0.0; total];
            for (&i, &x) in fluid.iter().zip(x) {
                p[i] = x;
            }
            images(Some(&mut p), None);
            let (mut gx, mut gy) = (vec![0.0; n], vec![0.0; n]);
            weights.grad_rows(0..n, &p, 1.0, &mut gx, &mut gy);
            let (mut vx, mut vy) = (vec![0.0; total], vec![0.0; total]);
            for (r, &i) in fluid.iter().enumerate() {
                vx[i] = gx[r];
                vy[i] = gy[r];
            }
            images(None, Some((&mut vx, &mut vy)));
            let mut out = vec![0.0; n];
            weights.div_rows(0..n, &vx, &vy, -1.0, &mut out);
            out
        },
        LANCZOS_STEPS,
    );
    2.0 / (lat.dx * lambda.max(f64::MIN_POSITIVE).sqrt())
}

#[cfg(test)]
mod tests {
    use super::super::operators::CellList;
    use super::*;
    use crate::kernel::CubicSpline;
    use crate::scene::Numerics;
    use crate::space::operators::Derivative;

    /// A lattice of `nx` by `ny` with every side a mirror, its lines as the run
    /// makes them, jittered inside as a run's cloud is.
    fn boxed(nx: usize, ny: usize, jitter: f64) -> (Lattice, Cloud, [Vec<usize>; 4]) {
        let kernel = CubicSpline::plane(1.45);
        let pad = kernel.support().ceil() as usize;
        let lat = Lattice {
            nx,
            ny,
            pad,
            dx: 1.0,
            x_min: 0.0,
            y_min: 0.0,
        };
        let mut cloud = lat.cloud();
        let numerics = Numerics {
            jitter,
            seed: 11,
            ..Numerics::default()
        };
        super::super::cloud::place(&mut cloud, &lat, &numerics);
        let (nxi, nyi, p) = (nx as isize, ny as isize, pad as isize);
        let lines = std::array::from_fn(|k| {
            let mut lines = Vec::new();
            let across = |out: isize| (-p..=p).map(move |a| a * out);
            if k < 2 {
                let (wall, out) = if k == 0 { (0, -1) } else { (nxi - 1, 1) };
                for iy in 0..nyi {
                    lines.extend(across(out).map(|a| lat.index(wall + a, iy)));
                }
            } else {
                let (wall, out) = if k == 2 { (0, -1) } else { (nyi - 1, 1) };
                for ix in -p..nxi + p {
                    lines.extend(across(out).map(|a| lat.index(ix, wall + a)));
                }
            }
            lines
        });
        (lat, cloud, lines)
    }

    /// `cspm-stable` on [`boxed`]'s cloud with its images: the cloud, its cells,
    /// its fluid rows and the operator.
    fn built(nx: usize, jitter: f64) -> (Cloud, CellList, Vec<usize>, stable::Built<2>) {
        let (lat, mut cloud, lines) = boxed(nx, 10, jitter);
        let sides = std::array::from_fn(|k| SideLines {
            mirrors: true,
            lines: &lines[k],
        });
        let mirrors = place_images(&lat, sides, &mut cloud);
        let kernel = CubicSpline::plane(1.45);
        let cells = CellList::new(&cloud, kernel.support());
        let fluid = lat.fluid();
        let built = stable::build(&kernel, &cloud, &cells, &fluid, &mirrors, 1.0);
        (cloud, cells, fluid, built)
    }

    #[test]
    fn on_a_walled_lattice_the_start_meets_every_condition_and_stays() {
        let (cloud, cells, fluid, built) = built(12, 0.0);
        let kernel = CubicSpline::plane(1.45);
        assert_eq!(built.iterations, 0, "residual {}", built.residual);
        let full = Weights::build(Derivative::CspmFull, &kernel, &cloud, &cells, &fluid);
        for d in 0..2 {
            for (a, b) in built.weights.w[d].iter().zip(&full.w[d]) {
                assert!((a - b).abs() < 1e-12, "{a} {b}");
            }
        }
    }

    #[test]
    fn in_a_jittered_box_the_conditions_hold() {
        let (_, _, _, built) = built(40, 0.3);
        assert!(
            built.residual < 1e-9,
            "residual {} after {}",
            built.residual,
            built.iterations
        );
    }
}
