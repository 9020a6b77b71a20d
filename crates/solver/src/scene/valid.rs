//! Validation ("parse, don't validate"): a [`Scene`] becomes a [`ValidScene`],
//! the only thing the solver runs, with every bound checked once and the
//! quantities run (dx fitted to the domain, dt shrunk to end on t_end) derived.

use super::error::*;
use super::limits::{finite, numerics_bounds, positive, snapshot_steps, time_steps, Limits};
use super::plane::PlaneGrid;
use super::schema::*;
use super::space::SpaceGrid;

/// What one evaluation of one exact-solution term (a pulse: an exp and a cos) costs,
/// in particle-steps (a step is a few multiply-adds a particle), for the work limit.
const EXACT_EVAL_COST: f64 = 16.0;

/// A scene that passed validation, with the quantities derived from it.
#[derive(Debug, Clone, PartialEq)]
pub struct ValidScene {
    scene: Scene,
    particles: usize,
    dx: f64,
    steps: u64,
    dt: f64,
    snapshot_steps: Vec<u64>,
    /// 2D scenes: the lattice's fluid particles per row and rows.
    plane: Option<PlaneGrid>,
    /// 3D scenes: the lattice's fluid particles per axis.
    space: Option<SpaceGrid>,
}

impl ValidScene {
    /// Validates a scene under the given limits.
    pub fn new(scene: Scene, limits: &Limits) -> Result<Self, SceneError> {
        match scene.domain.dims {
            1 => {
                super::plane::refuse_in_1d(&scene)?;
                super::space::refuse_below_3d(&scene)?;
            }
            2 => {
                super::space::refuse_below_3d(&scene)?;
                let v = super::plane::validate(&scene, limits)?;
                return Ok(Self {
                    scene,
                    particles: v.grid.nx * v.grid.ny,
                    dx: v.dx,
                    steps: v.steps,
                    dt: v.dt,
                    snapshot_steps: v.snapshot_steps,
                    plane: Some(v.grid),
                    space: None,
                });
            }
            3 => {
                let v = super::space::validate(&scene, limits)?;
                return Ok(Self {
                    scene,
                    particles: v.grid.n.iter().product(),
                    dx: v.dx,
                    steps: v.steps,
                    dt: v.dt,
                    snapshot_steps: v.snapshot_steps,
                    plane: None,
                    space: Some(v.grid),
                });
            }
            d => {
                return Err(SceneError::new(
                    "domain.dims",
                    format!("must be 1, 2 or 3, got {d}"),
                ))
            }
        }
        let m = &scene.medium;
        positive("medium.c0", m.c0)?;
        positive("medium.rho0", m.rho0)?;
        let d = &scene.domain;
        finite("domain.x_min", d.x_min)?;
        finite("domain.x_max", d.x_max)?;
        if d.x_min >= d.x_max {
            return Err(SceneError::new(
                "domain.x_max",
                format!("must exceed domain.x_min ({} >= {})", d.x_min, d.x_max),
            ));
        }
        m.validate(d)?;
        scene.wave.validate()?;
        for (side, b) in [
            ("left", &scene.boundary.left),
            ("right", &scene.boundary.right),
        ] {
            super::layer::validate(&format!("boundary.{side}"), b)?;
            if b.kind == BoundaryKind::Pml {
                // The layer is damped after the per-row step's updates, on the
                // lattice of fixed particles in one medium.
                let n = &scene.numerics;
                let why = if n.kinematics != Kinematics::Fixed {
                    Some("fixed particles (kinematics = fixed)")
                } else if n.integrator != Integrator::Leapfrog {
                    Some("the staggered leapfrog (integrator = leapfrog)")
                } else if matches!(n.method, Method::SphPrinted | Method::CspmAdjoint) {
                    Some("method cspm or sph")
                } else if !scene.medium.layers.is_empty() {
                    Some("a uniform medium (no medium.layers)")
                } else if n.jitter != 0.0 {
                    Some("the lattice (no jitter)")
                } else {
                    None
                };
                if let Some(why) = why {
                    return Err(SceneError::new(
                        format!("boundary.{side}.kind"),
                        format!("a perfectly matched layer in 1D takes {why}"),
                    ));
                }
            }
            if let Some(v) = b.variant {
                if !b.kind.allows(v) {
                    return Err(SceneError::new(
                        format!("boundary.{side}.variant"),
                        format!("{v:?} is not a variant of {:?}", b.kind).to_lowercase(),
                    ));
                }
            }
            if let Some(signal) = &b.signal {
                if b.kind != BoundaryKind::Source {
                    return Err(SceneError::new(
                        format!("boundary.{side}.signal"),
                        "applies to a source end (kind = \"source\") only",
                    ));
                }
                signal.validate(&format!("boundary.{side}.signal"))?;
            }
        }
        let n = &scene.numerics;
        if n.method == Method::SphPrinted {
            // Its step (crate::printed) is written for the staggered time levels on
            // fixed particles: moving particles would need their kernel gradients
            // rebuilt, and the predictor form has no place for it.
            if n.kinematics != Kinematics::Fixed {
                return Err(SceneError::new(
                    "numerics.kinematics",
                    "method sph-printed runs on fixed particles only (kinematics = fixed)",
                ));
            }
            if n.integrator != Integrator::Leapfrog {
                return Err(SceneError::new(
                    "numerics.integrator",
                    "method sph-printed runs with the staggered leapfrog only \
                     (integrator = leapfrog)",
                ));
            }
            // Its masses and densities are written for one rho0 and c0.
            if !scene.medium.layers.is_empty() {
                return Err(SceneError::new(
                    "medium.layers",
                    "method sph-printed runs in a uniform medium only (no layers)",
                ));
            }
        }
        let (dx, cfl, t_end) = numerics_bounds(n)?;
        let tol = finite("numerics.reuse_tolerance", n.reuse_tolerance)?;
        if !(0.0..=0.1).contains(&tol) {
            return Err(SceneError::new(
                "numerics.reuse_tolerance",
                format!("must be in [0, 0.1] (a fraction of dx), got {tol}"),
            ));
        }
        let length = d.x_max - d.x_min;
        let cells = length / dx;
        // The lattice meets the domain at both ends: the spacing run is the asked-for
        // one shrunk (never grown) to a whole number of intervals, so the boundary
        // particles, the walls and the exact solution's reflection points coincide
        // for any dx. A spacing that divides the domain up to rounding is kept.
        let whole = cells.round();
        let intervals = if (cells - whole).abs() <= 1e-9 * cells.max(1.0) {
            whole
        } else {
            cells.ceil()
        };
        if !(intervals + 1.0 <= limits.max_particles as f64) {
            return Err(SceneError::over_limit(
                Limit::MaxParticles,
                "numerics.dx",
                format!(
                    "gives {:.0} particles, over the limit of {}",
                    intervals + 1.0,
                    limits.max_particles
                ),
            ));
        }
        let particles = intervals as usize + 1;
        if particles < 5 {
            return Err(SceneError::new(
                "numerics.dx",
                format!("leaves {particles} particles in the domain; at least 5 are needed"),
            ));
        }
        let dx_run = length / intervals;
        // The Courant number is that of the fastest layer (c0 without layers).
        let (steps, dt) = time_steps(t_end, cfl * dx_run / m.c_max(), limits)?;
        let extents = [(d.x_min, d.x_max), (0.0, 0.0), (0.0, 0.0)];
        super::limits::probes(&scene.output, 1, extents, t_end, limits)?;
        if scene.output.samples == 1 || scene.output.samples > MAX_SAMPLES {
            return Err(SceneError::new(
                "output.samples",
                format!(
                    "must be 0 (none) or 2 to {MAX_SAMPLES} points, got {}",
                    scene.output.samples
                ),
            ));
        }
        let receiver_samples = super::limits::receivers(&scene.output, 1, extents, steps, limits)?;
        let snapshot_steps = snapshot_steps(&scene.output.times, t_end, steps, dt, limits)?;
        if scene.output.fields {
            // x, p and exact p per fluid particle at every snapshot.
            let values = 3.0 * particles as f64 * snapshot_steps.len() as f64;
            if !(values <= limits.max_field_values as f64) {
                return Err(SceneError::over_limit(
                    Limit::MaxFieldValues,
                    "output.fields",
                    format!(
                        "would store {values:.0} values ({particles} particles at {} snapshots), \
                         over the limit of {}",
                        snapshot_steps.len(),
                        limits.max_field_values
                    ),
                ));
            }
        }
        // A layered medium's exact solution is a sum of rays (exact::Rays): the
        // pulse must start inside one layer and the rays reaching the domain by
        // t_end be countable; its terms count as images do. Without an exact
        // solution (`output.exact = false`) the rays still are the initial field
        // and the incident ends' input, and their bound stays; a uniform medium's
        // initial field sums only the images that reach the domain at t = 0.
        let exact = scene.output.exact;
        let rays = crate::exact::check_layers(&scene, t_end)?;
        let images = rays.unwrap_or_else(|| {
            if exact {
                crate::exact::image_count(&scene, t_end)
            } else {
                crate::exact::initial_image_count(&scene)
            }
        });
        if images > crate::exact::MAX_IMAGES {
            let field = scene.wave.width_field();
            let what = if exact {
                "its exact solution"
            } else {
                "its initial field"
            };
            return Err(SceneError::new(
                field,
                format!(
                    "makes the pulse {:.3e} m wide against a {length} m domain: {what} \
                     between these walls needs {images} images, more than the {} the solver \
                     sums (narrow the pulse with {field} or widen the domain)",
                    2.0 * crate::exact::pulse_reach(&scene),
                    crate::exact::MAX_IMAGES
                ),
            ));
        }
        // The work a run asks for, bounded whatever the scene: its steps, and the
        // exact solution (every image at every particle) at each snapshot and at t = 0
        // (without one, the initial field alone).
        let exact_evals = if exact {
            particles as f64 * images as f64 * (snapshot_steps.len() as f64 + 1.0)
                + images as f64 * receiver_samples
        } else {
            particles as f64 * images as f64
        };
        let work = particles as f64 * steps as f64 + EXACT_EVAL_COST * exact_evals;
        if !(work <= limits.max_particle_steps as f64) {
            let terms = if exact {
                format!(
                    "{images} exact-solution terms at {} snapshots",
                    snapshot_steps.len()
                )
            } else {
                format!("{images} initial-field terms")
            };
            return Err(SceneError::over_limit(
                Limit::MaxParticleSteps,
                "numerics.t_end",
                format!(
                    "needs {work:.3e} particle-steps of work ({particles} particles, {steps} \
                     steps, {terms}), over the limit of {:.3e}",
                    limits.max_particle_steps as f64
                ),
            ));
        }
        Ok(Self {
            scene,
            particles,
            dx: dx_run,
            steps,
            dt,
            snapshot_steps,
            plane: None,
            space: None,
        })
    }

