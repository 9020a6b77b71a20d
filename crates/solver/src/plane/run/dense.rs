//! The lattice stencil laid out dense: on an undisturbed lattice every offset
//! of the stencil lies in a square of `N x N` about the particle (`N` = 3 at
//! h/dx below 1.5, 5 below 2.5), and the x weights vanish in its middle column
//! and the y weights in its middle row (the kernel's gradient is along the
//! offset), but for the centre. A block's sums then read each of the square's rows as one window of
//! the field and take every term at an index known when compiling: no loop over
//! the terms and no bounds check a term, a third fewer instructions than the
//! sparse terms (BENCHMARKS.md "2D step"). The terms are taken in the sparse
//! order (rows of the square, then columns), with exact zeros where the sparse
//! stencil has no term: adding `0 x` (±0) to a sum leaves its bits (a sum that
//! starts at +0 is never -0), so the results are the sparse kernels' to the bit.

use super::WIDE;

/// Weights by `[row][column]` of the square, row-major from offset (-N/2, -N/2).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Square<const N: usize> {
    wx: [[f64; N]; N],
    wy: [[f64; N]; N],
}

/// The gradient and divergence dense, at the square that holds them (boxed
/// whole where a run keeps it).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)]
pub(super) enum Dense {
    N3 { grad: Square<3>, div: Square<3> },
    N5 { grad: Square<5>, div: Square<5> },
}

/// `(row, column)` offsets of index offset `o` on rows `w` wide, if within `r`.
fn split(o: isize, w: usize, r: usize) -> Option<(usize, usize)> {
    let (w, r) = (w as isize, r as isize);
    let s = o + r * w + r;
    let (row, col) = (s.div_euclid(w), s.rem_euclid(w));
    (s >= 0 && row <= 2 * r && col <= 2 * r).then_some((row as usize, col as usize))
}

impl<const N: usize> Square<N> {
    /// The square of `x` and `y` terms `(offset, weight)`, if each list is in
    /// row-major order inside the square and misses the middle column (x) and
    /// row (y) but for the centre (the particle's own weight, the roundoff of
    /// the others' sum, 1e-13 of them and kept).
    fn of(x: &[(isize, f64)], y: &[(isize, f64)], w: usize) -> Option<Self> {
        let r = N / 2;
        let mut sq = Self {
            wx: [[0.0; N]; N],
            wy: [[0.0; N]; N],
        };
        for (terms, out, middle_col) in [(x, &mut sq.wx, true), (y, &mut sq.wy, false)] {
            let mut last = None;
            for &(o, wt) in terms {
                let (row, col) = split(o, w, r)?;
                // Off the centre, the middle column has no x weight and the
                // middle row no y weight.
                let structural_zero = if middle_col {
                    col == r && row != r
                } else {
                    row == r && col != r
                };
                if structural_zero || last.is_some_and(|l| l >= o) {
                    return None;
                }
                last = Some(o);
                out[row][col] = wt;
            }
        }
        Some(sq)
    }
}

impl Dense {
    /// The dense stencils of the sparse gradient `(offset, x weight, y weight)`
    /// and divergence `[x terms, y terms]` on rows `w` wide, if both fit a square.
    pub(super) fn of(
        grad: &[(isize, f64, f64)],
        div: &[Vec<(isize, f64)>; 2],
        w: usize,
    ) -> Option<Self> {
        // The gradient's sparse terms carry a zero for a component at the middle
        // column or row (one load serves both): drop those.
        let (gx, gy): (Vec<_>, Vec<_>) = (
            grad.iter()
                .filter(|t| t.1 != 0.0)
                .map(|t| (t.0, t.1))
                .collect(),
            grad.iter()
                .filter(|t| t.2 != 0.0)
                .map(|t| (t.0, t.2))
                .collect(),
        );
        if let (Some(grad), Some(div)) = (Square::of(&gx, &gy, w), Square::of(&div[0], &div[1], w))
        {
            return Some(Dense::N3 { grad, div });
        }
        let (grad, div) = (Square::of(&gx, &gy, w)?, Square::of(&div[0], &div[1], w)?);
        Some(Dense::N5 { grad, div })
    }
}

/// The gradient's two sums over the [`WIDE`] particles from `at` (rows `w`
/// wide); `L` is `WIDE + N - 1`, a row's window.
#[inline(always)]
pub(super) fn gradient<const N: usize, const L: usize>(
    sq: &Square<N>,
    p: &[f64],
    at: usize,
    w: usize,
) -> ([f64; WIDE], [f64; WIDE]) {
    let r = N / 2;
    let (mut ax, mut ay) = ([0.0; WIDE], [0.0; WIDE]);
    for row in 0..N {
        let s = at + row * w - r * w - r;
        let win: &[f64; L] = p[s..s + L].try_into().expect("a window");
        for col in 0..N {
            if col != r || row == r {
                let wt = sq.wx[row][col];
                for l in 0..WIDE {
                    ax[l] += wt * win[col + l];
                }
            }
            if row != r || col == r {
                let wt = sq.wy[row][col];
                for l in 0..WIDE {
                    ay[l] += wt * win[col + l];
                }
            }
        }
    }
    (ax, ay)
}

/// The divergence's sum over the `B` particles from `at`: the x terms, then
/// the y terms, as the sparse kernel; `L` is `B + N - 1`.
#[inline(always)]
pub(super) fn divergence<const N: usize, const B: usize, const L: usize>(
    sq: &Square<N>,
    vx: &[f64],
    vy: &[f64],
    at: usize,
    w: usize,
) -> [f64; B] {
    let r = N / 2;
    let mut a = [0.0; B];
    for row in 0..N {
        let s = at + row * w - r * w - r;
        let win: &[f64; L] = vx[s..s + L].try_into().expect("a window");
        for col in 0..N {
            if col != r || row == r {
                let wt = sq.wx[row][col];
                for l in 0..B {
                    a[l] += wt * win[col + l];
                }
            }
        }
    }
    for row in 0..N {
        let s = at + row * w - r * w - r;
        let win: &[f64; L] = vy[s..s + L].try_into().expect("a window");
        for col in 0..N {
            if row != r || col == r {
                let wt = sq.wy[row][col];
                for l in 0..B {
                    a[l] += wt * win[col + l];
                }
            }
        }
    }
    a
}
