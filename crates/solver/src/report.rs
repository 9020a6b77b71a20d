//! The serialisable result of one run: the `cspm run` JSON object of DESIGN.md
//! (cspm-study stores it as it is, beside the figures its reads use).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::engine::{RunOutput, Status};
use crate::scene::{Integrator, Kinematics, Method, ValidScene};

/// How a run ended, as a report says it: `ok`, `diverged` or `cancelled`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// It reached t_end.
    Ok,
    /// The blow-up detector stopped it.
    Diverged,
    /// It was cancelled before t_end.
    Cancelled,
}

/// One snapshot in a report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SnapshotReport {
    /// Simulated time the snapshot's step reached (step times dt), s, rounded to the
    /// decimals dt resolves (a tenth of dt or finer), so 60000 steps of 1e-5 s read
    /// 0.6, not 0.6000000000000001; the errors are those at the step's own time.
    pub t: f64,
    /// The time asked for that this snapshot answers (`output.times`, or t_end), s:
    /// the step nearest to it. Several times that round to one step share it; this
    /// is the first of them.
    #[serde(default)]
    pub t_requested: f64,
    /// eq. 40 at this time; null when it has no finite value (`notes` says why).
    pub l_error: Option<f64>,
    /// eq. 41 at this time, Pa; null when it has no finite value.
    pub m_error: Option<f64>,
    /// Signed shift of p against the exact field, m (`metrics::shift`: positive
    /// ahead, negative behind); left out where the exact field has no slope, or
    /// has all but vanished (`notes` then says so, as for `l_error`). In
    /// 2D it is measured along the way the wave travels: radially out from each
    /// image's centre for the pulse, along the direction for a plane wave.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shift: Option<f64>,
    /// Why a metric of this snapshot is null, by metric name
    /// (`{"l_error": "the exact field is zero"}`; with `output.exact = false`
    /// both errors' [`NO_EXACT`]).
    #[serde(skip_serializing_if = "BTreeMap::is_empty", default)]
    pub notes: BTreeMap<String, String>,
    /// Fluid particle positions, m (only with fields); in 2D the particles row by
    /// row (`grid.nx` a row, from y_min up), as `y`, `p` and `p_exact`.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub x: Option<Vec<f64>>,
    /// 2D and 3D: the particles' y, m (only with fields).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y: Option<Vec<f64>>,
    /// 3D: the particles' z, m (only with fields); x fastest, then y, then z.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub z: Option<Vec<f64>>,
    /// Sound pressure, Pa (only with fields).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub p: Option<Vec<f64>>,
    /// Exact sound pressure, Pa (only with fields, and left out with
    /// `output.exact = false`).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub p_exact: Option<Vec<f64>>,
    /// Acoustic energy of the fluid, J/m^2 in 1D (per unit cross-section), J/m in
    /// 2D (per unit depth), J in 3D; wall rows and layers at half their cell.
    #[serde(default)]
    pub energy: f64,
}

/// A 2D run's lattice of fluid particles (walls included).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct GridReport {
    /// Particles along x (a row).
    pub nx: usize,
    /// Particles along y (rows).
    pub ny: usize,
    /// 3D: particles along z (layers; left out in 2D).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub nz: Option<usize>,
    /// The first column's x and the first row's y, m.
    pub x_min: f64,
    /// See `x_min`.
    pub y_min: f64,
    /// 3D: the first layer's z, m.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub z_min: Option<f64>,
    /// Spacing in both directions, m.
    pub dx: f64,
}

