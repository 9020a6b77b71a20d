//! The run engine every dimension shares: what a caller may ask of a run
//! ([`Control`]) and what it gets back ([`RunOutput`], [`Status`],
//! [`Snapshot`]), the traits a dimension's state and integrator implement
//! ([`State`], [`Stepper`]) and the loop that drives them ([`drive`]: the
//! blow-up watch, the cancel flag and progress, the snapshots, probes and
//! receivers, each at its step).
//!
//! Nothing here knows a dimension's particles: the 1D run (`crate::line`), the
//! plane's (`crate::plane`) and the lattice run in any dimension
//! (`crate::space`) are states and steppers of it.
//!
//! The solver does no I/O: it takes a validated scene and a [`Control`] (cancel
//! flag and progress callback) and returns a [`RunOutput`].

mod probe;
pub(crate) mod watch;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::scene::ValidScene;

pub(crate) use probe::{lattice_weights, Probes, Receivers, Sampled};
pub use probe::{ProbeValue, ReceiverSeries};
pub(crate) use watch::{Watch, CHECK_EVERY};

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
    /// eq. 40: relative RMS error of p over the fluid particles (NaN, as are
    /// `m_error` and `shift`, when the scene asks for no exact solution).
    pub l_error: f64,
    /// eq. 41: largest absolute error of p, Pa.
    pub m_error: f64,
    /// Signed shift of p against the exact field, m ([`crate::metrics::shift`]);
    /// NaN where the exact field has no slope.
    pub shift: f64,
    /// Fluid particle positions, m (when `output.fields`).
    pub x: Option<Vec<f64>>,
    /// 2D and 3D: their y, m (when `output.fields`), the particles row by row.
    pub y: Option<Vec<f64>>,
    /// 3D: their z, m (when `output.fields`).
    pub z: Option<Vec<f64>>,
    /// Sound pressure at those particles, Pa (when `output.fields`).
    pub p: Option<Vec<f64>>,
    /// Exact sound pressure there, Pa (when `output.fields`, and the scene asks
    /// for its exact solution).
    pub p_exact: Option<Vec<f64>>,
    /// Acoustic energy of the fluid particles per unit cross-section,
    /// `sum_i V_i (p_i^2 / (2 rho0 c0^2) + rho0 v_i^2 / 2)`, J/m^2, with v taken at
    /// the same whole step as p.
    pub energy: f64,
}

impl Snapshot {
    /// The snapshot at `t` of a scene without an exact solution (`output.exact
    /// = false`): its energy and, when fields are asked, the particles'
    /// positions by axis and p; nothing to measure against, so the errors and
    /// the shift are NaN and there is no exact field.
    pub fn unmeasured(
        t: f64,
        energy: f64,
        positions: [Option<Vec<f64>>; 3],
        p: Option<Vec<f64>>,
    ) -> Self {
        let [x, y, z] = positions;
        Self {
            t,
            l_error: f64::NAN,
            m_error: f64::NAN,
            shift: f64::NAN,
            x,
            y,
            z,
            p,
            p_exact: None,
            energy,
        }
    }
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
    /// Particles the perfectly matched layers add (stepped, not fluid).
    pub layer_particles: usize,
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
    /// The Courant limit of the cloud that was run, measured on its operator
    /// (`None`: the lattice's von Neumann limit holds, see `report`).
    pub cfl_limit: Option<f64>,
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
    pub t: f64,
    /// Why the operators cannot follow (the report's `reason`).
    pub reason: String,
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
    /// The snapshot at time `t` with `v` at the whole step of p; without
    /// `exact` (`output.exact = false`) no exact field is evaluated: the
    /// errors and the shift are NaN and there is no `p_exact`.
    fn snapshot(&self, v: &Self::V, t: f64, fields: bool, exact: bool) -> Snapshot;
    /// What probes and receivers read: in 1D the fluid's positions and p along
    /// the line, in 2D and 3D every stored particle's p (read with the weights
    /// [`Monitor::with_points`] planned).
    fn sampled(&self) -> Sampled<'_>;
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

/// What the loop does after every step whatever the integrator: the blow-up
/// watch, the caller's hooks and the snapshots.
pub(crate) struct Monitor<'a> {
    pub(crate) watch: Watch,
    pub(crate) control: &'a Control<'a>,
    pub(crate) steps: u64,
    /// Steps at which snapshots are taken (sorted, each once: `ValidScene`).
    pub(crate) snapshot_steps: &'a [u64],
    /// Index of the next snapshot step.
    pub(crate) next: usize,
    pub(crate) fields: bool,
    /// Whether the scene asks for its exact solution (`output.exact`).
    pub(crate) exact: bool,
    pub(crate) snapshots: Vec<Snapshot>,
    pub(crate) probes: Probes,
    pub(crate) receivers: Receivers,
    /// The caller's clock at the start, and the time the snapshots took since.
    pub(crate) started: Option<f64>,
    pub(crate) snapshots_s: f64,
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

