//! `cspm-stable` in the plane: the images of a disordered cloud placed where
//! they mirror (the virtual rows of a wall hold the reflections of the fluid's
//! jittered particles, not lattice points), the operator of
//! [`crate::space::stable`] over them, the particles' volumes as the cloud's
//! Voronoi cells, and the cloud's own stability limit.

use rayon::prelude::*;

use super::lattice::Lattice;
use super::operators::{CellList, Cloud, Weights};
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

/// Sets every particle's volume to the area of its Voronoi cell, where the cell
/// is closed by the particles around it (the outermost virtual rows, open to
/// the outside, keep the lattice's `dx^2`).
///
/// Why: the operator's linear conditions `sum_j S_ij (x_j - x_i) = V_i I` on
/// skew weights tie the volumes to the cloud. In 1D with nearest neighbours
/// they force `V_i = (x_{i+1} - x_{i-1}) / 2`, the dual cell; with the
/// lattice's `dx^2` on a disordered cloud the least change to the start has to
/// bend far from it to meet them. Measured on pulse2d (jitter 0.2, dx 0.2 to
/// 0.05): the cloud's limit rose from 1.88 to 2.72 (the lattice's 2.73) and the
/// error at dx 0.05 fell from 1.71 to 1.27 times the lattice's
/// (docs/validation/two-dimensions.md).
pub(super) fn voronoi_volumes(cloud: &mut Cloud, dx: f64) {
    // Cells of 3 dx: the 3 x 3 around a particle hold every particle within
    // 3 dx of it, which closes any cell whose corners are within 1.5 dx (a
    // disordered cloud's are within about 1.1 dx).
    let reach = 3.0 * dx;
    let cells = CellList::new(cloud, reach);
    let area: Vec<Option<f64>> = (0..cloud.len())
        .into_par_iter()
        .map_init(Vec::new, |near, i| {
            voronoi_area(cloud, &cells, i, reach, near)
        })
        .collect();
    for (v, a) in cloud.vol.iter_mut().zip(area) {
        if let Some(a) = a {
            *v = a;
        }
    }
}

/// The area of particle `i`'s Voronoi cell, clipped from a square by the
/// bisectors of its neighbours nearest first; `None` if particles farther than
/// `reach` could still cut it.
fn voronoi_area(
    cloud: &Cloud,
    cells: &CellList,
    i: usize,
    reach: f64,
    near: &mut Vec<usize>,
) -> Option<f64> {
    let [x, y] = &cloud.pos;
    let (xi, yi) = (x[i], y[i]);
    cells.around([xi, yi], near);
    let mut by_distance: Vec<(f64, f64, f64)> = near
        .iter()
        .filter(|&&j| j != i)
        .map(|&j| {
            let (ex, ey) = (x[j] - xi, y[j] - yi);
            (ex * ex + ey * ey, ex, ey)
        })
        .filter(|&(r2, _, _)| r2 <= reach * reach)
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Relative to the particle: the start is the square of side 2 reach.
    let mut poly = vec![
        [-reach, -reach],
        [reach, -reach],
        [reach, reach],
        [-reach, reach],
    ];
    let corner = |poly: &[[f64; 2]]| {
        poly.iter()
            .map(|q| q[0] * q[0] + q[1] * q[1])
            .fold(0.0, f64::max)
    };
    let mut far = corner(&poly);
    let mut next = Vec::with_capacity(16);
    for &(r2, ex, ey) in &by_distance {
        // A particle farther than twice the farthest corner cannot cut.
        if r2 > 4.0 * far {
            break;
        }
        // Keep the points q with q . e <= |e|^2 / 2, this side of the bisector.
        let side = |q: &[f64; 2]| q[0] * ex + q[1] * ey - 0.5 * r2;
        next.clear();
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            let (fa, fb) = (side(&a), side(&b));
            if fa <= 0.0 {
                next.push(a);
            }
            if (fa <= 0.0) != (fb <= 0.0) {
                let t = fa / (fa - fb);
                next.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        std::mem::swap(&mut poly, &mut next);
        far = corner(&poly);
    }
    if 4.0 * far > reach * reach {
        return None;
    }
    let mut twice = 0.0;
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        twice += a[0] * b[1] - b[0] * a[1];
    }
    Some(0.5 * twice)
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
        if jitter > 0.0 {
            voronoi_volumes(&mut cloud, 1.0);
        }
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
        let start = stable::start(&kernel, &cloud, &cells, &fluid);
        for d in 0..2 {
            for (a, b) in built.weights.w[d].iter().zip(&start.w[d]) {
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

    /// The Voronoi cells of a walled box tile it: the fluid's cells, a wall
    /// row's half and a corner's quarter (its images make its cell symmetric
    /// about the walls), add up to the box; on the lattice each is dx^2.
    #[test]
    fn the_voronoi_cells_of_a_walled_box_tile_it() {
        for jitter in [0.0, 0.2, 0.4] {
            let (nx, ny) = (14, 10);
            let (lat, mut cloud, lines) = boxed(nx, ny, jitter);
            let sides = std::array::from_fn(|k| SideLines {
                mirrors: true,
                lines: &lines[k],
            });
            place_images(&lat, sides, &mut cloud);
            voronoi_volumes(&mut cloud, 1.0);
            let mut total = 0.0;
            let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
            for iy in 0..ny {
                for ix in 0..nx {
                    let half = |edge: bool| if edge { 0.5 } else { 1.0 };
                    let share = half(ix == 0 || ix + 1 == nx) * half(iy == 0 || iy + 1 == ny);
                    let v = cloud.vol[lat.index(ix as isize, iy as isize)];
                    total += share * v;
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
            let area = ((nx - 1) * (ny - 1)) as f64;
            assert!(
                (total - area).abs() < 1e-10 * area,
                "jitter {jitter}: {total} against {area}"
            );
            if jitter == 0.0 {
                assert!(
                    (lo - 1.0).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12,
                    "{lo} {hi}"
                );
            } else {
                assert!(
                    lo > 0.2 && hi < 2.5 && hi - lo > 0.1,
                    "jitter {jitter}: {lo} to {hi}"
                );
            }
        }
    }
}
