//! One solver run: particles, operators, boundaries and the time loop.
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
//! The solver does no I/O: it takes a validated scene and a [`Control`] (cancel
//! flag and progress callback) and returns a [`RunOutput`].
//!
//! One module per job: `layout` builds the particles and their operators (the one
//! place the dimension enters), `system` is the state they make up, `leapfrog`
//! and `liu` are the two integrators, `lagrangian` moves the particles and keeps
//! their weights fresh, `watch` looks for blow-up. This module is the loop both
//! integrators share (checks, hooks, snapshots) and the public API.

mod lagrangian;
mod lanes;
mod layout;
mod leapfrog;
mod liu;
mod probe;
mod system;
mod watch;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::scene::{Integrator, Probe, ValidScene};

use lagrangian::DriftError;
use leapfrog::Leapfrog;
use liu::Liu;
pub use probe::{ProbeValue, ReceiverSeries};
use probe::{Probes, Receivers};
pub(crate) use system::{max_abs, System};
use watch::{Watch, CHECK_EVERY};

/// How often (in steps) the run reports progress and looks at the cancel flag.
const CONTROL_EVERY: u64 = 256;

/// What a caller may ask of a running solver.
#[derive(Default, Clone, Copy)]
pub struct Control<'a> {
    /// Set it to stop the run early; it is checked every few hundred steps.
    pub cancel: Option<&'a AtomicBool>,
    /// Called every few hundred steps with (step, steps).
    pub progress: Option<&'a (dyn Fn(u64, u64) + Sync)>,
    /// The particles from which a step is split over the caller's rayon pool,
    /// in place of the measured default (`cspm bench --parallel-from`, which
    /// measures it): 2D fluid particles, 1D active rows of the lattice step.
    /// Results are the same either way.
    pub parallel_from: Option<usize>,
    /// Take the 1D lanes one step a pass instead of two (`run::lanes`), to
    /// measure the two-step pass (`cspm bench --one-step-passes`). Results are
    /// the same either way.
    pub one_step_passes: bool,
    /// The caller's clock, in seconds from any origin: with one, the run states
    /// its solve time ([`RunOutput::solve_s`]). The solver reads no clock of
    /// its own.
    pub clock: Option<&'a (dyn Fn() -> f64 + Sync)>,
}

impl std::fmt::Debug for Control<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.is_some())
            .field("parallel_from", &self.parallel_from)
            .field("one_step_passes", &self.one_step_passes)
            .field("clock", &self.clock.is_some())
            .finish()
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    /// Reached t_end.
    Ok,
    /// Blew up: a non-finite value or pressure beyond the bound.
    Diverged {
        /// First step at which the blow-up was seen.
        step: u64,
        /// Its time, s.
        t: f64,
        /// Observed growth of max |p| per step over the last check interval
        /// (a factor; infinite when a value was not finite).
        growth_per_step: f64,
        /// What was seen.
        reason: String,
    },
    /// Stopped by the cancel flag.
    Cancelled {
        /// Step at which it stopped.
        step: u64,
    },
}

/// Errors and, when asked, fields at one snapshot time.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    /// Simulated time, s.
    pub t: f64,
    /// eq. 40: relative RMS error of p over the fluid particles.
    pub l_error: f64,
    /// eq. 41: largest absolute error of p, Pa.
    pub m_error: f64,
    /// Signed shift of p against the exact field, m ([`crate::metrics::shift`]);
    /// NaN where the exact field has no slope.
    pub shift: f64,
    /// Fluid particle positions, m (when `output.fields`).
    pub x: Option<Vec<f64>>,
    /// 2D: their y, m (when `output.fields`), the particles row by row.
    pub y: Option<Vec<f64>>,
    /// Sound pressure at those particles, Pa (when `output.fields`).
    pub p: Option<Vec<f64>>,
    /// Exact sound pressure there, Pa (when `output.fields`).
    pub p_exact: Option<Vec<f64>>,
    /// Acoustic energy of the fluid particles per unit cross-section,
    /// `sum_i V_i (p_i^2 / (2 rho0 c0^2) + rho0 v_i^2 / 2)`, J/m^2, with v taken at
    /// the same whole step as p.
    pub energy: f64,
}