    /// The monitor of a run of `scene`, without probes or receivers (2D and 3D
    /// add theirs with [`Monitor::with_points`]).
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
            exact: scene.scene().output.exact,
            snapshots: Vec::with_capacity(scene.snapshot_steps().len()),
            probes: Probes::new(&[], &[], steps, scene.dt()),
            receivers: Receivers::new(&[], &[], scene.dt()),
            started: control.clock.map(|c| c()),
            snapshots_s: 0.0,
        }
    }

    /// The scene's probes and receivers on fixed particles (2D, 3D): `weights`
    /// the stored particles and weights of p at a point `[x, y, z]`.
    pub(crate) fn with_points(
        mut self,
        scene: &ValidScene,
        weights: impl Fn([f64; 3]) -> Vec<(usize, f64)>,
    ) -> Self {
        let o = &scene.scene().output;
        self.probes = Probes::fixed(&o.probes, self.steps, scene.dt(), &weights);
        self.receivers = Receivers::fixed(&o.receivers, scene.dt(), &weights);
        self
    }

    /// The solve time so far ([`RunOutput::solve_s`]), with the caller's clock.
    pub(crate) fn solve_s(&self) -> Option<f64> {
        let (clock, started) = (self.control.clock?, self.started?);
        Some(clock() - started - self.snapshots_s)
    }

    /// The output of a run on fixed particles in the plane or in space (no
    /// samples, no Lagrangian rows, no packet): `(status, done)` as [`drive`]
    /// ended, the probes' and receivers' exact values from `exact(at, t)` (NaN,
    /// `exact` never called, when the scene asks for no exact solution).
    pub(crate) fn fixed_output(
        self,
        scene: &ValidScene,
        (status, done): (Status, u64),
        (particles, virtual_particles): (usize, usize),
        energy0: f64,
        exact: impl Fn([f64; 3], f64) -> f64,
    ) -> RunOutput {
        let solve_s = self.solve_s();
        let asked = self.exact;
        let exact = |at: [f64; 3], t: f64| if asked { exact(at, t) } else { f64::NAN };
        RunOutput {
            status,
            steps: scene.steps(),
            steps_done: done,
            dt: scene.dt(),
            particles,
            virtual_particles,
            layer_particles: 0,
            h: scene.h(),
            snapshots: self.snapshots,
            rows_rebuilt: 0,
            energy0,
            probes: self.probes.finish(exact),
            samples: Vec::new(),
            receivers: self.receivers.finish(exact),
            dispersion: None,
            cfl_limit: None,
            solve_s,
        }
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
            self.probes.record(done, &sys.sampled());
        }
    }

    /// The receivers' samples of step `done`, when due.
    fn sample<S: State + ?Sized>(&mut self, sys: &S, done: u64) {
        if self.receivers.due(done) {
            self.receivers.record(done, &sys.sampled());
        }
    }

    /// Takes the snapshot due at step `done` (time `t`), with v at that step.
    pub(crate) fn record<S: State + ?Sized>(&mut self, sys: &S, v: &S::V, done: u64, t: f64) {
        self.probe(sys, done);
        self.sample(sys, done);
        while self.snapshot_due(done) {
            let (fields, exact) = (self.fields, self.exact);
            let snapshot = self.off_clock(|| sys.snapshot(v, t, fields, exact));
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
        } else if let Err(Drifted { t, reason }) = stepper.step(sys, n) {
            let status = Status::Diverged {
                step: done,
                t,
                growth_per_step: f64::NAN,
                reason,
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

/// Largest |p| of `p`, or None when any value is not finite. Eight lanes of plain
/// comparisons, which vectorise where `f64::max` (with its NaN rule) and a
/// running `is_finite` do not: the blow-up watch reads the whole fluid every
/// `CHECK_EVERY` steps, and this was a tenth of the Table 1 run (BENCHMARKS.md).
/// A value is caught as not finite by `0 * p`, NaN exactly for infinities and
/// NaNs. The maximum is the same whatever the order, so nothing reported changes.
pub(crate) fn max_abs(p: &[f64]) -> Option<f64> {
    const L: usize = 8;
    let (mut m, mut z) = ([0.0f64; L], [0.0f64; L]);
    let chunks = p.chunks_exact(L);
    let tail = chunks.remainder();
    for c in chunks {
        for k in 0..L {
            let a = c[k].abs();
            m[k] = if a > m[k] { a } else { m[k] };
            z[k] += 0.0 * c[k];
        }
    }
    for (k, &v) in tail.iter().enumerate() {
        let a = v.abs();
        m[k] = if a > m[k] { a } else { m[k] };
        z[k] += 0.0 * v;
    }
    let finite = z.iter().all(|z| *z == 0.0);
    finite.then(|| m.iter().fold(0.0f64, |a, &b| if b > a { b } else { a }))
}
