//! The plane: what a 2D CSPM solver is built from. Pure computation, like the
//! rest of the solver.
//!
//! - `operators`: first derivatives over a particle cloud (`cspm` per direction,
//!   `cspm-full` with the 2x2 corrective matrix, `sph`), neighbours from cell
//!   lists, the constant stencil of an undisturbed lattice;
//! - `exact`: the CAA workshop's Gaussian pulse (tabulated per time in r) and its
//!   images about straight rigid or soft walls;
//! - `cloud`: where the particles start (`numerics.cloud`): the lattice moved by
//!   the seeded jitter, or that start relaxed to even spacing (blue noise);
//! - `lattice`: the square lattice with virtual rows beyond each side and the
//!   sides' image rules (p, normal and tangential velocity; corners by double
//!   images).
//!
//! - `dispersion`: the von Neumann analysis of a method's lattice stencils under
//!   the leap-frog (the stability limit, the phase speed by direction);
//! - `run`: the 2D run (the lattice's sides by field, the operators, the
//!   leap-frog on (p, v_x, v_y)) driven by `run`'s shared loop.

pub(crate) mod cloud;
pub mod dispersion;
pub mod exact;
pub mod lattice;
pub mod operators;
pub(crate) mod run;
mod stable;

#[cfg(test)]
mod tests {
    use super::exact::{GaussianPulse, RadialTable};
    use super::operators::{CellList, Cloud, Derivative, Weights};
    use crate::kernel::CubicSpline;
    use crate::metrics::l_error;

    /// The building blocks together: the CAA pulse on [-15, 15]^2 to t = 0.01 s by
    /// the staggered leap-frog over `op`'s weights, on a lattice with three rows of
    /// quiet particles beyond each side (the pulse does not reach them), against
    /// the exact solution. Returns eq. 40 at t_end.
    fn pulse_error(op: Derivative, dx: f64) -> f64 {
        let (c0, rho0, t_end, cfl) = (340.0, 1.0, 0.01, 0.3);
        let pulse = GaussianPulse {
            amplitude: 1.0,
            half_width: 2.0,
            c0,
            rho0,
        };
        let kernel = CubicSpline::plane(1.45 * dx);
        let pad = 3;
        let n = (30.0 / dx).round() as usize + 1 + 2 * pad;
        let mut cloud = Cloud::default();
        for j in 0..n {
            for i in 0..n {
                cloud.pos[0].push(-15.0 + (i as f64 - pad as f64) * dx);
                cloud.pos[1].push(-15.0 + (j as f64 - pad as f64) * dx);
                cloud.vol.push(dx * dx);
            }
        }
        let rows: Vec<usize> = (pad..n - pad)
            .flat_map(|j| (pad..n - pad).map(move |i| j * n + i))
            .collect();
        let cells = CellList::new(&cloud, kernel.support());
        let w = Weights::build(op, &kernel, &cloud, &cells, &rows);
        let steps = (c0 * t_end / (cfl * dx)).ceil() as usize;
        let dt = t_end / steps as f64;
        let total = cloud.pos[0].len();
        let mut p: Vec<f64> = (0..total)
            .map(|i| pulse.at(cloud.pos[0][i].hypot(cloud.pos[1][i]), 0.0).0)
            .collect();
        let (mut vx, mut vy) = (vec![0.0; total], vec![0.0; total]);
        let (mut gx, mut gy, mut div) = (
            vec![0.0; rows.len()],
            vec![0.0; rows.len()],
            vec![0.0; rows.len()],
        );
        let mut kick = |p: &[f64], vx: &mut [f64], vy: &mut [f64], scale: f64| {
            gx.iter_mut().chain(gy.iter_mut()).for_each(|g| *g = 0.0);
            w.grad_add(p, -scale * dt / rho0, &mut gx, &mut gy);
            for (r, &i) in rows.iter().enumerate() {
                vx[i] += gx[r];
                vy[i] += gy[r];
            }
        };
        kick(&p, &mut vx, &mut vy, 0.5);
        for step in 0..steps {
            div.iter_mut().for_each(|d| *d = 0.0);
            w.div_add(&vx, &vy, -dt * rho0 * c0 * c0, &mut div);
            for (r, &i) in rows.iter().enumerate() {
                p[i] += div[r];
            }
            if step + 1 < steps {
                kick(&p, &mut vx, &mut vy, 1.0);
            }
        }
        let table = RadialTable::new(&pulse, t_end, 22.0, 0.01);
        let exact: Vec<f64> = rows
            .iter()
            .map(|&i| table.at(cloud.pos[0][i].hypot(cloud.pos[1][i])).0)
            .collect();
        let got: Vec<f64> = rows.iter().map(|&i| p[i]).collect();
        l_error(&got, &exact)
    }

    #[test]
    fn the_caa_pulse_converges_at_second_order_with_cspm() {
        for op in [Derivative::Cspm, Derivative::CspmFull] {
            let (coarse, fine) = (pulse_error(op, 0.4), pulse_error(op, 0.2));
            let order = (coarse / fine).log2();
            assert!(
                (order - 2.0).abs() < 0.1,
                "{op:?}: {coarse} -> {fine}, order {order}"
            );
        }
    }
}
