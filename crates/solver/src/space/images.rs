//! Images about straight walls, axis by axis: a wall's parity (`Mirror`) and
//! the image centres of a point between two walls on one axis (`images_1d`). A
//! box's images in any dimension are the products of its axes' (the pulse's
//! exact solution between walls, in the plane and in space).

/// A wall's parity for the images: rigid walls reflect p with the same sign, soft
/// walls with the opposite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mirror {
    /// p even, normal velocity odd.
    Rigid,
    /// p odd, normal velocity even.
    Soft,
}

impl Mirror {
    /// The sign an image of p takes.
    pub fn sign(self) -> f64 {
        match self {
            Mirror::Rigid => 1.0,
            Mirror::Soft => -1.0,
        }
    }
}

/// Images of a point source at `c` between walls at `lo` and `hi` on one axis
/// (either wall may be absent), out to `reach` beyond the interval: `(position,
/// sign, flips)` with `flips` whether the image is mirrored (its velocity along
/// the axis reversed).
pub fn images_1d(
    c: f64,
    lo: Option<(f64, Mirror)>,
    hi: Option<(f64, Mirror)>,
    reach: f64,
) -> Vec<(f64, f64, bool)> {
    let mut out = vec![(c, 1.0, false)];
    match (lo, hi) {
        (None, None) => {}
        (Some((a, m)), None) | (None, Some((a, m))) => out.push((2.0 * a - c, m.sign(), true)),
        (Some((a, ma)), Some((b, mb))) => {
            // Reflections about a then b translate by 2 (b - a) with sign
            // sa sb; every image is T^k c or T^k R_a c.
            let period = 2.0 * (b - a);
            let s = ma.sign() * mb.sign();
            let far = |y: f64| y < a - reach || y > b + reach;
            for k in 1.. {
                let mut any = false;
                for kk in [k as f64, -(k as f64)] {
                    let sign = s.powi(k);
                    let y = c + kk * period;
                    if !far(y) {
                        out.push((y, sign, false));
                        any = true;
                    }
                }
                if !any && k > 1 {
                    break;
                }
            }
            for k in 0i32.. {
                let mut any = false;
                let ks: &[i32] = if k == 0 { &[0] } else { &[k, -k] };
                for &kk in ks {
                    let y = 2.0 * a - c + kk as f64 * period;
                    if !far(y) {
                        out.push((y, ma.sign() * s.powi(kk.abs()), true));
                        any = true;
                    }
                }
                if !any && k > 1 {
                    break;
                }
            }
        }
    }
    out
}
