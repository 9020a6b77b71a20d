//! A square lattice in the plane with `pad` rows of virtual particles beyond each
//! side, stored row by row, and the sides' image rules: the layout a 2D run
//! steps. A side on a wall mirrors the fluid about the wall particles' row (the
//! boundary rows sit on the walls): rigid, p even, normal velocity odd,
//! tangential even; soft, p odd, normal velocity even, tangential odd. Left and
//! right are filled first over the fluid's rows, then bottom and top over every
//! column, so a corner between two walls takes the double image.

use super::exact::Mirror;
use super::operators::Cloud;

/// What a side's virtual particles hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SideRule {
    /// Images of the fluid about a wall.
    Image(Mirror),
    /// Values the caller sets (an incident end's exact wave, or quiet).
    Given,
}

/// The lattice: `nx` by `ny` fluid particles at spacing `dx` from `(x_min,
/// y_min)`, boundary rows on the sides, and `pad` virtual rows beyond each.
#[derive(Debug, Clone, PartialEq)]
pub struct Lattice {
    /// Fluid particles along x (walls included).
    pub nx: usize,
    /// Fluid particles along y.
    pub ny: usize,
    /// Virtual rows beyond each side.
    pub pad: usize,
    /// Spacing, m.
    pub dx: f64,
    /// The first fluid column's x, m.
    pub x_min: f64,
    /// The first fluid row's y, m.
    pub y_min: f64,
}

impl Lattice {
    /// Particles per stored row (fluid and virtual).
    pub fn width(&self) -> usize {
        self.nx + 2 * self.pad
    }

    /// Stored rows.
    pub fn height(&self) -> usize {
        self.ny + 2 * self.pad
    }

    /// The index of fluid column `ix`, row `iy` (negative and past the end for
    /// virtual particles, down to `-pad`).
    pub fn index(&self, ix: isize, iy: isize) -> usize {
        let p = self.pad as isize;
        ((iy + p) * self.width() as isize + ix + p) as usize
    }

    /// Every particle's position and volume.
    pub fn cloud(&self) -> Cloud {
        let mut c = Cloud::default();
        let p = self.pad as isize;
        for iy in -p..self.ny as isize + p {
            for ix in -p..self.nx as isize + p {
                c.pos[0].push(self.x_min + ix as f64 * self.dx);
                c.pos[1].push(self.y_min + iy as f64 * self.dx);
                c.vol.push(self.dx * self.dx);
            }
        }
        c
    }

    /// The fluid particles, row by row.
    pub fn fluid(&self) -> Vec<usize> {
        (0..self.ny as isize)
            .flat_map(|iy| (0..self.nx as isize).map(move |ix| self.index(ix, iy)))
            .collect()
    }

    /// Fills the virtual particles of the image sides (`[left, right, bottom,
    /// top]`) from the fluid: p, and the velocity (vx, vy).
    pub fn mirror(&self, sides: [SideRule; 4], p: &mut [f64], vx: &mut [f64], vy: &mut [f64]) {
        for (k, side) in sides.into_iter().enumerate() {
            if let SideRule::Image(m) = side {
                self.mirror_side(k, m, Some(&mut *p), Some((&mut *vx, &mut *vy)));
            }
        }
    }

    /// One side's images (`k`: 0 left, 1 right, 2 bottom, 3 top), of p and of the
    /// velocity when given: left and right over the fluid's rows, bottom and top
    /// over every column (so after left and right, a corner takes the double
    /// image).
    pub fn mirror_side(
        &self,
        k: usize,
        m: Mirror,
        mut p: Option<&mut [f64]>,
        mut v: Option<(&mut [f64], &mut [f64])>,
    ) {
        let (nx, ny, pad) = (self.nx as isize, self.ny as isize, self.pad as isize);
        let vertical = k < 2;
        let wall = match k {
            0 | 2 => 0,
            1 => nx - 1,
            _ => ny - 1,
        };
        let out = if wall == 0 { -1 } else { 1 };
        let along = if vertical { 0..ny } else { -pad..nx + pad };
        let mut line = Vec::with_capacity(2 * self.pad + 1);
        for t in along {
            line.clear();
            line.extend((-pad..=pad).map(|a| {
                let across = wall + out * a;
                if vertical {
                    self.index(across, t)
                } else {
                    self.index(t, across)
                }
            }));
            let v = v.as_mut().map(|(vx, vy)| (&mut **vx, &mut **vy));
            mirror_line(m, vertical, &line, 0, p.as_deref_mut(), v);
        }
    }
}

