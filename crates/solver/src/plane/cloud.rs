//! Where a 2D run's particles start (`numerics.cloud`): the lattice (`lattice`,
//! the default), or a blue-noise cloud relaxed to even spacing (`relaxed`), each
//! then moved by `numerics.jitter`. Both are seeded by `numerics.seed` and keep the
//! lattice's particle count, volumes and index layout (the sides address
//! particles by lattice index): only the interior fluid particles move, the
//! boundary rows stay on the walls and the virtual rows where the lattice puts
//! them.
//!
//! The relaxed cloud: every interior particle drawn uniformly in the square of
//! side dx about its site (a stratified sample, the seed's first draws), then
//! [`RELAX_STEPS`] Jacobi steps of a short-range repulsion, each interior
//! particle pushed away from every particle closer than dx by [`PUSH`] of the
//! overlap (`PUSH (dx - r)` along the pair), the wall rows fixed. Particles dx or
//! farther apart do not interact, so the steps even out the close pairs the draw
//! made without pulling the cloud onto a lattice. Through the relaxation each
//! particle stays within [`REACH`] dx of its site along each axis (at least
//! dx / 2 from a wall, the lattice index still finds it), which makes the 3 x 3
//! sites around a particle's the only ones within dx of it: the neighbours come
//! from the lattice's cells, exactly. The jitter then moves it as it moves a
//! lattice particle (the seed's next draws).

use rayon::prelude::*;

use super::lattice::Lattice;
use super::operators::Cloud;
use crate::scene::{CloudKind, Numerics};

/// Steps of the relaxation.
pub(crate) const RELAX_STEPS: usize = 16;

/// The fraction of a pair's overlap `dx - r` each of the two moves per step:
/// below a half, so a lone pair does not overshoot.
pub(crate) const PUSH: f64 = 0.3;

/// How far a relaxed particle may move from its lattice site along each axis, a
/// fraction of dx (the draw's reach too).
pub(crate) const REACH: f64 = 0.5;

/// Places the interior fluid particles of `cloud`, the lattice `lat` builds,
/// as `n` asks: for a `relaxed` cloud drawn about their sites and relaxed, then
/// moved by the jitter (uniform draws in [-1, 1) times jitter dx, x then y,
/// particle by particle row by row).
pub(crate) fn place(cloud: &mut Cloud, lat: &Lattice, n: &Numerics) {
    use rand_core::{Rng, SeedableRng};
    let mut rng = rand_xorshift::XorShiftRng::seed_from_u64(n.seed);
    let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
    let dx = lat.dx;
    // The boundary rows stay on the walls, as the 1D end particles do.
    let mut shift = |cloud: &mut Cloud, by: f64| {
        for iy in 1..lat.ny as isize - 1 {
            for ix in 1..lat.nx as isize - 1 {
                let i = lat.index(ix, iy);
                cloud.pos[0][i] += by * dx * u();
                cloud.pos[1][i] += by * dx * u();
            }
        }
    };
    if n.cloud == CloudKind::Relaxed {
        shift(cloud, REACH);
        relax(cloud, lat, RELAX_STEPS);
    }
    if n.jitter > 0.0 {
        shift(cloud, n.jitter);
    }
}

/// `steps` Jacobi steps of the repulsion (module doc) on the interior fluid
/// particles; every particle's push is summed over its 3 x 3 sites in one order,
/// so the result does not depend on the threads.
fn relax(cloud: &mut Cloud, lat: &Lattice, steps: usize) {
    let (nx, ny, dx) = (lat.nx, lat.ny, lat.dx);
    if nx < 3 || ny < 3 {
        return;
    }
    let width = nx - 2;
    let reach = REACH * dx;
    let mut push = vec![[0.0f64; 2]; width * (ny - 2)];
    for _ in 0..steps {
        let [x, y] = &cloud.pos;
        push.par_chunks_mut(width).enumerate().for_each(|(r, row)| {
            let iy = r as isize + 1;
            for (c, out) in row.iter_mut().enumerate() {
                let ix = c as isize + 1;
                let i = lat.index(ix, iy);
                let mut d = [0.0; 2];
                for jy in iy - 1..=iy + 1 {
                    for jx in ix - 1..=ix + 1 {
                        let j = lat.index(jx, jy);
                        let (ex, ey) = (x[i] - x[j], y[i] - y[j]);
                        let r = ex.hypot(ey);
                        if j != i && r < dx && r > 0.0 {
                            let f = PUSH * (dx - r) / r;
                            d[0] += f * ex;
                            d[1] += f * ey;
                        }
                    }
                }
                *out = d;
            }
        });
        for iy in 1..ny - 1 {
            for ix in 1..nx - 1 {
                let i = lat.index(ix as isize, iy as isize);
                let d = push[(iy - 1) * width + ix - 1];
                let site = [lat.x_min + ix as f64 * dx, lat.y_min + iy as f64 * dx];
                for a in 0..2 {
                    let moved = cloud.pos[a][i] + d[a];
                    cloud.pos[a][i] = moved.clamp(site[a] - reach, site[a] + reach);
                }
            }
        }
    }
}