/// A run's report. `l_error`/`m_error` are the last snapshot's, `null` unless the
/// run finished: never NaN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// 2D runs: the lattice (`None`, left out, in 1D).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub grid: Option<GridReport>,
    /// `ok`, `diverged` or `cancelled`.
    pub status: RunStatus,
    /// Scene name.
    pub scene: String,
    /// `cspm`, `sph`, `sph-printed` or `cspm-adjoint`.
    pub method: Method,
    /// Time integrator: `leapfrog` or `liu-leapfrog`.
    pub integrator: Integrator,
    /// `fixed` or `lagrangian`.
    pub kinematics: Kinematics,
    /// Particle spacing run, m: `numerics.dx` fitted to a whole number of intervals
    /// of the domain (the same value whenever it divides the domain).
    pub dx: f64,
    /// The spacing asked for (`numerics.dx`), m.
    pub dx_requested: f64,
    /// Smoothing length run, `h_ratio * dx`, m.
    pub h: f64,
    /// Particles per wavelength at the spacing run, for scenes with one
    /// (`wave.kind = packet`): the dispersion test's abscissa.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub points_per_wavelength: Option<f64>,
    /// Courant number run, `c0 dt / dx` (c_max in a layered medium), to 12
    /// significant digits ([`significant`]).
    pub cfl: f64,
    /// The Courant number asked for (`numerics.cfl`); dt shrinks from it so that
    /// t_end is a whole number of steps.
    pub cfl_requested: f64,
    /// The largest Courant number at which the interior stencil grows no mode
    /// under the staggered leap-frog, by von Neumann analysis on the lattice
    /// (`dispersion`, `plane::dispersion`): fixed particles on an undisturbed
    /// lattice with the `leapfrog` integrator; left out otherwise. The sides can
    /// allow less: first-order Mur in 2D grows a mode over thousands of steps
    /// from CFL 1.5 to 1.6 (README "The stability limit in 2D"). For
    /// `cspm-stable` on a disordered cloud it is that cloud's own: `2 / (dx
    /// sqrt(lambda_max))` with `lambda_max` the largest eigenvalue of its `-D G`
    /// (Lanczos at set-up, `space::stable`).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub cfl_limit: Option<f64>,
    /// Set when `cfl` is above a `cfl_limit` measured on the run's own cloud
    /// (the run went ahead, and says so), and for a 2D method other than
    /// `cspm-stable` on a disordered cloud, which no CFL makes stable.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub cfl_warning: Option<String>,
    /// Time step, s.
    pub dt: f64,
    /// Steps to t_end.
    pub steps: u64,
    /// Steps taken.
    pub steps_done: u64,
    /// Fluid particles.
    pub particles: usize,
    /// Particles the perfectly matched layers (`pml` sides) add beyond the
    /// domain: stepped with the fluid, but no part of `particles`, of the
    /// snapshots' fields or of the energies; left out without layers.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub layer_particles: Option<usize>,
    /// Wall-clock time of the solve, s (set by the caller, which owns the clock).
    pub wall_s: f64,
    /// The steps' share of it, s: from the first step to the last, less the
    /// snapshots (`RunOutput::solve_s`); where the caller gave the run its
    /// clock.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub solve_s: Option<f64>,
    /// eq. 40 at the last snapshot (t_end); null (as are `m_error` and
    /// `shift`) with `output.exact = false`, the snapshots' `notes` saying so.
    pub l_error: Option<f64>,
    /// eq. 41 at the last snapshot, Pa.
    pub m_error: Option<f64>,
    /// The last snapshot's signed shift, m (the signed error that separates
    /// space and time orders; left out where there is none).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub shift: Option<f64>,
    /// Step at which blow-up was detected.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub diverged_at_step: Option<u64>,
    /// Its time, s.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub diverged_at_t: Option<f64>,
    /// Growth factor of max |p| per step before detection (null if not finite).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub growth_per_step: Option<f64>,
    /// What the blow-up detector saw.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub reason: Option<String>,
    /// Acoustic energy at t = 0, J/m^2 (1D) or J/m (2D).
    #[serde(default)]
    pub energy0: f64,
    /// Relative change of the acoustic energy from t = 0 to the last snapshot (it
    /// leaves, or a plane wave enters, through open ends and sides; between rigid
    /// walls it is the scheme's drift).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub energy_drift: Option<f64>,
    /// Lagrangian: rows whose kernel weights were rebuilt, summed over the run
    /// (every row every step without weight reuse).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub rows_rebuilt: Option<u64>,
    /// Snapshots reached.
    pub snapshots: Vec<SnapshotReport>,
    /// The scene's probes (`output.probes`), in order: p interpolated at fourth
    /// order in space and time, null when the run stopped before the probe's time.
    pub probes: Vec<ProbeReport>,
    /// The field samples (`output.samples`); left out without.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub samples: Option<Samples>,
    /// The scene's receivers (`output.receivers`), in order: each point's p and
    /// exact p every `every` steps (up to where the run stopped). Left out when
    /// the scene has none.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub receivers: Vec<ReceiverReport>,
    /// A packet in a uniform medium that finished: the carrier's phase speed and
    /// amplitude as run, beside the von Neumann prediction. Left out otherwise.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub dispersion: Option<DispersionReport>,
}