/// One line across a wall, `line[pad]` its wall particle and `line[pad + a]`
/// and `line[pad - a]` the particles `a` rows out and in: the virtual ones set
/// to the images of the fluid ones, of p and of the velocity when given
/// (`normal_x`: v_x is the normal component). Element 0 of each field is
/// particle `off`.
pub fn mirror_line(
    m: Mirror,
    normal_x: bool,
    line: &[usize],
    off: usize,
    mut p: Option<&mut [f64]>,
    mut v: Option<(&mut [f64], &mut [f64])>,
) {
    let s = match m {
        Mirror::Rigid => 1.0,
        Mirror::Soft => -1.0,
    };
    let pad = line.len() / 2;
    for a in 1..=pad {
        let (g, f) = (line[pad + a] - off, line[pad - a] - off);
        if let Some(p) = p.as_deref_mut() {
            p[g] = s * p[f];
        }
        if let Some((vx, vy)) = v.as_mut() {
            // Normal velocity odd for a rigid wall, tangential even.
            let (vx, vy): (&mut [f64], &mut [f64]) = (vx, vy);
            let (n, t) = if normal_x { (vx, vy) } else { (vy, vx) };
            n[g] = -s * n[f];
            t[g] = s * t[f];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plane::exact::images_1d;

    fn lattice() -> Lattice {
        Lattice {
            nx: 11,
            ny: 7,
            pad: 3,
            dx: 0.5,
            x_min: 0.0,
            y_min: 0.0,
        }
    }

    #[test]
    fn indices_and_positions_agree() {
        let l = lattice();
        let c = l.cloud();
        assert_eq!(c.pos[0].len(), l.width() * l.height());
        let i = l.index(4, 2);
        assert_eq!((c.pos[0][i], c.pos[1][i]), (2.0, 1.0));
        let g = l.index(-3, 9);
        assert_eq!((c.pos[0][g], c.pos[1][g]), (-1.5, 4.5));
        assert_eq!(l.fluid().len(), 77);
    }

    /// The image rules reproduce what the exact images say: a field built as a
    /// sum of image sources about the walls is its own mirror, corners included.
    #[test]
    fn mirrored_fields_are_the_image_sums_corners_included() {
        let l = lattice();
        let c = l.cloud();
        let (w, h) = (5.0, 3.0);
        for (mx, my) in [
            (Mirror::Rigid, Mirror::Rigid),
            (Mirror::Soft, Mirror::Rigid),
            (Mirror::Soft, Mirror::Soft),
        ] {
            let xs = images_1d(1.3, Some((0.0, mx)), Some((w, mx)), 10.0);
            let ys = images_1d(1.1, Some((0.0, my)), Some((h, my)), 10.0);
            // A pulse with a radial velocity away from each image's centre (an
            // outgoing wave): the image sum is what the walls make of it.
            let field = |x: f64, y: f64| {
                let (mut p, mut u, mut v) = (0.0, 0.0, 0.0);
                for &(cx, sx, _) in &xs {
                    for &(cy, sy, _) in &ys {
                        let (dx, dy) = (x - cx, y - cy);
                        let g = sx * sy * (-(dx * dx + dy * dy)).exp();
                        p += g;
                        u += g * dx;
                        v += g * dy;
                    }
                }
                (p, u, v)
            };
            let n = c.pos[0].len();
            let (mut p, mut vx, mut vy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            let mut want = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for i in 0..n {
                let f = field(c.pos[0][i], c.pos[1][i]);
                (want.0[i], want.1[i], want.2[i]) = f;
            }
            for &i in &l.fluid() {
                (p[i], vx[i], vy[i]) = (want.0[i], want.1[i], want.2[i]);
            }
            l.mirror(
                [
                    SideRule::Image(mx),
                    SideRule::Image(mx),
                    SideRule::Image(my),
                    SideRule::Image(my),
                ],
                &mut p,
                &mut vx,
                &mut vy,
            );
            for i in 0..n {
                assert!(
                    (p[i] - want.0[i]).abs() < 1e-12,
                    "{mx:?}/{my:?} p at ({}, {})",
                    c.pos[0][i],
                    c.pos[1][i]
                );
                assert!(
                    (vx[i] - want.1[i]).abs() < 1e-12 && (vy[i] - want.2[i]).abs() < 1e-12,
                    "{mx:?}/{my:?} v at ({}, {})",
                    c.pos[0][i],
                    c.pos[1][i]
                );
            }
        }
    }
}
