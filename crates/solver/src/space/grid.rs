//! A cubic lattice in `D` dimensions with `pad` layers of virtual particles
//! beyond each side, stored with the first axis fastest, and the walls' image
//! rules. A wall sits on the boundary layer; its virtual layers mirror the fluid
//! about it: rigid, p even, normal velocity odd, tangential even; soft, p odd,
//! normal velocity even, tangential odd. The axes are mirrored in order, each
//! over the virtual layers the earlier axes filled, so an edge or a corner
//! between walls takes the double (triple) image.

// An axis indexes several arrays at once (positions, weights, sums): index
// loops over `0..D` say so more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

use super::images::Mirror;
use super::operators::Cloud;

/// The lattice: `n[d]` fluid particles along axis d at spacing `dx` from `lo`,
/// boundary layers on the sides, `pad` virtual layers beyond each.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid<const D: usize> {
    /// Fluid particles by axis (walls included).
    pub n: [usize; D],
    /// Virtual layers beyond each side.
    pub pad: usize,
    /// Spacing, m.
    pub dx: f64,
    /// The first fluid particle's position, m.
    pub lo: [f64; D],
}

impl<const D: usize> Grid<D> {
    /// Stored particles along axis d (fluid and virtual).
    pub fn width(&self, d: usize) -> usize {
        self.n[d] + 2 * self.pad
    }

    /// The index step of one particle along each axis.
    pub fn strides(&self) -> [usize; D] {
        let mut s = [1; D];
        for d in 1..D {
            s[d] = s[d - 1] * self.width(d - 1);
        }
        s
    }

    /// Stored particles.
    pub fn len(&self) -> usize {
        (0..D).map(|d| self.width(d)).product()
    }

    /// Whether the lattice stores no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The index of the fluid lattice point `i` (negative and past the end for
    /// virtual particles, down to `-pad`).
    pub fn index(&self, i: [isize; D]) -> usize {
        let s = self.strides();
        (0..D)
            .map(|d| (i[d] + self.pad as isize) as usize * s[d])
            .sum()
    }

    /// The index offset of the lattice vector `o`.
    pub fn offset(&self, o: [isize; D]) -> isize {
        let s = self.strides();
        (0..D).map(|d| o[d] * s[d] as isize).sum()
    }

    /// Every particle's position and volume, in index order.
    pub fn cloud(&self) -> Cloud<D> {
        let mut c = Cloud::default();
        let vol = self.dx.powi(D as i32);
        let total = self.len();
        for i in 0..total {
            let mut rest = i;
            let x: [f64; D] = std::array::from_fn(|d| {
                let k = rest % self.width(d);
                rest /= self.width(d);
                self.lo[d] + (k as f64 - self.pad as f64) * self.dx
            });
            c.push(x, vol);
        }
        c
    }

    /// The fluid particles' lines along the first axis: the index of each line's
    /// first particle, in index order (the line is `n[0]` particles long).
    pub fn lines(&self) -> Vec<usize> {
        let mut out = Vec::new();
        odometer(&self.n[1..], |rest| {
            let mut i = [0isize; D];
            for (d, &k) in rest.iter().enumerate() {
                i[d + 1] = k as isize;
            }
            out.push(self.index(i));
        });
        out
    }