/// Field samples in a report: p at the same points at each time, the common
/// points on which self-convergence compares grids.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct Samples {
    /// Sample times, s, ascending.
    pub t: Vec<f64>,
    /// Sample points, m, evenly spaced over [x_min, x_max].
    pub x: Vec<f64>,
    /// p, Pa, one row per time, one value per point (null: not reached, or not
    /// finite).
    pub p: Vec<Vec<Option<f64>>>,
    /// The exact p there, Pa (null where not finite, and every one with
    /// `output.exact = false`).
    pub p_exact: Vec<Vec<Option<f64>>>,
}

/// Dispersion and dissipation of a packet run (`crate::dispersion`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DispersionReport {
    /// Particles per wavelength.
    pub points_per_wavelength: f64,
    /// The carrier's numerical phase speed over c0, measured at t_end.
    pub c_ratio: f64,
    /// Its amplitude over the exact one (1: no dissipation).
    pub amplitude: f64,
    /// Whole turns of phase the measurement added to its principal value, on the
    /// branch nearest the prediction (0 where there is none): the phase of a
    /// coarse packet that has travelled far is known modulo a turn.
    pub phase_turns: i64,
    /// The staggered leap-frog's von Neumann prediction of `c_ratio` (fixed
    /// particles on a lattice only; null otherwise, and where the mode is
    /// unstable).
    pub c_ratio_predicted: Option<f64>,
}

/// One receiver's time series in a report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ReceiverReport {
    /// Position, m.
    pub x: f64,
    /// 2D and 3D: position along y, m (left out in 1D).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y: Option<f64>,
    /// 3D: position along z, m.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub z: Option<f64>,
    /// Steps between samples.
    pub every: u64,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Sound pressure, Pa (null where not finite).
    pub p: Vec<Option<f64>>,
    /// Exact sound pressure, Pa (null where not finite, and every one with
    /// `output.exact = false`).
    pub p_exact: Vec<Option<f64>>,
}

/// One probe in a report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ProbeReport {
    /// Position, m.
    pub x: f64,
    /// 2D and 3D: position along y, m (left out in 1D).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y: Option<f64>,
    /// 3D: position along z, m.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub z: Option<f64>,
    /// Time, s.
    pub t: f64,
    /// Sound pressure there, Pa (null: the run stopped before t, or it is not
    /// finite).
    pub p: Option<f64>,
    /// Exact sound pressure there, Pa (null with `output.exact = false`).
    pub p_exact: Option<f64>,
}