    /// A 2D scene's lattice (`None` in 1D and 3D).
    pub fn plane(&self) -> Option<PlaneGrid> {
        self.plane
    }

    /// A 3D scene's lattice (`None` in 1D and 2D).
    pub fn space(&self) -> Option<SpaceGrid> {
        self.space
    }

    /// The scene's dimension: 1, 2 or 3.
    pub fn dims(&self) -> usize {
        self.scene.domain.dims as usize
    }

    /// The scene as given.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }
    /// Number of fluid particles (boundary particles included, virtual ones not).
    pub fn particles(&self) -> usize {
        self.particles
    }
    /// Number of time steps to t_end.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Time step, s: cfl dx / c0, shrunk to end exactly on t_end.
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Particle spacing run, m: `numerics.dx` shrunk to a whole number of intervals
    /// of the domain (equal to it whenever it divides the domain).
    pub fn dx(&self) -> f64 {
        self.dx
    }
    /// Courant number run, `c_max dt / dx` with the dt and dx of the run and the
    /// largest sound speed (c0 without layers); at most `numerics.cfl`: dt shrinks
    /// to end on t_end.
    pub fn cfl(&self) -> f64 {
        self.scene.medium.c_max() * self.dt / self.dx
    }
    /// The scene's physical wavelength, m, where it has one (`wave.kind =
    /// packet`), for the report's points per wavelength.
    pub fn wavelength(&self) -> Option<f64> {
        let s = &self.scene;
        if s.wave.kind == WaveKind::Packet {
            return Some(s.wave.wavelength());
        }
        // A harmonic source's wavelength in its end's layer.
        [
            (&s.boundary.left, s.domain.x_min),
            (&s.boundary.right, s.domain.x_max),
        ]
        .into_iter()
        .find_map(|(b, wall)| match (b.kind, b.signal.unwrap_or_default()) {
            (BoundaryKind::Source, sig) if sig.kind == SignalKind::Harmonic => {
                Some(s.medium.at(wall).0 / sig.frequency())
            }
            _ => None,
        })
    }
    /// Smoothing length h = h_ratio dx, m, with the spacing run.
    pub fn h(&self) -> f64 {
        self.scene.numerics.h_ratio * self.dx
    }
    /// Steps at which snapshots are taken, ascending, t_end last.
    pub fn snapshot_steps(&self) -> &[u64] {
        &self.snapshot_steps
    }
    /// Where and when the field is sampled (`output.samples`): the times as asked
    /// (each snapshot's requested time and t_end, ascending, each once), and the
    /// points evenly spaced over the domain, ends included. Empty without samples.
    pub fn sample_grid(&self) -> (Vec<f64>, Vec<f64>) {
        let o = &self.scene.output;
        if o.samples < 2 {
            return (Vec::new(), Vec::new());
        }
        let t_end = self.scene.numerics.t_end;
        let mut times: Vec<f64> = o.times.iter().map(|&t| t.min(t_end)).collect();
        times.push(t_end);
        times.sort_by(f64::total_cmp);
        times.dedup();
        let d = &self.scene.domain;
        let last = (o.samples - 1) as f64;
        let xs = (0..o.samples)
            .map(|k| d.x_min + (d.x_max - d.x_min) * k as f64 / last)
            .collect();
        (times, xs)
    }
    /// Variant in force at an end (the kind's default when none was given).
    pub fn variant(b: &Boundary) -> BoundaryVariant {
        b.variant.unwrap_or(b.kind.default_variant())
    }
}