    /// Fills the virtual particles of the walls (`walls[d]`: the low and the high
    /// side of axis d, `None` where not a wall) from the fluid: p, and the
    /// velocity by axis when given.
    pub fn mirror(
        &self,
        walls: &[[Option<Mirror>; 2]; D],
        mut p: Option<&mut [f64]>,
        mut v: Option<&mut [Vec<f64>; D]>,
    ) {
        let s = self.strides();
        let pad = self.pad as isize;
        for a in 0..D {
            // The other axes: earlier ones over their virtual layers too (filled
            // already), later ones over the fluid.
            let span: Vec<(isize, isize)> = (0..D)
                .filter(|&b| b != a)
                .map(|b| {
                    if b < a {
                        (-pad, self.n[b] as isize + pad)
                    } else {
                        (0, self.n[b] as isize)
                    }
                })
                .collect();
            for (side, wall) in walls[a].iter().enumerate() {
                let Some(m) = wall else { continue };
                let sign = match m {
                    Mirror::Rigid => 1.0,
                    Mirror::Soft => -1.0,
                };
                let (at, out) = if side == 0 {
                    (0, -1)
                } else {
                    (self.n[a] as isize - 1, 1)
                };
                let lens: Vec<usize> = span.iter().map(|&(lo, hi)| (hi - lo) as usize).collect();
                odometer(&lens, |k| {
                    let mut i = [0isize; D];
                    let mut t = 0;
                    for (b, x) in i.iter_mut().enumerate() {
                        if b != a {
                            *x = span[t].0 + k[t] as isize;
                            t += 1;
                        }
                    }
                    i[a] = at;
                    let wall_at = self.index(i) as isize;
                    for q in 1..=pad {
                        let g = (wall_at + out * q * s[a] as isize) as usize;
                        let f = (wall_at - out * q * s[a] as isize) as usize;
                        if let Some(p) = p.as_deref_mut() {
                            p[g] = sign * p[f];
                        }
                        if let Some(v) = v.as_deref_mut() {
                            for (b, v) in v.iter_mut().enumerate() {
                                let parity = if b == a { -sign } else { sign };
                                v[g] = parity * v[f];
                            }
                        }
                    }
                });
            }
        }
    }
}

/// Calls `f` with every index tuple below `lens`, the first fastest.
fn odometer(lens: &[usize], mut f: impl FnMut(&[usize])) {
    if lens.contains(&0) {
        return;
    }
    let mut k = vec![0usize; lens.len()];
    loop {
        f(&k);
        let mut d = 0;
        loop {
            if d == lens.len() {
                return;
            }
            k[d] += 1;
            if k[d] < lens[d] {
                break;
            }
            k[d] = 0;
            d += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::space::images::images_1d;

    /// The image rules reproduce what the exact images say: a field built as a
    /// sum of image sources about the walls of a box is its own mirror, edges
    /// and corners included.
    #[test]
    fn mirrored_fields_are_the_image_sums_in_a_box() {
        let g = Grid::<3> {
            n: [9, 7, 6],
            pad: 3,
            dx: 0.5,
            lo: [0.0; 3],
        };
        let c = g.cloud();
        let ext = [4.0, 3.0, 2.5];
        let ms = [Mirror::Rigid, Mirror::Soft, Mirror::Rigid];
        let centre = [1.3, 1.1, 0.9];
        let axes: Vec<Vec<(f64, f64, bool)>> = (0..3)
            .map(|a| images_1d(centre[a], Some((0.0, ms[a])), Some((ext[a], ms[a])), 10.0))
            .collect();
        // A pulse with a radial velocity away from each image's centre.
        let field = |x: [f64; 3]| {
            let mut out = [0.0; 4];
            for &(cx, sx, _) in &axes[0] {
                for &(cy, sy, _) in &axes[1] {
                    for &(cz, sz, _) in &axes[2] {
                        let e = [x[0] - cx, x[1] - cy, x[2] - cz];
                        let w = sx * sy * sz * (-(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])).exp();
                        out[0] += w;
                        for d in 0..3 {
                            out[d + 1] += w * e[d];
                        }
                    }
                }
            }
            out
        };
        let n = g.len();
        let want: Vec<[f64; 4]> = (0..n).map(|i| field(c.at(i))).collect();
        let mut p = vec![0.0; n];
        let mut v = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        for &l in &g.lines() {
            for i in l..l + g.n[0] {
                p[i] = want[i][0];
                for d in 0..3 {
                    v[d][i] = want[i][d + 1];
                }
            }
        }
        let walls = ms.map(|m| [Some(m), Some(m)]);
        g.mirror(&walls, Some(&mut p), Some(&mut v));
        for i in 0..n {
            assert!((p[i] - want[i][0]).abs() < 1e-12, "p at {:?}", c.at(i));
            for d in 0..3 {
                assert!(
                    (v[d][i] - want[i][d + 1]).abs() < 1e-12,
                    "v{d} at {:?}",
                    c.at(i)
                );
            }
        }
        assert_eq!(g.lines().len(), 7 * 6);
        assert_eq!(g.index([0, 0, 0]), 3 + 3 * 15 + 3 * 15 * 13);
        assert_eq!(c.at(g.index([-3, 2, 5])), [-1.5, 1.0, 2.5]);
    }
}