impl RunReport {
    /// The report of a run of `scene`, with its wall time in seconds.
    pub fn new(scene: &ValidScene, out: &RunOutput, wall_s: f64) -> Self {
        let s = scene.scene();
        let finite = |v: f64| v.is_finite().then_some(v);
        // Snapshot i is taken at step snapshot_steps[i] (sorted, each once), the
        // step nearest to each time asked for.
        let dt = scene.dt();
        let steps = scene.steps();
        let asked_at = |step: u64| {
            s.output
                .times
                .iter()
                .copied()
                .find(|&t| ((t / dt).round() as u64).min(steps) == step)
                .unwrap_or(s.numerics.t_end)
        };
        let peak0 = reference_peak(s);
        let snapshots: Vec<SnapshotReport> = out
            .snapshots
            .iter()
            .zip(scene.snapshot_steps())
            .map(|(sn, &step)| {
                let mut notes = BTreeMap::new();
                for (metric, value) in [("l_error", sn.l_error), ("m_error", sn.m_error)] {
                    if !s.output.exact {
                        notes.insert(metric.to_string(), NO_EXACT.to_string());
                    } else if !value.is_finite() {
                        notes.insert(metric.to_string(), why_not_finite(metric, value, sn));
                    }
                }
                // Relative to an exact field that has all but vanished, eq. 40 and
                // the shift are finite noise (2.3e147, -7.9e145 m): null, with why.
                let vanished = s.output.exact.then(|| vanished(sn, peak0)).flatten();
                if let Some(note) = &vanished {
                    notes.insert("l_error".to_string(), note.clone());
                    if sn.shift.is_finite() {
                        notes.insert("shift".to_string(), note.clone());
                    }
                }
                let relative = |v: f64| finite(v).filter(|_| vanished.is_none());
                SnapshotReport {
                    t: round_to_step(sn.t, dt),
                    t_requested: asked_at(step),
                    l_error: relative(sn.l_error),
                    m_error: finite(sn.m_error),
                    shift: relative(sn.shift),
                    notes,
                    x: sn.x.clone(),
                    y: sn.y.clone(),
                    z: sn.z.clone(),
                    p: sn.p.clone(),
                    p_exact: sn.p_exact.clone(),
                    energy: sn.energy,
                }
            })
            .collect();
        let finished = out.status == Status::Ok;
        let last = snapshots.last().filter(|_| finished);
        let (status, step, t, growth, reason) = match &out.status {
            Status::Ok => (RunStatus::Ok, None, None, None, None),
            Status::Diverged {
                step,
                t,
                growth_per_step,
                reason,
            } => (
                RunStatus::Diverged,
                Some(*step),
                Some(*t),
                finite(*growth_per_step),
                Some(reason.clone()),
            ),
            Status::Cancelled { step } => (RunStatus::Cancelled, Some(*step), None, None, None),
        };
        Self {
            grid: scene
                .plane()
                .map(|g| GridReport {
                    nx: g.nx,
                    ny: g.ny,
                    nz: None,
                    x_min: s.domain.x_min,
                    y_min: s.domain.y_min(),
                    z_min: None,
                    dx: scene.dx(),
                })
                .or_else(|| {
                    scene.space().map(|g| GridReport {
                        nx: g.n[0],
                        ny: g.n[1],
                        nz: Some(g.n[2]),
                        x_min: s.domain.x_min,
                        y_min: s.domain.y_min(),
                        z_min: Some(s.domain.z_min()),
                        dx: scene.dx(),
                    })
                }),
            status,
            scene: s.name.clone(),
            method: s.numerics.method,
            integrator: s.numerics.integrator,
            kinematics: s.numerics.kinematics,
            probes: out
                .probes
                .iter()
                .map(|pr| ProbeReport {
                    x: pr.x,
                    y: pr.y,
                    z: pr.z,
                    t: pr.t,
                    p: pr.p.and_then(finite),
                    p_exact: finite(pr.p_exact),
                })
                .collect(),
            samples: samples(scene, &out.samples),
            dx: scene.dx(),
            dx_requested: s.numerics.dx,
            h: out.h,
            points_per_wavelength: scene.wavelength().map(|l| l / scene.dx()),
            cfl: significant(scene.cfl(), 12),
            cfl_requested: s.numerics.cfl,
            cfl_limit: out.cfl_limit.or_else(|| cfl_limit(scene)),
            cfl_warning: cfl_warning(scene, out.cfl_limit),
            dt: out.dt,
            steps: out.steps,
            steps_done: out.steps_done,
            particles: out.particles,
            layer_particles: (out.layer_particles > 0).then_some(out.layer_particles),
            wall_s,
            solve_s: out.solve_s,
            l_error: last.and_then(|s| s.l_error),
            m_error: last.and_then(|s| s.m_error),
            shift: last.and_then(|s| s.shift),
            diverged_at_step: if status == RunStatus::Diverged {
                step
            } else {
                None
            },
            diverged_at_t: t,
            growth_per_step: growth,
            reason,
            energy0: out.energy0,
            energy_drift: last.and_then(|s| finite(s.energy / out.energy0 - 1.0)),
            rows_rebuilt: (s.numerics.kinematics == crate::scene::Kinematics::Lagrangian)
                .then_some(out.rows_rebuilt),
            dispersion: out.dispersion.map(|m| DispersionReport {
                points_per_wavelength: s.wave.wavelength() / scene.dx(),
                c_ratio: m.c_ratio,
                amplitude: m.amplitude,
                phase_turns: m.turns,
                c_ratio_predicted: m.predicted,
            }),
            receivers: out
                .receivers
                .iter()
                .map(|r| ReceiverReport {
                    x: r.x,
                    y: r.y,
                    z: r.z,
                    every: r.every,
                    t: r.t.clone(),
                    p: r.p.iter().map(|&p| finite(p)).collect(),
                    p_exact: r.p_exact.iter().map(|&p| finite(p)).collect(),
                })
                .collect(),
            snapshots,
        }
    }
}