/// How even and how disordered a cloud's fluid particles are, distances over dx.
#[cfg(test)]
#[derive(Debug, Clone, Copy)]
pub(crate) struct Quality {
    /// The least distance between two fluid particles.
    pub min_pair: f64,
    /// The mean distance of an interior particle to its nearest fluid neighbour.
    pub nn_mean: f64,
    /// The spread of those distances: their standard deviation over their mean.
    pub nn_spread: f64,
    /// The root mean square distance of an interior particle from its site.
    pub offset: f64,
}

#[cfg(test)]
impl Quality {
    /// Measured over the fluid particles of `cloud` on `lat`: each interior
    /// particle's nearest neighbour among the fluid particles of the 7 x 7 sites
    /// around its own (within half a dx of their sites, those beyond are farther
    /// than any of the nearest eight can be).
    pub(crate) fn of(cloud: &Cloud, lat: &Lattice) -> Self {
        let (nx, ny, dx) = (lat.nx as isize, lat.ny as isize, lat.dx);
        let at = |ix: isize, iy: isize| {
            let i = lat.index(ix, iy);
            [cloud.pos[0][i], cloud.pos[1][i]]
        };
        let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]) / dx;
        let (mut min_pair, mut nn, mut offset) = (f64::INFINITY, Vec::new(), 0.0);
        for iy in 0..ny {
            for ix in 0..nx {
                let mut near = f64::INFINITY;
                for jy in (iy - 3).max(0)..(iy + 4).min(ny) {
                    for jx in (ix - 3).max(0)..(ix + 4).min(nx) {
                        if (jx, jy) != (ix, iy) {
                            near = near.min(dist(at(ix, iy), at(jx, jy)));
                        }
                    }
                }
                min_pair = min_pair.min(near);
                if ix > 0 && iy > 0 && ix + 1 < nx && iy + 1 < ny {
                    nn.push(near);
                    let site = [lat.x_min + ix as f64 * dx, lat.y_min + iy as f64 * dx];
                    offset += dist(at(ix, iy), site).powi(2);
                }
            }
        }
        let count = nn.len() as f64;
        let nn_mean = nn.iter().sum::<f64>() / count;
        let var = nn.iter().map(|d| (d - nn_mean).powi(2)).sum::<f64>() / count;
        Self {
            min_pair,
            nn_mean,
            nn_spread: var.sqrt() / nn_mean,
            offset: (offset / count).sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 41 x 41 lattice at dx 0.5 from (-10, -10), three virtual rows a side.
    fn lattice() -> Lattice {
        Lattice {
            nx: 41,
            ny: 41,
            pad: 3,
            dx: 0.5,
            x_min: -10.0,
            y_min: -10.0,
        }
    }

    fn numerics(cloud: CloudKind, jitter: f64, seed: u64) -> Numerics {
        Numerics {
            cloud,
            jitter,
            seed,
            ..Numerics::default()
        }
    }

    fn placed(lat: &Lattice, n: &Numerics) -> Cloud {
        let mut c = lat.cloud();
        place(&mut c, lat, n);
        c
    }

    /// The jitter as `Plane::new` applied it before this module, kept here as
    /// the reference: the lattice cloud is it to the bit.
    fn jittered_as_before(lat: &Lattice, jitter: f64, seed: u64) -> Cloud {
        use rand_core::{Rng, SeedableRng};
        let mut cloud = lat.cloud();
        let dx = lat.dx;
        let mut rng = rand_xorshift::XorShiftRng::seed_from_u64(seed);
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        for iy in 1..lat.ny as isize - 1 {
            for ix in 1..lat.nx as isize - 1 {
                let i = lat.index(ix, iy);
                cloud.pos[0][i] += jitter * dx * u();
                cloud.pos[1][i] += jitter * dx * u();
            }
        }
        cloud
    }

    fn bits(c: &Cloud) -> Vec<u64> {
        c.pos
            .iter()
            .flatten()
            .chain(&c.vol)
            .map(|x| x.to_bits())
            .collect()
    }

    #[test]
    fn the_lattice_cloud_is_the_jitter_as_it_was_to_the_bit() {
        let lat = lattice();
        for (jitter, seed) in [(0.0, 1), (0.1, 1), (0.25, 7), (0.4, 123)] {
            let c = placed(&lat, &numerics(CloudKind::Lattice, jitter, seed));
            assert_eq!(bits(&c), bits(&jittered_as_before(&lat, jitter, seed)));
        }
        // And its digest, pinned: the draws of the seed, in the same order.
        let c = placed(&lat, &numerics(CloudKind::Lattice, 0.3, 5));
        let digest = bits(&c).iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b).wrapping_mul(0x100_0000_01b3)
        });
        assert_eq!(digest, PINNED_JITTER_DIGEST, "{digest:#x}");
    }

    const PINNED_JITTER_DIGEST: u64 = 0x8cdc_fa07_a2d0_ffb1;

    #[test]
    fn the_lattice_is_the_relaxations_fixed_point() {
        let lat = lattice();
        let mut c = lat.cloud();
        relax(&mut c, &lat, RELAX_STEPS);
        assert_eq!(bits(&c), bits(&lat.cloud()));
    }

    /// The quality of each cloud (docs/scenes.md "Particle clouds" prints these).
    #[test]
    fn a_relaxed_cloud_is_evenly_spaced_and_off_the_lattice() {
        let lat = lattice();
        for seed in [1, 2, 3] {
            let q =
                |cloud, jitter| Quality::of(&placed(&lat, &numerics(cloud, jitter, seed)), &lat);
            // The draw it starts from, unrelaxed.
            let drawn = Quality::of(&drawn(&lat, seed), &lat);
            let relaxed = q(CloudKind::Relaxed, 0.0);
            println!("seed {seed}: drawn {drawn:?}");
            for jitter in [0.0, 0.1, 0.2, 0.3, 0.4] {
                println!(
                    "seed {seed} jitter {jitter}: lattice {:?}, relaxed {:?}",
                    q(CloudKind::Lattice, jitter),
                    q(CloudKind::Relaxed, jitter)
                );
            }
            // Even: no close pairs, the nearest neighbours all near dx...
            assert!(relaxed.min_pair > 0.75, "{relaxed:?}");
            assert!(
                relaxed.nn_mean > 0.94 && relaxed.nn_mean < 1.0,
                "{relaxed:?}"
            );
            assert!(relaxed.nn_spread < 0.04, "{relaxed:?}");
            // ...far more than the draw, or a lattice jittered as far off its sites...
            let jittered = q(CloudKind::Lattice, 0.4);
            assert!(
                relaxed.min_pair > 5.0 * drawn.min_pair,
                "{relaxed:?} {drawn:?}"
            );
            assert!(
                relaxed.nn_spread < 0.2 * jittered.nn_spread,
                "{relaxed:?} {jittered:?}"
            );
            // ...and off the lattice, not pulled back onto it.
            assert!(
                relaxed.offset > 0.25 && drawn.offset > 0.35,
                "{relaxed:?} {drawn:?}"
            );
        }
    }

    /// The draw a relaxed cloud of `seed` starts from: `place` without the
    /// relaxation.
    fn drawn(lat: &Lattice, seed: u64) -> Cloud {
        use rand_core::{Rng, SeedableRng};
        let mut cloud = lat.cloud();
        let mut rng = rand_xorshift::XorShiftRng::seed_from_u64(seed);
        let mut u = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        for iy in 1..lat.ny as isize - 1 {
            for ix in 1..lat.nx as isize - 1 {
                let i = lat.index(ix, iy);
                cloud.pos[0][i] += REACH * lat.dx * u();
                cloud.pos[1][i] += REACH * lat.dx * u();
            }
        }
        cloud
    }

    #[test]
    fn a_relaxed_cloud_keeps_walls_virtual_rows_and_sites_and_is_its_seeds() {
        let lat = lattice();
        let l = lat.cloud();
        let (nx, ny, pad) = (lat.nx as isize, lat.ny as isize, lat.pad as isize);
        for jitter in [0.0, 0.4] {
            let n = numerics(CloudKind::Relaxed, jitter, 9);
            let c = placed(&lat, &n);
            assert_eq!(bits(&c), bits(&placed(&lat, &n)), "reproducible");
            assert_ne!(
                bits(&c),
                bits(&placed(&lat, &numerics(CloudKind::Relaxed, jitter, 10)))
            );
            // Within dx / 2 of its site, and the jitter beyond; inside the walls.
            let reach = (REACH + jitter) * lat.dx;
            for iy in -pad..ny + pad {
                for ix in -pad..nx + pad {
                    let i = lat.index(ix, iy);
                    let interior = ix > 0 && iy > 0 && ix + 1 < nx && iy + 1 < ny;
                    for a in 0..2 {
                        let (x, site) = (c.pos[a][i], l.pos[a][i]);
                        if interior {
                            assert!((x - site).abs() <= reach, "{ix} {iy}");
                            assert!(x > -10.0 && x < 10.0, "{ix} {iy} outside");
                        } else {
                            assert_eq!(x.to_bits(), site.to_bits(), "{ix} {iy} moved");
                        }
                    }
                }
            }
            assert_eq!(
                bits(&c)[c.pos[0].len() * 2..],
                bits(&l)[l.pos[0].len() * 2..],
                "volumes"
            );
            // The same on one thread and on two.
            let on = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| bits(&placed(&lat, &n)))
            };
            assert_eq!(on(1), on(2));
        }
        // The jitter moves the relaxed cloud of its seed by the seed's next draws.
        let (still, shaken) = (
            placed(&lat, &numerics(CloudKind::Relaxed, 0.0, 9)),
            placed(&lat, &numerics(CloudKind::Relaxed, 0.2, 9)),
        );
        let most = still.pos[0]
            .iter()
            .zip(&shaken.pos[0])
            .chain(still.pos[1].iter().zip(&shaken.pos[1]))
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs() / lat.dx));
        assert!(most <= 0.2 + 1e-12 && most > 0.19, "{most}");
    }
}
