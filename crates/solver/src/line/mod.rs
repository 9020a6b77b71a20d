//! The line: the 1D solver of the paper (particles on [x_min, x_max], CSPM and
//! SPH as banded operators, the meshfree-FDTD ends of section 3) as a state and
//! steppers of the shared engine (`crate::engine`).
//!
//! **Time levels (staggered `leapfrog`).** Pressure p and positions x live at whole
//! steps t_n = n dt; velocity v at half steps t_{n+1/2}. The start is a half kick,
//! `v^{1/2} = v^0 - dt/(2 rho0) Gp^0`; each step is then
//! `p^{n+1} = p^n - dt rho0 c0^2 Dv^{n+1/2}` (eq. 12 with eq. 21: the density
//! perturbation is drho = dp / c0^2 throughout, so only p is stored),
//! `x^{n+1} = x^n + dt v^{n+1/2}` (lagrangian only), and
//! `v^{n+3/2} = v^{n+1/2} - dt/rho0 Gp^{n+1}` (eq. 13). `sph-printed` keeps these
//! time levels with its own right-hand sides (see `printed`).
//!
//! **`liu-leapfrog`.** Liu & Liu's predictor form keeps p and v at half steps,
//! predicts both to the whole step with the previous step's rates, evaluates the
//! rates there and advances from the half step. Snapshots take the predicted
//! whole-step pressure.
//!
//! One module per job: `layout` builds the particles and their operators,
//! `boundary` the virtual particles at each end, `system` is the state they make
//! up, `leapfrog` (with `lanes`, its SIMD form, and `printed`, eq. 17/19 as
//! printed) and `liu` are the two integrators, `lagrangian` moves the particles
//! and keeps their weights fresh. This module is the 1D run.

mod boundary;
mod lagrangian;
mod lanes;
mod layers;
mod layout;
mod leapfrog;
mod liu;
mod printed;
mod system;

use crate::engine::{
    drive, Control, Monitor, Probes, Receivers, RunOutput, Sampled, Snapshot, State, Status, Watch,
};
use crate::scene::{Integrator, Probe, ValidScene};

use leapfrog::Leapfrog;
use liu::Liu;
pub(crate) use system::System;

impl State for System<'_> {
    type V = [f64];
    fn dt(&self) -> f64 {
        self.dt
    }
    fn max_abs_p(&self) -> Option<f64> {
        System::max_abs_p(self)
    }
    fn watch_energy(&self) -> f64 {
        System::watch_energy(self)
    }
    fn roughness(&self) -> (f64, f64) {
        self.layout.roughness(&self.p)
    }
    fn snapshot(&self, v: &[f64], t: f64, fields: bool, exact: bool) -> Snapshot {
        System::snapshot(self, &self.p, v, t, fields, exact)
    }
    fn sampled(&self) -> Sampled<'_> {
        let fl = self.layout.fluid();
        Sampled::Line {
            x: &self.layout.x[fl.clone()],
            p: &self.p[fl],
        }
    }
}