/// Says so when the run's CFL is above the limit measured on its own cloud.
/// `x` to `digits` significant digits: a ratio such as c0 dt / dx reads 0.1, not
/// 0.09999999999999999 (the difference is below 1e-12 of it).
pub fn significant(x: f64, digits: usize) -> f64 {
    if !x.is_finite() || x == 0.0 || digits == 0 {
        return x;
    }
    format!("{:.*e}", digits - 1, x).parse().unwrap_or(x)
}

fn cfl_warning(scene: &ValidScene, limit: Option<f64>) -> Option<String> {
    let n = &scene.scene().numerics;
    if scene.dims() == 2 && !n.on_lattice() && n.method != crate::scene::Method::CspmStable {
        // Measured: cspm, cspm-full and sph all grow on jittered clouds, in a
        // closed rigid box too (docs/validation/two-dimensions.md).
        return Some(format!(
            "{} is not energy-stable on a disordered cloud: it grows at any CFL; \
             cspm-stable is",
            serde_json::to_value(n.method)
                .ok()
                .and_then(|v| v.as_str().map(str::to_owned))
                .unwrap_or_default()
        ));
    }
    let (cfl, limit) = (scene.cfl(), limit?);
    (cfl > limit).then(|| {
        format!(
            "CFL {cfl} is above this cloud's limit {limit:.4}: the leap-frog grows the \
             operator's fastest modes"
        )
    })
}

/// The interior stencil's von Neumann limit, where the analysis holds.
fn cfl_limit(scene: &ValidScene) -> Option<f64> {
    let n = &scene.scene().numerics;
    let lattice = n.integrator == crate::scene::Integrator::Leapfrog
        && n.kinematics == Kinematics::Fixed
        && n.on_lattice();
    if !lattice {
        return None;
    }
    match scene.dims() {
        3 => crate::space::run::stability_limit::<3>(n.method, n.h_ratio),
        2 => {
            Some(crate::plane::dispersion::LatticeSymbol::of(n.method, n.h_ratio).stability_limit())
        }
        _ => Some(crate::dispersion::stability_limit(n.method, n.h_ratio)),
    }
}