/// What one run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// How it ended.
    pub status: Status,
    /// Steps planned to t_end.
    pub steps: u64,
    /// Steps taken.
    pub steps_done: u64,
    /// Time step, s.
    pub dt: f64,
    /// Fluid particles.
    pub particles: usize,
    /// Virtual particles (both ends).
    pub virtual_particles: usize,
    /// Smoothing length, m.
    pub h: f64,
    /// Snapshots reached, in time order.
    pub snapshots: Vec<Snapshot>,
    /// Times the Lagrangian run rebuilt kernel weights (rows rebuilt, summed).
    pub rows_rebuilt: u64,
    /// Acoustic energy at t = 0, J/m^2.
    pub energy0: f64,
    /// The scene's probes (`output.probes`), in order.
    pub probes: Vec<ProbeValue>,
    /// The field samples (`output.samples`), time by time, each time's points in
    /// order ([`ValidScene::sample_grid`]); empty without samples.
    pub samples: Vec<ProbeValue>,
    /// The scene's receivers (`output.receivers`), in order.
    pub receivers: Vec<ReceiverSeries>,
    /// A packet in a uniform medium that finished: its carrier's phase speed and
    /// amplitude at t_end, measured ([`crate::dispersion::measure`]).
    pub dispersion: Option<crate::dispersion::Measured>,
    /// With the caller's clock ([`Control::clock`]): the time from the first
    /// step's start to the last one's end, s, less the snapshots (their exact
    /// solutions, fields and whole-step velocities). It leaves out what comes
    /// before the steps (the layout, the weights, the initial field): the part
    /// a grid code's own solve time (Devito's `op.apply`) is.
    pub solve_s: Option<f64>,
}

/// A step that ended the run: the particles drifted where the operators cannot
/// follow them.
pub(crate) struct Drifted {
    /// Time the integrator reached, s (each integrator sums its own way, and the
    /// report keeps its bits).
    t: f64,
    error: DriftError,
}

/// What the shared loop, the blow-up watch and the snapshots read of a run's
/// state, whatever its dimension: the 1D [`System`] and the plane's
/// (`crate::plane::run`).
pub(crate) trait State {
    /// The velocity a snapshot is taken with (1D: one value a particle).
    type V: ?Sized;
    /// Time step, s.
    fn dt(&self) -> f64;
    /// Largest |p| over the fluid, or None when any value is not finite.
    fn max_abs_p(&self) -> Option<f64>;
    /// Acoustic energy of the fluid as stored (v at its own time level).
    fn watch_energy(&self) -> f64;
    /// `(sum p^2, sum of squared second differences of p)` over the fluid: the
    /// watch's grid-scale content.
    fn roughness(&self) -> (f64, f64);
    /// The snapshot at time `t` with `v` at the whole step of p.
    fn snapshot(&self, v: &Self::V, t: f64, fields: bool) -> Snapshot;
    /// The fluid's positions and p along the line, for probes and receivers
    /// (`None` in 2D, which validation gives none).
    fn line(&self) -> Option<(&[f64], &[f64])>;
}

/// What reads the state after a step ([`Monitor::looks_at`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Look {
    /// Nothing.
    None,
    /// Only the blow-up watch's largest |p|, energy and (at some checks)
    /// roughness, which a stepper holding part of the state elsewhere may give
    /// itself ([`Stepper::watched`]), and the progress and cancellation checks,
    /// which read no state.
    Watch,
    /// The state itself: a snapshot, probes, receivers or the last step.
    State,
}

/// The blow-up watch's readings of the fluid ([`State::max_abs_p`],
/// [`State::watch_energy`], and [`State::roughness`] when it samples it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Watched {
    pub max_abs_p: Option<f64>,
    pub energy: f64,
    pub roughness: Option<(f64, f64)>,
}

/// A time integrator as the shared loop drives it.
pub(crate) trait Stepper<S: State + ?Sized> {
    /// Takes step `n` to `n + 1`.
    fn step(&mut self, sys: &mut S, n: u64) -> Result<(), Drifted>;
    /// Takes steps `n` and `n + 1` at once when it can (nothing reads the state
    /// between them, and the loop settles step `n + 1` with [`Look::None`]
    /// first); whether it did. The results are those of two [`Stepper::step`]s.
    fn two_steps(&mut self, _sys: &mut S, _n: u64) -> bool {
        false
    }
    /// After step `done`: brings the state up to date for what reads it next
    /// (`look`: state nothing reads need not be kept up to date; at
    /// [`Look::Watch`], only what [`Stepper::watched`] does not give).
    fn settle(&mut self, sys: &mut S, done: u64, look: Look);
    /// The watch's readings when the stepper holds some of the fluid itself (the
    /// state's copy stale), the roughness too when `rough`, else `None`: the
    /// watch reads the state.
    fn watched(&self, _sys: &S, _rough: bool) -> Option<Watched> {
        None
    }
    /// v at the whole step of p (the snapshots' energy), over every particle.
    fn whole_step_v(&mut self, sys: &S) -> &S::V;
}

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
    fn snapshot(&self, v: &[f64], t: f64, fields: bool) -> Snapshot {
        System::snapshot(self, &self.p, v, t, fields)
    }
    fn line(&self) -> Option<(&[f64], &[f64])> {
        let fl = self.layout.fluid();
        Some((&self.layout.x[fl.clone()], &self.p[fl]))
    }
}