/// Runs a validated 1D scene to t_end (or blow-up, or cancellation).
pub(crate) fn run(scene: &ValidScene, control: &Control) -> RunOutput {
    let mut sys = System::new(scene);
    let s = scene.scene();
    let steps = scene.steps();
    let amplitude = sys.max_abs_p().unwrap_or(0.0).max(sys.exact.amplitude());
    let energy0 = sys.energy(&sys.p, &sys.v);
    // An incident end may bring the whole pulse in later, so the energy scale is
    // the larger of the initial energy and the free pulse's own.
    let energy_ref = sys.exact.waves().fold(energy0, |e, wave| {
        e.max(crate::engine::watch::free_pulse_energy(
            wave,
            scene.dx(),
            wave.rho0,
        ))
    });
    // A source adds energy as it runs: the most it can hold is the domain full of
    // the amplitude bound (`Exact::amplitude`, its images included).
    let energy_ref = if sys.layout.left.drives() || sys.layout.right.drives() {
        let m = &s.medium;
        let k_min = m
            .layers
            .iter()
            .fold(m.rho0 * m.c0 * m.c0, |k, l| k.min(l.rho0 * l.c0 * l.c0));
        let length = s.domain.x_max - s.domain.x_min;
        energy_ref.max(length * amplitude * amplitude / k_min)
    } else {
        energy_ref
    };
    let snapshot_steps = scene.snapshot_steps();
    // Samples are probes recorded by the same machinery, after the scene's own.
    let (sample_times, sample_xs) = scene.sample_grid();
    let mut probes = s.output.probes.clone();
    probes.extend(sample_times.iter().flat_map(|&t| {
        sample_xs.iter().map(move |&x| Probe {
            x,
            y: None,
            z: None,
            t,
        })
    }));
    // Boundary values at t = 0: the rules that follow the fluid set their virtual
    // particles; Mur ends keep the initial field they were given and start their
    // history from it (eq. 38 needs the previous level, which at t = 0 is none).
    sys.initial();
    let mut monitor = Monitor {
        watch: Watch::new(steps, amplitude, energy_ref),
        control,
        steps,
        snapshot_steps,
        next: 0,
        fields: s.output.fields,
        exact: s.output.exact,
        snapshots: Vec::with_capacity(snapshot_steps.len()),
        probes: Probes::new(
            &probes,
            &sys.layout.x[sys.layout.fluid()],
            steps,
            scene.dt(),
        ),
        receivers: Receivers::new(
            &s.output.receivers,
            &sys.layout.x[sys.layout.fluid()],
            scene.dt(),
        ),
        started: control.clock.map(|c| c()),
        snapshots_s: 0.0,
    };

    monitor.record(&sys, &sys.v[..], 0, 0.0);
    let (status, done) = match s.numerics.integrator {
        Integrator::Leapfrog => {
            let mut stepper = Leapfrog::start(&mut sys, amplitude)
                .parallel_from(control.parallel_from)
                .two_step_passes(!control.one_step_passes);
            drive(&mut sys, &mut stepper, &mut monitor)
        }
        Integrator::LiuLeapfrog => {
            let mut stepper = Liu::start(&sys);
            drive(&mut sys, &mut stepper, &mut monitor)
        }
    };
    let solve_s = monitor.solve_s();

    // Without an exact solution (`output.exact = false`) `sys.exact` holds only
    // the initial field's terms: nothing is measured against it.
    let asked = s.output.exact;
    let exact = |at: [f64; 3], t: f64| {
        if asked {
            sys.exact.p(at[0], t)
        } else {
            f64::NAN
        }
    };
    let mut values = monitor.probes.finish(exact);
    let samples = values.split_off(s.output.probes.len());
    let dispersion = (asked
        && status == Status::Ok
        && s.wave.kind == crate::scene::WaveKind::Packet
        && s.medium.layers.is_empty())
    .then(|| {
        let fl = sys.layout.region.clone();
        let x = &sys.layout.x[fl.clone()];
        let t = steps as f64 * scene.dt();
        let exact: Vec<f64> = x.iter().map(|&x| sys.exact.p(x, t)).collect();
        let lattice = s.numerics.integrator == Integrator::Leapfrog
            && s.numerics.kinematics == crate::scene::Kinematics::Fixed
            && s.numerics.jitter == 0.0;
        let ppw = s.wave.wavelength() / scene.dx();
        let hint = lattice
            .then(|| {
                crate::dispersion::von_neumann(
                    s.numerics.method,
                    s.numerics.h_ratio,
                    scene.cfl(),
                    ppw,
                )
            })
            .flatten();
        crate::dispersion::measure(
            x,
            &sys.p[fl],
            &exact,
            s.wave.wavelength(),
            s.medium.c0,
            t,
            hint,
        )
    });
    RunOutput {
        dispersion,
        cfl_limit: None,
        status,
        steps,
        steps_done: done,
        dt: scene.dt(),
        particles: sys.layout.region.len(),
        virtual_particles: sys.layout.x.len() - sys.layout.n,
        layer_particles: sys.layout.n - sys.layout.region.len(),
        h: scene.h(),
        snapshots: monitor.snapshots,
        rows_rebuilt: sys.rows_rebuilt(),
        energy0,
        samples,
        probes: values,
        receivers: monitor.receivers.finish(exact),
        solve_s,
    }
}