/// `t` rounded to the decimals a step of `dt` resolves: the first decimal place
/// below a tenth of dt, so rounding moves a time by at most dt / 20 and distinct
/// steps stay distinct. Dividing the rounded integer by a power of ten gives the
/// double nearest to the decimal (0.6, not 0.6000000000000001).
pub fn round_to_step(t: f64, dt: f64) -> f64 {
    if !(t.is_finite() && dt.is_finite() && dt > 0.0) {
        return t;
    }
    let decimals = (-dt.log10()).ceil() + 1.0;
    if !(0.0..=22.0).contains(&decimals) {
        return t;
    }
    let scale = 10f64.powi(decimals as i32);
    let scaled = (t * scale).round();
    // Past 2^53 the product is no longer an exact integer: leave t as it is.
    if scaled.abs() > 9.0e15 {
        return t;
    }
    scaled / scale
}

/// The run's samples laid out by time and point.
fn samples(scene: &ValidScene, values: &[crate::engine::ProbeValue]) -> Option<Samples> {
    let (t, x) = scene.sample_grid();
    if x.is_empty() {
        return None;
    }
    let finite = |v: f64| v.is_finite().then_some(v);
    let rows = |f: &dyn Fn(&crate::engine::ProbeValue) -> Option<f64>| {
        values
            .chunks(x.len())
            .map(|row| row.iter().map(f).collect())
            .collect()
    };
    Some(Samples {
        p: rows(&|v| v.p.and_then(finite)),
        p_exact: rows(&|v| finite(v.p_exact)),
        t,
        x,
    })
}

/// A snapshot's note on its errors when the scene asks for no exact solution.
pub const NO_EXACT: &str =
    "no exact solution was asked (output.exact = false): nothing to measure the field against";

/// Below this fraction of its initial peak the exact field counts as gone: eq. 40
/// (relative to its RMS) and the shift (over its slope) measure nothing there.
pub const VANISHED_FRACTION: f64 = 1e-8;

/// The peak the exact field starts from, Pa: the wave's, or for a scene at rest the
/// largest source signal's (0 when it has neither).
fn reference_peak(s: &crate::scene::Scene) -> f64 {
    let wave = crate::exact::Shape::of(s, s.medium.c0).map_or(0.0, |shape| shape.peak());
    let b = &s.boundary;
    [
        Some(&b.left),
        Some(&b.right),
        b.bottom.as_ref(),
        b.top.as_ref(),
    ]
    .into_iter()
    .chain([b.back.as_ref(), b.front.as_ref()])
    .flatten()
    .filter_map(|side| side.signal.as_ref())
    .map(|signal| crate::exact::Source::of(signal).peak())
    .fold(wave.abs(), f64::max)
}

/// When the exact field at a snapshot is below [`VANISHED_FRACTION`] of `peak0`,
/// the note that says so. Its RMS over the fluid particles is at most
/// `m_error / l_error` (the largest error bounds the RMS error), which is what is
/// compared: a field flagged is certainly that small.
fn vanished(sn: &crate::engine::Snapshot, peak0: f64) -> Option<String> {
    let (l, m) = (sn.l_error, sn.m_error);
    if !(l.is_finite() && l > 0.0 && m.is_finite() && peak0 > 0.0) {
        return None;
    }
    let rms_bound = m / l;
    (rms_bound < VANISHED_FRACTION * peak0).then(|| {
        format!(
            "the exact field has all but vanished: its RMS over the fluid particles is at \
             most {rms_bound:.3e} Pa, below {VANISHED_FRACTION:e} of its initial peak \
             ({peak0} Pa), so an error relative to it (eq. 40) or a shift along its slope \
             measures nothing; m_error is the absolute error"
        )
    })
}