/// What the loop does after every step whatever the integrator: the blow-up
/// watch, the caller's hooks and the snapshots.
pub(crate) struct Monitor<'a> {
    watch: Watch,
    control: &'a Control<'a>,
    steps: u64,
    /// Steps at which snapshots are taken (sorted, each once: `ValidScene`).
    snapshot_steps: &'a [u64],
    /// Index of the next snapshot step.
    next: usize,
    fields: bool,
    snapshots: Vec<Snapshot>,
    probes: Probes,
    receivers: Receivers,
    /// The caller's clock at the start, and the time the snapshots took since.
    started: Option<f64>,
    snapshots_s: f64,
}

impl<'a> Monitor<'a> {
    /// What reads the state after step `done`.
    fn looks_at(&self, done: u64) -> Look {
        let checks = done.is_multiple_of(CHECK_EVERY);
        if done == self.steps
            || self.snapshot_due(done)
            || self.probes.due(done)
            || self.receivers.due(done)
        {
            Look::State
        } else if checks || done.is_multiple_of(CONTROL_EVERY) {
            Look::Watch
        } else {
            Look::None
        }
    }

    fn snapshot_due(&self, done: u64) -> bool {
        self.snapshot_steps.get(self.next) == Some(&done)
    }

    /// The monitor of a run of `scene`: no probes or receivers (2D).
    pub(crate) fn plain(
        scene: &'a ValidScene,
        control: &'a Control<'a>,
        amplitude: f64,
        energy_ref: f64,
    ) -> Self {
        let steps = scene.steps();
        Monitor {
            watch: Watch::new(steps, amplitude, energy_ref),
            control,
            steps,
            snapshot_steps: scene.snapshot_steps(),
            next: 0,
            fields: scene.scene().output.fields,
            snapshots: Vec::with_capacity(scene.snapshot_steps().len()),
            probes: Probes::new(&[], &[], steps, scene.dt()),
            receivers: Receivers::new(&[], &[], scene.dt()),
            started: control.clock.map(|c| c()),
            snapshots_s: 0.0,
        }
    }

    /// The solve time so far ([`RunOutput::solve_s`]), with the caller's clock.
    pub(crate) fn solve_s(&self) -> Option<f64> {
        let (clock, started) = (self.control.clock?, self.started?);
        Some(clock() - started - self.snapshots_s)
    }

    /// The snapshots taken, in time order.
    pub(crate) fn into_snapshots(self) -> Vec<Snapshot> {
        self.snapshots
    }

    /// Blow-up check, progress and cancellation at their intervals.
    /// `held`: the watch's readings from the stepper, when the state's are stale
    /// (asked for only at a check).
    fn checks<S: State + ?Sized>(
        &mut self,
        sys: &S,
        held: impl FnOnce(bool) -> Option<Watched>,
        done: u64,
    ) -> Option<Status> {
        let steps = self.steps;
        if done.is_multiple_of(CHECK_EVERY) || done == steps {
            let held = held(self.watch.samples_roughness(done));
            if let Some(st) = self.watch.check(sys, held, done) {
                return Some(st);
            }
        }
        if done.is_multiple_of(CONTROL_EVERY) || done == steps {
            if let Some(progress) = self.control.progress {
                progress(done, steps);
            }
            let cancel = self.control.cancel;
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) && done < steps {
                return Some(Status::Cancelled { step: done });
            }
        }
        None
    }

    /// The probes' values of step `done`, when due.
    fn probe<S: State + ?Sized>(&mut self, sys: &S, done: u64) {
        if self.probes.due(done) {
            if let Some((x, p)) = sys.line() {
                self.probes.record(done, x, p);
            }
        }
    }

    /// The receivers' samples of step `done`, when due.
    fn sample<S: State + ?Sized>(&mut self, sys: &S, done: u64) {
        if self.receivers.due(done) {
            if let Some((x, p)) = sys.line() {
                self.receivers.record(done, x, p);
            }
        }
    }

    /// Takes the snapshot due at step `done` (time `t`), with v at that step.
    pub(crate) fn record<S: State + ?Sized>(&mut self, sys: &S, v: &S::V, done: u64, t: f64) {
        self.probe(sys, done);
        self.sample(sys, done);
        while self.snapshot_due(done) {
            let fields = self.fields;
            let snapshot = self.off_clock(|| sys.snapshot(v, t, fields));
            self.snapshots.push(snapshot);
            self.next += 1;
        }
    }

    /// Runs `f`, a snapshot's work, with its time taken out of `solve_s`.
    fn off_clock<R>(&mut self, f: impl FnOnce() -> R) -> R {
        let before = self.control.clock.map(|c| c());
        let out = f();
        if let (Some(c), Some(b)) = (self.control.clock, before) {
            self.snapshots_s += c() - b;
        }
        out
    }
}