/// Why a snapshot's metric has no finite value.
fn why_not_finite(metric: &str, value: f64, sn: &crate::engine::Snapshot) -> String {
    if value.is_nan() || !sn.energy.is_finite() {
        "the computed field is not finite".to_string()
    } else if metric == "l_error" {
        // eq. 40 divides by the RMS of the exact field.
        "the exact field is zero at every fluid particle (eq. 40 divides by its RMS); \
         m_error is the absolute error"
            .to_string()
    } else {
        "not a finite number".to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_field_that_has_vanished_takes_the_relative_metrics_with_it() {
        let snap = |l_error: f64, m_error: f64| crate::engine::Snapshot {
            t: 1.0,
            l_error,
            m_error,
            shift: -7.9e145,
            x: None,
            y: None,
            z: None,
            p: None,
            p_exact: None,
            energy: 1.0,
        };
        // plane2d at dx 0.4 near 1 s: l_error 2.3e147 of a 1 Pa wave.
        let note = vanished(&snap(2.3e147, 1e-3), 1.0).expect("flagged");
        assert!(note.contains("1e-8 of its initial peak"), "{note}");
        // The default absorbing case's end: 6.9e-4 Pa left of a 10 Pa pulse, l_error
        // 25.1, an exact field of 2.7e-5 Pa at most: small, but measured.
        assert_eq!(vanished(&snap(25.1, 6.9e-4), 10.0), None);
        assert_eq!(vanished(&snap(0.02, 0.19), 10.0), None);
        assert_eq!(vanished(&snap(0.0, 0.0), 10.0), None);
        assert_eq!(vanished(&snap(f64::INFINITY, 1.0), 10.0), None);
    }

    #[test]
    fn significant_digits_drop_the_noise_of_a_ratio() {
        assert_eq!(significant(0.09999999999999999, 12), 0.1);
        assert_eq!(significant(0.2992957746478873, 12), 0.299295774648);
        assert_eq!(significant(2.125, 12), 2.125);
        assert_eq!(significant(-3.0e-7 * (1.0 + 1e-15), 12), -3.0e-7);
        assert_eq!(significant(0.0, 12), 0.0);
        assert!(significant(f64::NAN, 12).is_nan());
    }
    use serde_json::json;

    #[test]
    fn snapshot_times_are_rounded_to_what_dt_resolves() {
        assert_eq!(60000.0 * 1e-5, 0.6000000000000001);
        assert_eq!(round_to_step(60000.0 * 1e-5, 1e-5), 0.6);
        assert_eq!(
            round_to_step(21250.0 * 1.176470588235294e-5, 1.176470588235294e-5),
            0.25
        );
        // A time that is not round keeps the digits dt gives it.
        let dt = 1.176470588235294e-5;
        assert_eq!(round_to_step(7.0 * dt, dt), 0.000082);
        // Neighbouring steps stay apart.
        for k in [1u32, 2, 3, 1000, 21249] {
            let (a, b) = (
                round_to_step(f64::from(k) * dt, dt),
                round_to_step(f64::from(k + 1) * dt, dt),
            );
            assert!(b > a, "{k}: {a} {b}");
            assert!((a - f64::from(k) * dt).abs() <= dt / 20.0);
        }
        assert_eq!(round_to_step(0.0, dt), 0.0);
    }

    #[test]
    fn enums_serialise_to_the_names_reports_have_always_carried() {
        for (status, text) in [
            (RunStatus::Ok, "ok"),
            (RunStatus::Diverged, "diverged"),
            (RunStatus::Cancelled, "cancelled"),
        ] {
            assert_eq!(serde_json::to_value(status).unwrap(), json!(text));
            assert_eq!(
                serde_json::from_value::<RunStatus>(json!(text)).unwrap(),
                status
            );
        }
        for (value, text) in [
            (serde_json::to_value(Method::Cspm), "cspm"),
            (serde_json::to_value(Method::Sph), "sph"),
            (serde_json::to_value(Method::SphPrinted), "sph-printed"),
            (serde_json::to_value(Method::CspmAdjoint), "cspm-adjoint"),
            (serde_json::to_value(Integrator::Leapfrog), "leapfrog"),
            (
                serde_json::to_value(Integrator::LiuLeapfrog),
                "liu-leapfrog",
            ),
            (serde_json::to_value(Kinematics::Fixed), "fixed"),
            (serde_json::to_value(Kinematics::Lagrangian), "lagrangian"),
        ] {
            assert_eq!(value.unwrap(), json!(text));
        }
    }
}