/// The loop: steps to t_end, or to blow-up or cancellation. Returns how it ended
/// and the steps taken.
pub(crate) fn drive<S: State + ?Sized>(
    sys: &mut S,
    stepper: &mut impl Stepper<S>,
    monitor: &mut Monitor,
) -> (Status, u64) {
    let dt = sys.dt();
    let mut paired = false;
    for n in 0..monitor.steps {
        let done = n + 1;
        if paired {
            // Step n was taken with step n - 1.
            paired = false;
        } else if monitor.looks_at(done) == Look::None && stepper.two_steps(sys, n) {
            // Nothing happens after step n but the settle at Look::None, and
            // nothing the monitor does there reads the state (the last step is a
            // Look::State, so step n + 1 is one the run takes).
            stepper.settle(sys, done, Look::None);
            paired = true;
            continue;
        } else if let Err(Drifted { t, error }) = stepper.step(sys, n) {
            let status = Status::Diverged {
                step: done,
                t,
                growth_per_step: f64::NAN,
                reason: error.to_string(),
            };
            return (status, done);
        }
        stepper.settle(sys, done, monitor.looks_at(done));
        if let Some(status) = monitor.checks(sys, |rough| stepper.watched(sys, rough), done) {
            return (status, done);
        }
        if monitor.snapshot_due(done) {
            // The whole-step velocity is the snapshot's work, not the steps'.
            let (st, state) = (&mut *stepper, &*sys);
            let v = monitor.off_clock(move || st.whole_step_v(state));
            monitor.record(sys, v, done, done as f64 * dt);
        } else {
            monitor.probe(sys, done);
            monitor.sample(sys, done);
        }
    }
    (Status::Ok, monitor.steps)
}

/// Runs a scene to t_end (or blow-up, or cancellation).
pub fn run(scene: &ValidScene, control: &Control) -> RunOutput {
    if scene.plane().is_some() {
        return crate::plane::run::run(scene, control);
    }
    let mut sys = System::new(scene);
    let s = scene.scene();
    let steps = scene.steps();
    let amplitude = sys.max_abs_p().unwrap_or(0.0).max(sys.exact.amplitude());
    let energy0 = sys.energy(&sys.p, &sys.v);
    // An incident end may bring the whole pulse in later, so the energy scale is
    // the larger of the initial energy and the free pulse's own.
    let energy_ref = sys.exact.waves().fold(energy0, |e, wave| {
        e.max(watch::free_pulse_energy(wave, scene.dx(), wave.rho0))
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
    probes.extend(
        sample_times
            .iter()
            .flat_map(|&t| sample_xs.iter().map(move |&x| Probe { x, t })),
    );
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

    let mut values = monitor.probes.finish(|x, t| sys.exact.p(x, t));
    let samples = values.split_off(s.output.probes.len());
    let dispersion = (status == Status::Ok
        && s.wave.kind == crate::scene::WaveKind::Packet
        && s.medium.layers.is_empty())
    .then(|| {
        let fl = sys.layout.fluid();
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
        status,
        steps,
        steps_done: done,
        dt: scene.dt(),
        particles: sys.layout.n,
        virtual_particles: sys.layout.x.len() - sys.layout.n,
        h: scene.h(),
        snapshots: monitor.snapshots,
        rows_rebuilt: sys.rows_rebuilt(),
        energy0,
        samples,
        probes: values,
        receivers: monitor.receivers.finish(|x, t| sys.exact.p(x, t)),
        solve_s,
    }
}
