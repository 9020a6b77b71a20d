//! Scenes: everything one solver run needs, as a plain serde schema (TOML on disk,
//! JSON over HTTP), the built-in cases of the paper, dotted-path overrides, and
//! validation into a [`ValidScene`] ("parse, don't validate": the solver only ever
//! sees a validated scene).

use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A whole scene. Every field has a default (the paper's Table 1 pulse), so a file
/// or request may give only what it changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scene {
    /// Name of the scene (free text; built-in cases use their case name).
    pub name: String,
    /// The fluid at rest.
    pub medium: Medium,
    /// Where the fluid particles are.
    pub domain: Domain,
    /// Initial condition and free-field exact solution (eq. 39).
    pub wave: Wave,
    /// Treatment of the two ends of the domain.
    pub boundary: Boundaries,
    /// Discretisation parameters.
    pub numerics: Numerics,
    /// What to report.
    pub output: Output,
}

/// The medium at rest: uniform, or piecewise in layers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Medium {
    /// Speed of sound c0, m/s (of the first layer when there are layers).
    /// Default 340.
    pub c0: f64,
    /// Density at rest rho0, kg/m^3 (of the first layer). Default 1.0.
    pub rho0: f64,
    /// Further layers, each from its `x_start` to the next one's (the last to the
    /// right end), ascending and strictly inside the domain; the first layer, from
    /// the left end, is `c0` and `rho0`. Interfaces reflect and transmit exactly
    /// (R = (Z2 - Z1)/(Z2 + Z1), T = 2 Z2/(Z1 + Z2), Z = rho0 c0). Left out of the
    /// scene's JSON when empty, so uniform scenes keep their identity.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub layers: Vec<Layer>,
}

/// One layer of a piecewise medium (`medium.layers[i]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layer {
    /// Where the layer starts, m (it ends where the next starts).
    pub x_start: f64,
    /// Speed of sound, m/s.
    pub c0: f64,
    /// Density at rest, kg/m^3.
    pub rho0: f64,
}

/// Most layers a medium may have.
pub const MAX_LAYERS: usize = 100;

impl Medium {
    /// Sound speed and density at `x`: the layer whose `x_start` is the last at or
    /// before it (the first layer, `c0` and `rho0`, before any).
    pub fn at(&self, x: f64) -> (f64, f64) {
        let i = self.layers.partition_point(|l| l.x_start <= x);
        match i {
            0 => (self.c0, self.rho0),
            i => (self.layers[i - 1].c0, self.layers[i - 1].rho0),
        }
    }

    /// The largest sound speed, m/s: what the time step is set by.
    pub fn c_max(&self) -> f64 {
        self.layers.iter().fold(self.c0, |c, l| c.max(l.c0))
    }

    fn validate(&self, domain: &Domain) -> Result<(), SceneError> {
        positive("medium.c0", self.c0)?;
        positive("medium.rho0", self.rho0)?;
        if self.layers.len() > MAX_LAYERS {
            return Err(SceneError::new(
                "medium.layers",
                format!("has {} layers, more than {MAX_LAYERS}", self.layers.len()),
            ));
        }
        let mut last = domain.x_min;
        for (i, l) in self.layers.iter().enumerate() {
            let field = format!("medium.layers[{i}].x_start");
            finite(&field, l.x_start)?;
            if !(l.x_start > last && l.x_start < domain.x_max) {
                return Err(SceneError::new(
                    field,
                    format!(
                        "must lie inside the domain ({}, {}) and after the layer before it \
                         ({last}), got {}",
                        domain.x_min, domain.x_max, l.x_start
                    ),
                ));
            }
            last = l.x_start;
            positive(&format!("medium.layers[{i}].c0"), l.c0)?;
            positive(&format!("medium.layers[{i}].rho0"), l.rho0)?;
        }
        Ok(())
    }
}

/// The domain: in 1D particles fill `[x_min, x_max]` at spacing `numerics.dx`;
/// with `dims = 2` they fill `[x_min, x_max] x [y_min, y_max]` on a lattice of
/// that spacing in both directions (../shared/DESIGN.md "Two dimensions").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Domain {
    /// Left end, m. Default -50.
    pub x_min: f64,
    /// Right end, m. Default 150.
    pub x_max: f64,
    /// 1 (default, left out of the scene's JSON so 1D scenes keep their
    /// identity) or 2.
    #[serde(skip_serializing_if = "is_one")]
    pub dims: u8,
    /// 2D only: bottom side, m. Default `x_min` (a square).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y_min: Option<f64>,
    /// 2D only: top side, m. Default `x_max`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y_max: Option<f64>,
}

fn is_one(n: &u8) -> bool {
    *n == 1
}

impl Domain {
    /// The bottom side in force, m (2D).
    pub fn y_min(&self) -> f64 {
        self.y_min.unwrap_or(self.x_min)
    }
    /// The top side in force, m (2D).
    pub fn y_max(&self) -> f64 {
        self.y_max.unwrap_or(self.x_max)
    }
}

/// The initial wave (and with it the free-field exact solution): eq. 39 by
/// default, or one of the shapes of ../shared/DESIGN.md "More scenes in 1D".
/// Each shape's own fields are optional, left out of the scene's JSON unless
/// given (so scenes that predate them keep their identity), and refused on a
/// shape they do not belong to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Wave {
    /// Shape of the wave. Default `gaussian-modulated` (eq. 39).
    pub kind: WaveKind,
    /// `gaussian-modulated` only: angular frequency omega, rad/s; wavenumber
    /// k = omega / c0 (of the layer where the wave starts). Default 340.
    pub omega: f64,
    /// Direction of travel. Default right.
    pub direction: Direction,
    /// `gaussian-modulated` only: dimensionless factor on eq. 39's pressure
    /// (peak 10 Pa at k = 1). Default 1.
    pub scale: f64,
    /// Centre of the pulse at t = 0, m. Default 0.
    pub x0: f64,
    /// `gaussian`, `packet`, `ricker`: peak pressure, Pa (the packet's envelope
    /// peak). Default 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    /// `gaussian`: half width at half maximum b, m
    /// (`p0 = amplitude exp(-ln2 (x - x0)^2 / b^2)`). Default 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_width: Option<f64>,
    /// `packet`: wavelength of the carrier, m (physical, so a dx sweep converges to
    /// one wave; the report gives the points per wavelength). Default 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub wavelength: Option<f64>,
    /// `packet`: full width at half maximum of the Gaussian envelope, in
    /// wavelengths. Default 4.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cycles: Option<f64>,
    /// `ricker`: peak wavenumber k_p, rad/m
    /// (`p0 = amplitude (1 - k_p^2 xi^2 / 2) exp(-k_p^2 xi^2 / 4)`). Default 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub peak_wavenumber: Option<f64>,
    /// 2D only: the centre's y at t = 0, m (the `gaussian` pulse's centre; a plane
    /// wave's reference point with `x0`). Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y0: Option<f64>,
    /// 2D only, plane waves (every kind but `gaussian`, which is the radial CAA
    /// pulse): direction of travel, degrees from +x towards +y. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub direction_deg: Option<f64>,
}

/// Wave shapes (xi = x - x0 at t = 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaveKind {
    /// Eq. 39: `2k^2 [3 + 2 cos(k xi)] exp(-ln2/200 (k xi)^2)`, times `scale`.
    GaussianModulated,
    /// `amplitude exp(-ln2 xi^2 / half_width^2)`.
    Gaussian,
    /// A Gaussian-windowed sine, `amplitude sin(2 pi xi / wavelength)
    /// exp(-4 ln2 xi^2 / (cycles wavelength)^2)`: the classic dispersion test.
    Packet,
    /// The Ricker wavelet (Mexican hat) in space,
    /// `amplitude (1 - k_p^2 xi^2 / 2) exp(-k_p^2 xi^2 / 4)`.
    Ricker,
    /// No wave: the fluid at rest (for a source end).
    None,
}

/// Direction of travel along x.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Direction {
    /// Towards +x (v = p / (rho0 c0)).
    Right,
    /// Towards -x (v = -p / (rho0 c0)).
    Left,
    /// At rest at t = 0 (v = 0): the pulse splits into two halves, one each way.
    Standing,
}

impl Wave {
    /// `wave.amplitude` in force (default 1 Pa).
    pub fn amplitude(&self) -> f64 {
        self.amplitude.unwrap_or(1.0)
    }
    /// `wave.half_width` in force (default 2 m).
    pub fn half_width(&self) -> f64 {
        self.half_width.unwrap_or(2.0)
    }
    /// `wave.wavelength` in force (default 2 m).
    pub fn wavelength(&self) -> f64 {
        self.wavelength.unwrap_or(2.0)
    }
    /// `wave.cycles` in force (default 4).
    pub fn cycles(&self) -> f64 {
        self.cycles.unwrap_or(4.0)
    }
    /// `wave.peak_wavenumber` in force (default 1 rad/m).
    pub fn peak_wavenumber(&self) -> f64 {
        self.peak_wavenumber.unwrap_or(1.0)
    }

    /// The field that sets the width of this shape (what a too-wide pulse is
    /// refused under).
    pub(crate) fn width_field(&self) -> &'static str {
        match self.kind {
            WaveKind::GaussianModulated => "wave.omega",
            WaveKind::Gaussian => "wave.half_width",
            WaveKind::Packet => "wave.cycles",
            WaveKind::Ricker => "wave.peak_wavenumber",
            WaveKind::None => "wave.kind",
        }
    }

    /// Checks the fields of the shape and refuses those of other shapes.
    pub(crate) fn validate(&self) -> Result<(), SceneError> {
        use WaveKind as K;
        let defaults = Wave::default();
        positive("wave.omega", self.omega)?;
        positive("wave.scale", self.scale)?;
        finite("wave.x0", self.x0)?;
        let kind = serde_json::to_value(self.kind).expect("a kind serialises");
        let kind = kind.as_str().unwrap_or_default();
        let only = |field: &str, value: bool, shapes: &str| {
            if value {
                Err(SceneError::new(
                    field,
                    format!("applies to wave.kind = {shapes} only, not {kind}"),
                ))
            } else {
                Ok(())
            }
        };
        let gm = self.kind == K::GaussianModulated;
        only(
            "wave.omega",
            !gm && self.omega != defaults.omega,
            "gaussian-modulated",
        )?;
        only(
            "wave.scale",
            !gm && self.scale != defaults.scale,
            "gaussian-modulated",
        )?;
        let sized = matches!(self.kind, K::Gaussian | K::Packet | K::Ricker);
        only(
            "wave.amplitude",
            !sized && self.amplitude.is_some(),
            "gaussian, packet or ricker",
        )?;
        only(
            "wave.half_width",
            self.kind != K::Gaussian && self.half_width.is_some(),
            "gaussian",
        )?;
        only(
            "wave.wavelength",
            self.kind != K::Packet && self.wavelength.is_some(),
            "packet",
        )?;
        only(
            "wave.cycles",
            self.kind != K::Packet && self.cycles.is_some(),
            "packet",
        )?;
        only(
            "wave.peak_wavenumber",
            self.kind != K::Ricker && self.peak_wavenumber.is_some(),
            "ricker",
        )?;
        for (field, value) in [
            ("wave.amplitude", self.amplitude),
            ("wave.half_width", self.half_width),
            ("wave.wavelength", self.wavelength),
            ("wave.cycles", self.cycles),
            ("wave.peak_wavenumber", self.peak_wavenumber),
        ] {
            if let Some(v) = value {
                positive(field, v)?;
                // Far beyond any acoustic scene, and keeps every derived length
                // (reach, wavenumber) a finite, nonzero double.
                if !(1e-9..=1e9).contains(&v) {
                    return Err(SceneError::new(
                        field,
                        format!("must be in [1e-9, 1e9], got {v}"),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The two ends (and in 2D the bottom and top sides).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Boundaries {
    /// The end at x_min.
    pub left: Boundary,
    /// The end at x_max.
    pub right: Boundary,
    /// 2D only: the side at y_min. Default absorbing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bottom: Option<Boundary>,
    /// 2D only: the side at y_max. Default absorbing.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub top: Option<Boundary>,
}

/// One end of the domain. A wall sits on the end particle (the boundary particle),
/// with virtual particles beyond it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Boundary {
    /// What the end is. Default incident.
    pub kind: BoundaryKind,
    /// How it is built; `None` picks the kind's best measured variant.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub variant: Option<BoundaryVariant>,
    /// `source` ends only: the pressure the boundary particle is driven with
    /// (default: a 1 Pa, 170 Hz harmonic signal started over two periods).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub signal: Option<Signal>,
}

/// What a source end drives its boundary particle's pressure with
/// (`boundary.left.signal`), as a function of time; zero before t = 0 and
/// started smoothly (its value and first four derivatives are continuous there).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Signal {
    /// Its form. Default harmonic.
    pub kind: SignalKind,
    /// Peak pressure, Pa. Default 1.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    /// `harmonic`: frequency; `ricker`: peak frequency; Hz. Default 170 (a 2 m
    /// wavelength at 340 m/s).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency: Option<f64>,
    /// `harmonic`: periods of the smooth start, tau = ramp / frequency in
    /// `amplitude sin(2 pi f t) (1 - exp(-(t / tau)^4))`. Default 2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ramp: Option<f64>,
    /// `gaussian`: half width at half maximum w, s,
    /// `amplitude exp(-ln2 (t - delay)^2 / w^2)`. Default 0.0025.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub half_width: Option<f64>,
    /// `ricker`, `gaussian`: time of the peak, s; long enough that the signal at
    /// t = 0 is below 1e-12 of its peak (ricker: delay f >= 1.7; gaussian: delay
    /// >= 6.3 w). Default 2 / f (ricker), 8 w (gaussian).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub delay: Option<f64>,
}

/// Forms of a source signal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SignalKind {
    /// A sine of `frequency`, ramped up over `ramp` periods.
    Harmonic,
    /// The Ricker wavelet in time: `amplitude (1 - 2 (pi f tau)^2)
    /// exp(-(pi f tau)^2)`, tau = t - delay.
    Ricker,
    /// A Gaussian pulse in time.
    Gaussian,
}

impl Default for Signal {
    fn default() -> Self {
        Self {
            kind: SignalKind::Harmonic,
            amplitude: None,
            frequency: None,
            ramp: None,
            half_width: None,
            delay: None,
        }
    }
}

impl Signal {
    /// `amplitude` in force, Pa.
    pub fn amplitude(&self) -> f64 {
        self.amplitude.unwrap_or(1.0)
    }
    /// `frequency` in force, Hz.
    pub fn frequency(&self) -> f64 {
        self.frequency.unwrap_or(170.0)
    }
    /// `ramp` in force, periods.
    pub fn ramp(&self) -> f64 {
        self.ramp.unwrap_or(2.0)
    }
    /// `half_width` in force, s.
    pub fn half_width(&self) -> f64 {
        self.half_width.unwrap_or(0.0025)
    }
    /// `delay` in force, s.
    pub fn delay(&self) -> f64 {
        self.delay.unwrap_or(match self.kind {
            SignalKind::Ricker => 2.0 / self.frequency(),
            SignalKind::Gaussian => 8.0 * self.half_width(),
            SignalKind::Harmonic => 0.0,
        })
    }

    fn validate(&self, at: &str) -> Result<(), SceneError> {
        use SignalKind as K;
        let field = |name: &str| format!("{at}.{name}");
        let only = |name: &str, given: bool, kinds: &[K]| {
            if given && !kinds.contains(&self.kind) {
                let kind = serde_json::to_value(self.kind).expect("a kind serialises");
                Err(SceneError::new(
                    field(name),
                    format!("does not apply to a {} signal", kind.as_str().unwrap_or("")),
                ))
            } else {
                Ok(())
            }
        };
        only(
            "frequency",
            self.frequency.is_some(),
            &[K::Harmonic, K::Ricker],
        )?;
        only("ramp", self.ramp.is_some(), &[K::Harmonic])?;
        only("half_width", self.half_width.is_some(), &[K::Gaussian])?;
        only("delay", self.delay.is_some(), &[K::Ricker, K::Gaussian])?;
        for (name, value) in [
            ("amplitude", self.amplitude),
            ("frequency", self.frequency),
            ("ramp", self.ramp),
            ("half_width", self.half_width),
            ("delay", self.delay),
        ] {
            if let Some(v) = value {
                positive(&field(name), v)?;
                if !(1e-9..=1e9).contains(&v) {
                    return Err(SceneError::new(
                        field(name),
                        format!("must be in [1e-9, 1e9], got {v}"),
                    ));
                }
            }
        }
        // Started smoothly: the signal at t = 0 below 1e-12 of its peak, so the
        // fluid at rest and the launched wave agree there.
        match self.kind {
            K::Ricker if self.delay() * self.frequency() < 1.7 => Err(SceneError::new(
                field("delay"),
                format!(
                    "must be at least 1.7 / frequency = {:.4e} s (the wavelet at t = 0 is \
                     then below 1e-12 of its peak), got {}",
                    1.7 / self.frequency(),
                    self.delay()
                ),
            )),
            K::Gaussian if self.delay() < 6.3 * self.half_width() => Err(SceneError::new(
                field("delay"),
                format!(
                    "must be at least 6.3 half widths = {:.4e} s (the pulse at t = 0 is then \
                     below 1e-12 of its peak), got {}",
                    6.3 * self.half_width(),
                    self.delay()
                ),
            )),
            _ => Ok(()),
        }
    }
}

/// Kinds of end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryKind {
    /// Open end: virtual particles carry the scene's free wave (the pulse enters
    /// here) and let the scattered part leave.
    Incident,
    /// Pressure-release wall, dp = 0 (eq. 30-33).
    Soft,
    /// Rigid wall, dp/dn = 0 and v = 0 (eq. 34-36).
    Rigid,
    /// First-order Mur absorbing boundary (eq. 37-38).
    Absorbing,
    /// A source: the boundary particle's pressure is the end's `signal`, and the
    /// wave it launches is carried by the virtual particles; what comes back is
    /// reflected as by a soft wall (the pressure there is prescribed).
    Source,
}

/// How a boundary kind is realised by its virtual particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundaryVariant {
    /// soft/rigid: virtual particles mirror the fluid (odd/even images about the wall).
    Image,
    /// soft/rigid: the paper's formulas read literally (eq. 31-33, eq. 36).
    Literal,
    /// absorbing, incident: first-order Mur extrapolation (eq. 38); for `incident`,
    /// applied to the scattered field (total minus incoming wave).
    Mur,
    /// incident: virtual particles carry the exact free wave only (no absorption).
    Exact,
}

impl BoundaryKind {
    /// The default variant of this kind (the better one measured; README.md).
    pub fn default_variant(self) -> BoundaryVariant {
        match self {
            BoundaryKind::Incident | BoundaryKind::Absorbing => BoundaryVariant::Mur,
            BoundaryKind::Soft | BoundaryKind::Rigid | BoundaryKind::Source => {
                BoundaryVariant::Image
            }
        }
    }

    fn allows(self, v: BoundaryVariant) -> bool {
        use BoundaryVariant::*;
        match self {
            BoundaryKind::Incident => matches!(v, Mur | Exact),
            BoundaryKind::Soft | BoundaryKind::Rigid => matches!(v, Image | Literal),
            BoundaryKind::Absorbing => matches!(v, Mur),
            BoundaryKind::Source => matches!(v, Image),
        }
    }

    /// Reflection coefficient of the exact solution: -1 soft, +1 rigid, 0 open.
    pub fn reflection(self) -> f64 {
        match self {
            BoundaryKind::Soft | BoundaryKind::Source => -1.0,
            BoundaryKind::Rigid => 1.0,
            BoundaryKind::Incident | BoundaryKind::Absorbing => 0.0,
        }
    }
}

/// Discretisation parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Numerics {
    /// Derivative operator. Default cspm.
    pub method: Method,
    /// Time integrator. Default leapfrog (staggered).
    pub integrator: Integrator,
    /// Whether particles move. Default fixed.
    pub kinematics: Kinematics,
    /// Smoothing kernel. Only the cubic spline.
    pub kernel: Kernel,
    /// Initial particle spacing dx, m. Default 0.04.
    pub dx: f64,
    /// Smoothing length over spacing, h / dx. Default 1.45 (h = 0.058 m).
    pub h_ratio: f64,
    /// Courant number c0 dt / dx. Default 0.1.
    pub cfl: f64,
    /// End time, s. Default 0.25.
    pub t_end: f64,
    /// Lagrangian only: a row's kernel weights are rebuilt once the offset to one of
    /// its neighbours has changed by this fraction of dx since they were built.
    /// Default 1e-5 (the pulse strains particle offsets by ~2e-4 dx).
    pub reuse_tolerance: f64,
    /// Initial positions of the interior fluid particles moved by up to this
    /// fraction of dx, uniformly at random (end particles stay on the domain ends).
    /// Default 0.
    pub jitter: f64,
    /// Seed of the jitter, so a disordered run is reproducible. Default 1.
    pub seed: u64,
    /// Work-skipping shortcuts: `true` (default) or `false` for all of them, or a
    /// table switching each one (`[numerics.skip] active_region = false`).
    pub skip: Skip,
    /// 2D only: how the particles are placed. Default (and only) `square`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lattice: Option<LatticeKind>,
}

/// Particle lattices in the plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LatticeKind {
    /// A square lattice of spacing dx.
    Square,
}

/// `numerics.skip`: every shortcut on or off at once, or each on its own. It reads
/// either form and always writes the table (the shortcuts in force), so a scene
/// value has a table at `numerics.skip` that dotted paths can reach into
/// (`numerics.skip.weight_reuse=false`), and two spellings of one set of
/// shortcuts are one scene.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
pub enum Skip {
    /// All shortcuts on (`true`) or off (`false`).
    All(bool),
    /// Each shortcut on its own.
    Each(Skips),
}

/// The solver's shortcuts, each changing results by less than its stated tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Skips {
    /// Fixed particles on a lattice: one constant antisymmetric stencil instead of
    /// per-row weights (each pair of opposite neighbours one difference of the
    /// field), with the p and v updates interleaved in cache-sized blocks,
    /// when every row's weights equal the first row's to within the rounding of the
    /// positions (`operators::lattice_tolerance`: 1e-12, or 64 eps max|x| / dx if
    /// larger); results differ from the per-row weights' by rounding (tested to
    /// 1e-9 relative in l_error).
    pub uniform_stencil: bool,
    /// Rows whose p and v, and those of every particle within the reach of the
    /// next check interval, are below 1e-30 of the pulse amplitude are not updated;
    /// an incident end takes the free wave as zero while the pulse's envelope is
    /// beyond its reach over the end's particles (below 1e-40 of its peak for the
    /// modulated Gaussian, 2e-22 for the other shapes).
    pub active_region: bool,
    /// Lagrangian: weights reused until particles moved `reuse_tolerance` (off:
    /// every row rebuilt every step). At the default tolerance results stay within
    /// 1e-3 relative in l_error and 1e-2 in m_error of rebuilding every step.
    pub weight_reuse: bool,
}

impl Default for Skips {
    fn default() -> Self {
        Self {
            uniform_stencil: true,
            active_region: true,
            weight_reuse: true,
        }
    }
}

impl Default for Skip {
    fn default() -> Self {
        Skip::All(true)
    }
}

/// Two spellings of the same shortcuts are equal (`true` and the all-true table).
impl PartialEq for Skip {
    fn eq(&self, other: &Self) -> bool {
        self.resolve() == other.resolve()
    }
}
impl Eq for Skip {}

impl Serialize for Skip {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.resolve().serialize(serializer)
    }
}

impl Skip {
    /// The shortcuts in force.
    pub fn resolve(self) -> Skips {
        match self {
            Skip::All(on) => Skips {
                uniform_stencil: on,
                active_region: on,
                weight_reuse: on,
            },
            Skip::Each(s) => s,
        }
    }
}

/// Derivative operators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum Method {
    /// Corrective smoothed particle method, eq. 29, for both gradients.
    Cspm,
    /// Standard SPH, eq. 17 (sign corrected) and eq. 19, linearised: volumes
    /// `m_j / rho0 = dx` and `rho_i rho_j -> rho0^2`, so
    /// `Dp_i/Dt = -rho0 c0^2 sum_j dx (v_j - v_i) grad_i W_ij` and
    /// `Dv_i/Dt = -(1/rho0) sum_j dx (p_i + p_j) grad_i W_ij`. Also accepted as
    /// `sph-linear`.
    #[serde(alias = "sph-linear")]
    Sph,
    /// SPH as the paper prints it: eq. 19 kept whole,
    /// `Dv_i/Dt = -sum_j m_j (p_i + p_j) / (rho_i rho_j) grad_i W_ij`, and eq. 17 with
    /// its sign corrected as in `sph` (see `operators`),
    /// `Drho_i/Dt = +sum_j m_j (v_i - v_j) grad_i W_ij`, with masses
    /// `m_j = (rho0 + p_j(0)/c0^2) dx` fixed from the initial density (virtual
    /// particles included), densities `rho_j = rho0 + p_j/c0^2` and `p = c0^2 drho`.
    /// It differs from `sph` only at second order in the amplitude: the kept
    /// densities with the sum form `p_i + p_j` carry the wave at about
    /// `c0 (1 - 2 p/(rho0 c0^2))`, an amplitude-dependent speed the linear exact
    /// solution does not have. Fixed particles and the staggered `leapfrog` only.
    SphPrinted,
    /// 2D only: the corrected gradient with the full 2x2 corrective matrix (a 2x2
    /// inverse per particle: first-order consistent on disordered particles). In
    /// 1D it would be `cspm` itself.
    CspmFull,
    /// Not in the paper: the CSPM gradient in the momentum equation and its negative
    /// adjoint (`D_ij = -(V_j/V_i) G_ji`) in the continuity equation, so the
    /// discrete operator is skew-adjoint and conserves the acoustic energy on any
    /// particle distribution. Equal to `cspm` on a lattice; rows next to virtual
    /// particles keep plain CSPM, and volumes are the particles' own (half the
    /// distance between their neighbours). Measured (README.md, "Stability"): the
    /// interior conserves energy, but the adjoint of a consistent gradient is not
    /// itself consistent on disordered particles (its rows do not sum to zero), so
    /// errors are O(1) at jitter 0.1, and the plain-CSPM end rows still let it grow.
    CspmAdjoint,
}

/// Time integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum Integrator {
    /// Staggered leap-frog: p and x at whole steps, v at half steps.
    Leapfrog,
    /// Liu & Liu's predictor leap-frog: p and v stored at half steps, predicted to
    /// whole steps to evaluate the derivatives.
    LiuLeapfrog,
}

/// Particle kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub enum Kinematics {
    /// Particles stay where they start (consistent with the linearised equations).
    Fixed,
    /// Positions advance with v; kernels follow them.
    Lagrangian,
}

/// Smoothing kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// Eq. 3, normalised with 2/(3h) in 1D.
    CubicSpline,
}

/// What a run reports.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Output {
    /// Snapshot times, s; each in [0, t_end]. t_end is always reported as well.
    pub times: Vec<f64>,
    /// Whether snapshots carry the fields x and p (fluid particles).
    pub fields: bool,
    /// Points in space whose pressure history the run reports (and the exact
    /// one), every `every` steps from t = 0, interpolated as the probes are. Left
    /// out of the scene's JSON when empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub receivers: Vec<Receiver>,
    /// Points in space and time at which the run reports p (and the exact p),
    /// interpolated at fourth order (see `run`): the functionals of a GCI study.
    /// Left out of the scene's JSON when empty, so scenes without probes keep
    /// their identity.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub probes: Vec<Probe>,
    /// Field samples for self-convergence: p at this many points evenly spaced
    /// over [x_min, x_max] (ends included) at every snapshot time as asked
    /// (`times` and t_end), interpolated as probes are. The points depend on the
    /// domain alone, so every grid of a sweep samples the same ones. 0 (the
    /// default, left out of the scene's JSON) for none, else 2 to
    /// [`MAX_SAMPLES`].
    #[serde(skip_serializing_if = "is_zero")]
    pub samples: usize,
}

/// Most field samples per snapshot time (`output.samples`).
pub const MAX_SAMPLES: usize = 4096;

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A point in space recorded over time (`output.receivers[i]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Receiver {
    /// Position, m, in [x_min, x_max].
    pub x: f64,
    /// Steps between samples (at least 1); the first at t = 0.
    pub every: u64,
}

/// A point in space and time (`output.probes[i]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Position, m, in [x_min, x_max].
    pub x: f64,
    /// Time, s, in [0, t_end].
    pub t: f64,
}

impl Default for Medium {
    fn default() -> Self {
        Self {
            c0: 340.0,
            rho0: 1.0,
            layers: Vec::new(),
        }
    }
}
impl Default for Domain {
    fn default() -> Self {
        Self {
            x_min: -50.0,
            x_max: 150.0,
            dims: 1,
            y_min: None,
            y_max: None,
        }
    }
}
impl Default for Wave {
    fn default() -> Self {
        Self {
            kind: WaveKind::GaussianModulated,
            omega: 340.0,
            direction: Direction::Right,
            scale: 1.0,
            x0: 0.0,
            amplitude: None,
            half_width: None,
            wavelength: None,
            cycles: None,
            peak_wavenumber: None,
            y0: None,
            direction_deg: None,
        }
    }
}
impl Default for Boundary {
    fn default() -> Self {
        Self {
            kind: BoundaryKind::Incident,
            variant: None,
            signal: None,
        }
    }
}
impl Default for Numerics {
    fn default() -> Self {
        Self {
            method: Method::Cspm,
            integrator: Integrator::Leapfrog,
            kinematics: Kinematics::Fixed,
            kernel: Kernel::CubicSpline,
            dx: 0.04,
            h_ratio: 1.45,
            cfl: 0.1,
            t_end: 0.25,
            reuse_tolerance: 1e-5,
            jitter: 0.0,
            seed: 1,
            skip: Skip::default(),
            lattice: None,
        }
    }
}
impl Default for Output {
    fn default() -> Self {
        Self {
            times: vec![0.25],
            fields: false,
            receivers: Vec::new(),
            probes: Vec::new(),
            samples: 0,
        }
    }
}
impl Default for Scene {
    fn default() -> Self {
        Self {
            name: "pulse".into(),
            medium: Medium::default(),
            domain: Domain::default(),
            wave: Wave::default(),
            boundary: Boundaries::default(),
            numerics: Numerics::default(),
            output: Output::default(),
        }
    }
}

/// Names of the built-in cases.
pub const CASES: [&str; 11] = [
    "pulse",
    "soft",
    "rigid",
    "absorbing",
    "bounce",
    "packet",
    "interface",
    "source",
    "pulse2d",
    "duct2d",
    "plane2d",
];

/// A built-in case from the paper, or `None` for an unknown name.
///
/// `pulse` is section 4 / Table 1. `soft`, `rigid` and `absorbing` are section 5:
/// fluid from -10 m to the wall at 150 m, the part of the pulse left of -10 m
/// entering through an incident left end, snapshots at the times of figures 6-8.
/// `bounce` is a stress case: rigid walls at both ends, 20 crossings.
///
/// Beyond the paper (../shared/DESIGN.md "More scenes in 1D"): `packet`, the
/// dispersion test, a Gaussian-windowed sine of 2 m wavelength (50 points per
/// wavelength at the default dx) and four cycles at half maximum, travelling 51 m
/// between open ends. `interface`: that packet (two cycles) crossing from air-like
/// fluid (340 m/s, 1 kg/m^3) into a layer of twice the sound speed and density at
/// x = 50 m (Z2 / Z1 = 4: R = 0.6, T = 1.6, the transmitted packet twice as long),
/// until both halves are 12 m clear of the interface. `source`: the fluid at rest
/// and a harmonic source at the left end (1 Pa, 170 Hz: 2 m wavelength, started
/// over two periods), its wave 68 m into a 100 m pipe with an open right end.
///
/// In 2D (../shared/DESIGN.md "Two dimensions"; `plane::scene::case`): `pulse2d`,
/// `duct2d` and `plane2d`.
pub fn case(name: &str) -> Option<Scene> {
    let wall = |kind: BoundaryKind, times: &[f64]| {
        let mut s = Scene {
            name: name.to_string(),
            ..Scene::default()
        };
        s.domain = Domain {
            x_min: -10.0,
            x_max: 150.0,
            ..Domain::default()
        };
        s.boundary.right = Boundary {
            kind,
            ..Boundary::default()
        };
        s.numerics.t_end = times.iter().copied().fold(0.0, f64::max);
        s.output.times = times.to_vec();
        s
    };
    Some(match name {
        "pulse" => Scene::default(),
        "pulse2d" | "duct2d" | "plane2d" => crate::plane::scene::case(name)?,
        "soft" => wall(BoundaryKind::Soft, &[0.0, 0.2, 0.4, 0.5, 0.6, 0.8]),
        "rigid" => wall(BoundaryKind::Rigid, &[0.4, 0.8]),
        "absorbing" => wall(BoundaryKind::Absorbing, &[0.4, 0.45, 0.5, 0.6]),
        "bounce" => {
            // Stress: rigid walls at both ends of a 200 m pipe, the pulse crossing it
            // 20 times (11.76 s), snapshots every 5 crossings.
            let crossing = 200.0 / 340.0;
            let mut s = wall(
                BoundaryKind::Rigid,
                &[
                    5.0 * crossing,
                    10.0 * crossing,
                    15.0 * crossing,
                    20.0 * crossing,
                ],
            );
            s.domain = Domain {
                x_min: -100.0,
                x_max: 100.0,
                ..Domain::default()
            };
            s.boundary.left = Boundary {
                kind: BoundaryKind::Rigid,
                ..Boundary::default()
            };
            s
        }
        "packet" => {
            let mut s = Scene {
                name: name.to_string(),
                ..Scene::default()
            };
            s.domain = Domain {
                x_min: -20.0,
                x_max: 80.0,
                ..Domain::default()
            };
            // The shape's own defaults: 1 Pa, 2 m, 4 cycles.
            s.wave = Wave {
                kind: WaveKind::Packet,
                ..Wave::default()
            };
            s.numerics.t_end = 0.15;
            s.output.times = vec![0.05, 0.1, 0.15];
            s
        }
        "interface" => {
            let mut s = Scene {
                name: name.to_string(),
                ..Scene::default()
            };
            s.domain = Domain {
                x_min: 0.0,
                x_max: 100.0,
                ..Domain::default()
            };
            s.medium.layers = vec![Layer {
                x_start: 50.0,
                c0: 680.0,
                rho0: 2.0,
            }];
            s.wave = Wave {
                kind: WaveKind::Packet,
                amplitude: Some(1.0),
                wavelength: Some(2.0),
                cycles: Some(2.0),
                x0: 25.0,
                ..Wave::default()
            };
            s.numerics.t_end = 0.11;
            s.output.times = vec![0.0735, 0.11];
            s
        }
        "source" => {
            let mut s = Scene {
                name: name.to_string(),
                ..Scene::default()
            };
            s.domain = Domain {
                x_min: 0.0,
                x_max: 100.0,
                ..Domain::default()
            };
            s.wave = Wave {
                kind: WaveKind::None,
                ..Wave::default()
            };
            s.boundary.left = Boundary {
                kind: BoundaryKind::Source,
                signal: Some(Signal::default()),
                ..Boundary::default()
            };
            s.numerics.t_end = 0.2;
            s.output.times = vec![0.1, 0.2];
            s
        }
        _ => return None,
    })
}

/// A configured limit a scene or a sweep can be over: the bounds of [`Limits`] and
/// the sweep size. [`Limit::as_str`] is its config key (`limits.max_particles`, ...),
/// which the API answers and its rejection metrics count under.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Limit {
    /// Points of one sweep (the size of the grid's Cartesian product).
    MaxSweepPoints,
    /// [`Limits::max_particles`].
    MaxParticles,
    /// [`Limits::max_steps`].
    MaxSteps,
    /// [`Limits::max_snapshots`].
    MaxSnapshots,
    /// [`Limits::max_field_values`].
    MaxFieldValues,
    /// [`Limits::max_particle_steps`].
    MaxParticleSteps,
}

impl Limit {
    /// Every limit, in the order the metrics list them.
    pub const ALL: [Limit; 6] = [
        Limit::MaxSweepPoints,
        Limit::MaxParticles,
        Limit::MaxSteps,
        Limit::MaxSnapshots,
        Limit::MaxFieldValues,
        Limit::MaxParticleSteps,
    ];

    /// The limit's config key: `max_sweep_points`, `max_particles`, `max_steps`,
    /// `max_snapshots`, `max_field_values`, `max_particle_steps`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Limit::MaxSweepPoints => "max_sweep_points",
            Limit::MaxParticles => "max_particles",
            Limit::MaxSteps => "max_steps",
            Limit::MaxSnapshots => "max_snapshots",
            Limit::MaxFieldValues => "max_field_values",
            Limit::MaxParticleSteps => "max_particle_steps",
        }
    }
}

/// What kind of error a [`SceneError`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// The field has a value the schema or the solver does not accept.
    Invalid,
    /// The field's value is acceptable but asks for more than a configured limit.
    OverLimit(Limit),
    /// Stored state (a search chain, the job it belongs to) does not decode: the
    /// database's fault, not an input's.
    CorruptState,
}

/// A scene, sweep or search that failed to parse or validate, naming the offending
/// field by its dotted path (`numerics.dx`, `output.times[2]`), and what kind of
/// failure it is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SceneError {
    /// Invalid, over a limit, or corrupt stored state.
    pub kind: ErrorKind,
    /// Dotted path of the offending field.
    pub field: String,
    /// What is wrong with it.
    pub message: String,
}

impl SceneError {
    /// An error about `field`: an invalid value.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::with_kind(ErrorKind::Invalid, field, message)
    }

    /// `field` asks for more than `limit` allows.
    pub fn over_limit(limit: Limit, field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::with_kind(ErrorKind::OverLimit(limit), field, message)
    }

    /// Stored state at `field` does not decode.
    pub fn corrupt(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::with_kind(ErrorKind::CorruptState, field, message)
    }

    /// An error of `kind` about `field` (to re-word an error and keep its kind).
    pub fn with_kind(
        kind: ErrorKind,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self {
            kind,
            field: field.into(),
            message: message.into(),
        }
    }

    /// The limit this error is over, if it is over one.
    pub fn limit(&self) -> Option<Limit> {
        match self.kind {
            ErrorKind::OverLimit(limit) => Some(limit),
            ErrorKind::Invalid | ErrorKind::CorruptState => None,
        }
    }
}

impl Scene {
    /// Deserialises a scene from a JSON value, naming the field on error.
    pub fn from_value(value: Value) -> Result<Scene, SceneError> {
        serde_path_to_error::deserialize(value).map_err(|e| {
            let path = e.path().to_string();
            let field = if path == "." {
                "scene".to_string()
            } else {
                path
            };
            SceneError::new(field, e.into_inner().to_string())
        })
    }

    /// The scene as a JSON value (the input of [`set_path`] and [`merge`]).
    pub fn to_value(&self) -> Value {
        serde_json::to_value(self).expect("a scene always serialises")
    }
}

/// Short names accepted wherever a scene key is expected (`--set`, sweep grids).
pub fn expand_key(key: &str) -> String {
    match key {
        "dx" | "h_ratio" | "cfl" | "method" | "integrator" | "kinematics" | "t_end" | "kernel"
        | "reuse_tolerance" | "jitter" | "seed" => format!("numerics.{key}"),
        "c0" | "rho0" => format!("medium.{key}"),
        "x_min" | "x_max" => format!("domain.{key}"),
        "omega" | "direction" | "scale" | "x0" => format!("wave.{key}"),
        "times" | "fields" | "probes" | "samples" | "receivers" => format!("output.{key}"),
        other => other.to_string(),
    }
}

/// Sets the value at a dotted path (`numerics.dx`) inside a scene value, creating
/// objects on the way. The result is checked when the scene is parsed.
pub fn set_path(scene: &mut Value, key: &str, value: Value) -> Result<(), SceneError> {
    let path = expand_key(key);
    let mut node = scene;
    let parts: Vec<&str> = path.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(SceneError::new(
            key,
            "not a scene path (expected e.g. numerics.dx)",
        ));
    }
    for (i, part) in parts.iter().enumerate() {
        let obj = match node {
            Value::Object(map) => map,
            _ => {
                return Err(SceneError::new(
                    parts[..i].join("."),
                    "not a table: cannot set a key inside it",
                ))
            }
        };
        if i + 1 == parts.len() {
            obj.insert(part.to_string(), value);
            return Ok(());
        }
        node = obj
            .entry(part.to_string())
            .or_insert_with(|| Value::Object(Default::default()));
    }
    unreachable!("a path has at least one part")
}

/// Deep-merges `patch` into `base`: objects merge key by key, anything else replaces.
pub fn merge(base: &mut Value, patch: &Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                match b.get_mut(k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, p) => *b = p.clone(),
    }
}

/// Parses a command-line or query value: JSON if it parses (numbers, booleans,
/// arrays), a bare string otherwise (`method=sph`).
pub fn parse_value(text: &str) -> Value {
    serde_json::from_str(text).unwrap_or_else(|_| Value::String(text.to_string()))
}

/// Limits that keep one scene from exhausting memory or time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Most fluid particles a scene may have. Default 2,000,000.
    pub max_particles: usize,
    /// Most time steps a scene may take. Default 50,000,000.
    pub max_steps: u64,
    /// Most snapshot times. Default 1,000.
    pub max_snapshots: usize,
    /// Most values the snapshot fields of one run may hold (`output.fields`: x, p
    /// and exact p per fluid particle and snapshot), so one stored report stays a
    /// bounded size. Default 3,000,000 (about 60 MB of JSON).
    pub max_field_values: usize,
    /// Most particle-steps (fluid particles times steps) one scene may take, so no
    /// valid scene asks for unbounded work. Default 2e11 (a few minutes on one core).
    pub max_particle_steps: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_particles: 2_000_000,
            max_steps: 50_000_000,
            max_snapshots: 1_000,
            max_field_values: 3_000_000,
            max_particle_steps: 200_000_000_000,
        }
    }
}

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
}

/// A 2D scene's lattice of fluid particles (walls included), row by row from
/// `(x_min, y_min)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlaneGrid {
    /// Particles along x.
    pub nx: usize,
    /// Particles along y.
    pub ny: usize,
}

pub(crate) fn positive(field: &str, v: f64) -> Result<f64, SceneError> {
    if !v.is_finite() {
        Err(SceneError::new(
            field,
            format!("must be a finite number, got {v}"),
        ))
    } else if v <= 0.0 {
        Err(SceneError::new(field, format!("must be positive, got {v}")))
    } else {
        Ok(v)
    }
}

/// The bounds of `numerics` both dimensions share (dx, h/dx, CFL, t_end, jitter):
/// `(dx, cfl, t_end)`.
pub(crate) fn numerics_bounds(n: &Numerics) -> Result<(f64, f64, f64), SceneError> {
    let dx = positive("numerics.dx", n.dx)?;
    let h_ratio = positive("numerics.h_ratio", n.h_ratio)?;
    if !(0.55..=4.0).contains(&h_ratio) {
        return Err(SceneError::new(
            "numerics.h_ratio",
            format!("must be in [0.55, 4] (2h must reach a neighbour), got {h_ratio}"),
        ));
    }
    let cfl = positive("numerics.cfl", n.cfl)?;
    if cfl > 10.0 {
        return Err(SceneError::new(
            "numerics.cfl",
            format!("must be at most 10, got {cfl}"),
        ));
    }
    let t_end = positive("numerics.t_end", n.t_end)?;
    let jitter = finite("numerics.jitter", n.jitter)?;
    if !(0.0..=0.4).contains(&jitter) {
        return Err(SceneError::new(
            "numerics.jitter",
            format!("must be in [0, 0.4] (a fraction of dx), got {jitter}"),
        ));
    }
    Ok((dx, cfl, t_end))
}

/// The steps to `t_end` at most `dt_cfl` apart, and the step: a whole number of
/// steps ends exactly at t_end, dt shrinking (never growing) to make it so.
pub(crate) fn time_steps(
    t_end: f64,
    dt_cfl: f64,
    limits: &Limits,
) -> Result<(u64, f64), SceneError> {
    let ratio = t_end / dt_cfl;
    if !(ratio <= limits.max_steps as f64) {
        return Err(SceneError::over_limit(
            Limit::MaxSteps,
            "numerics.t_end",
            format!(
                "needs {ratio:.0} steps, over the limit of {}",
                limits.max_steps
            ),
        ));
    }
    let steps = if (ratio - ratio.round()).abs() <= 1e-6 {
        ratio.round()
    } else {
        ratio.ceil()
    } as u64;
    let steps = steps.max(1);
    Ok((steps, t_end / steps as f64))
}

/// The steps of the snapshots `times` asks for (each in [0, t_end]), t_end's
/// last, ascending, each once.
pub(crate) fn snapshot_steps(
    times: &[f64],
    t_end: f64,
    steps: u64,
    dt: f64,
    limits: &Limits,
) -> Result<Vec<u64>, SceneError> {
    if times.len() > limits.max_snapshots {
        return Err(SceneError::over_limit(
            Limit::MaxSnapshots,
            "output.times",
            format!(
                "has {} times, over the limit of {}",
                times.len(),
                limits.max_snapshots
            ),
        ));
    }
    let mut out = Vec::with_capacity(times.len() + 1);
    for (i, &t) in times.iter().enumerate() {
        let field = format!("output.times[{i}]");
        finite(&field, t)?;
        if t < 0.0 || t > t_end * (1.0 + 1e-12) {
            return Err(SceneError::new(
                field,
                format!("must be in [0, t_end = {t_end}], got {t}"),
            ));
        }
        out.push(((t / dt).round() as u64).min(steps));
    }
    out.push(steps);
    out.sort_unstable();
    out.dedup();
    Ok(out)
}

pub(crate) fn finite(field: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SceneError::new(
            field,
            format!("must be a finite number, got {v}"),
        ))
    }
}

impl ValidScene {
    /// Validates a scene under the given limits.
    pub fn new(scene: Scene, limits: &Limits) -> Result<Self, SceneError> {
        match scene.domain.dims {
            1 => crate::plane::scene::refuse_in_1d(&scene)?,
            2 => {
                let v = crate::plane::scene::validate(&scene, limits)?;
                return Ok(Self {
                    scene,
                    particles: v.grid.nx * v.grid.ny,
                    dx: v.dx,
                    steps: v.steps,
                    dt: v.dt,
                    snapshot_steps: v.snapshot_steps,
                    plane: Some(v.grid),
                });
            }
            d => {
                return Err(SceneError::new(
                    "domain.dims",
                    format!("must be 1 or 2, got {d}"),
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
        if scene.output.probes.len() > limits.max_snapshots {
            return Err(SceneError::over_limit(
                Limit::MaxSnapshots,
                "output.probes",
                format!(
                    "has {} probes, over the limit of {}",
                    scene.output.probes.len(),
                    limits.max_snapshots
                ),
            ));
        }
        let d = &scene.domain;
        for (i, probe) in scene.output.probes.iter().enumerate() {
            let x = format!("output.probes[{i}].x");
            finite(&x, probe.x)?;
            if probe.x < d.x_min || probe.x > d.x_max {
                return Err(SceneError::new(
                    x,
                    format!(
                        "must be in [x_min, x_max] = [{}, {}], got {}",
                        d.x_min, d.x_max, probe.x
                    ),
                ));
            }
            let t = format!("output.probes[{i}].t");
            finite(&t, probe.t)?;
            if probe.t < 0.0 || probe.t > t_end {
                return Err(SceneError::new(
                    t,
                    format!("must be in [0, t_end = {t_end}], got {}", probe.t),
                ));
            }
        }
        if scene.output.samples == 1 || scene.output.samples > MAX_SAMPLES {
            return Err(SceneError::new(
                "output.samples",
                format!(
                    "must be 0 (none) or 2 to {MAX_SAMPLES} points, got {}",
                    scene.output.samples
                ),
            ));
        }
        if scene.output.receivers.len() > limits.max_snapshots {
            return Err(SceneError::over_limit(
                Limit::MaxSnapshots,
                "output.receivers",
                format!(
                    "has {} receivers, over the limit of {}",
                    scene.output.receivers.len(),
                    limits.max_snapshots
                ),
            ));
        }
        // Each receiver sample holds t, p and the exact p: counted with the
        // snapshot fields against the same bound.
        let mut receiver_values = 0.0;
        for (i, r) in scene.output.receivers.iter().enumerate() {
            let x = format!("output.receivers[{i}].x");
            finite(&x, r.x)?;
            if r.x < d.x_min || r.x > d.x_max {
                return Err(SceneError::new(
                    x,
                    format!(
                        "must be in [x_min, x_max] = [{}, {}], got {}",
                        d.x_min, d.x_max, r.x
                    ),
                ));
            }
            let every = format!("output.receivers[{i}].every");
            if r.every == 0 {
                return Err(SceneError::new(every, "must be at least 1 (steps)"));
            }
            receiver_values += 3.0 * (steps / r.every + 1) as f64;
            if !(receiver_values <= limits.max_field_values as f64) {
                return Err(SceneError::over_limit(
                    Limit::MaxFieldValues,
                    every,
                    format!(
                        "would store {receiver_values:.0} values with the receivers before \
                         it ({steps} steps), over the limit of {}",
                        limits.max_field_values
                    ),
                ));
            }
        }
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
        // t_end be countable; its terms count as images do.
        let rays = crate::exact::check_layers(&scene, t_end)?;
        let images = rays.unwrap_or_else(|| crate::exact::image_count(&scene, t_end));
        if images > crate::exact::MAX_IMAGES {
            let field = scene.wave.width_field();
            return Err(SceneError::new(
                field,
                format!(
                    "makes the pulse {:.3e} m wide against a {length} m domain: its exact \
                     solution between these walls needs {images} images, more than the {} \
                     the solver sums (narrow the pulse with {field} or widen the domain)",
                    2.0 * crate::exact::pulse_reach(&scene),
                    crate::exact::MAX_IMAGES
                ),
            ));
        }
        // The work a run asks for, bounded whatever the scene: its steps, and the
        // exact solution (every image at every particle) at each snapshot and at t = 0.
        let exact_evals = particles as f64 * images as f64 * (snapshot_steps.len() as f64 + 1.0)
            + images as f64 * receiver_values / 3.0;
        let work = particles as f64 * steps as f64 + EXACT_EVAL_COST * exact_evals;
        if !(work <= limits.max_particle_steps as f64) {
            return Err(SceneError::over_limit(
                Limit::MaxParticleSteps,
                "numerics.t_end",
                format!(
                    "needs {work:.3e} particle-steps of work ({particles} particles, {steps} \
                     steps, {images} exact-solution terms at {} snapshots), over the limit of {:.3e}",
                    snapshot_steps.len(),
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
        })
    }

    /// A 2D scene's lattice (`None` in 1D).
    pub fn plane(&self) -> Option<PlaneGrid> {
        self.plane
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

/// Builds a validated scene from a base value (a built-in case, a file merged onto
/// one), overrides, and limits. Unless `times_given` (the user named
/// `output.times`, in the base or the overrides), the base's snapshot times follow
/// t_end: those after it are dropped (see [`follow_t_end`]).
pub fn resolve_scene(
    base: Value,
    overrides: &[(String, Value)],
    limits: &Limits,
    times_given: bool,
) -> Result<ValidScene, SceneError> {
    // Through the schema once, so every table a path may reach into is a table
    // (`numerics.skip = false` becomes the table it stands for).
    let mut value = Scene::from_value(base)?.to_value();
    for (k, v) in overrides {
        set_path(&mut value, k, v.clone())?;
    }
    let times_given = times_given || overrides.iter().any(|(k, _)| names_times(k));
    if !times_given {
        follow_t_end(&mut value);
    }
    ValidScene::new(Scene::from_value(value)?, limits)
}

/// [`resolve_scene`] where the base's times are defaults (a built-in case).
pub fn resolve(
    base: Value,
    overrides: &[(String, Value)],
    limits: &Limits,
) -> Result<ValidScene, SceneError> {
    resolve_scene(base, overrides, limits, false)
}

/// Whether a scene key (short name or dotted path) sets the snapshot times.
pub fn names_times(key: &str) -> bool {
    matches!(expand_key(key).as_str(), "output" | "output.times")
}

/// Drops the snapshot times after t_end from a scene value: a built-in case's
/// snapshots are defaults that follow t_end (t_end itself is always one), however
/// t_end was set (`--t-end`, `--set numerics.t_end`, a sweep's scene or grid).
/// Times the user gave are never dropped: one after t_end stays an error.
pub fn follow_t_end(value: &mut Value) {
    let Some(t_end) = value.pointer("/numerics/t_end").and_then(Value::as_f64) else {
        return;
    };
    if let Some(Value::Array(times)) = value.pointer_mut("/output/times") {
        times.retain(|t| t.as_f64().is_none_or(|t| t <= t_end * (1.0 + 1e-12)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn check(value: Value) -> Result<ValidScene, SceneError> {
        ValidScene::new(Scene::from_value(value)?, &Limits::default())
    }

    #[test]
    fn table1_defaults() {
        let s = check(case("pulse").unwrap().to_value()).unwrap();
        assert_eq!(s.particles(), 5001);
        assert_eq!(s.steps(), 21250);
        assert!((s.h() - 0.058).abs() < 1e-12);
        assert!((s.dt() - 0.1 * 0.04 / 340.0).abs() < 1e-15);
        assert_eq!(s.snapshot_steps(), &[21250]);
    }

    #[test]
    fn wall_cases_snapshot_where_the_paper_does() {
        let s = check(case("soft").unwrap().to_value()).unwrap();
        assert_eq!(s.particles(), 4001);
        assert_eq!(s.scene().numerics.t_end, 0.8);
        assert_eq!(s.snapshot_steps().len(), 6);
        assert_eq!(s.snapshot_steps()[0], 0);
        assert!(case("nope").is_none());
    }

    #[test]
    fn bad_fields_are_named() {
        let cases = [
            ("numerics.dx", json!({"numerics": {"dx": 0.0}})),
            ("numerics.dx", json!({"numerics": {"dx": -1.0}})),
            ("numerics.cfl", json!({"numerics": {"cfl": 0.0}})),
            ("numerics.h_ratio", json!({"numerics": {"h_ratio": 0.1}})),
            ("numerics.t_end", json!({"numerics": {"t_end": -0.1}})),
            (
                "domain.x_max",
                json!({"domain": {"x_min": 5.0, "x_max": 5.0}}),
            ),
            ("medium.c0", json!({"medium": {"c0": 0.0}})),
            ("numerics.dx", json!({"numerics": {"dx": 1e-6}})),
            (
                "output.fields",
                json!({"numerics": {"dx": 0.0002}, "output": {"fields": true}}),
            ),
            ("numerics.t_end", json!({"numerics": {"t_end": 1e6}})),
            ("output.times[1]", json!({"output": {"times": [0.1, 0.3]}})),
            ("numerics.method", json!({"numerics": {"method": "fem"}})),
            ("numerics.dx", json!({"numerics": {"dx": "small"}})),
            ("numerics.dxx", json!({"numerics": {"dxx": 0.1}})),
            (
                "boundary.right.variant",
                json!({"boundary": {"right": {"kind": "absorbing", "variant": "image"}}}),
            ),
            (
                "boundary.left.kind",
                json!({"boundary": {"left": {"kind": "sticky"}}}),
            ),
            ("wave.kind", json!({"wave": {"kind": "sine"}})),
            ("wave.direction", json!({"wave": {"direction": "up"}})),
            (
                "wave.half_width",
                json!({"wave": {"kind": "packet", "half_width": 1.0}}),
            ),
            (
                "wave.omega",
                json!({"wave": {"kind": "gaussian", "omega": 100.0}}),
            ),
            (
                "wave.scale",
                json!({"wave": {"kind": "ricker", "scale": 2.0}}),
            ),
            (
                "wave.amplitude",
                json!({"wave": {"kind": "gaussian-modulated", "amplitude": 2.0}}),
            ),
            (
                "wave.amplitude",
                json!({"wave": {"kind": "none", "amplitude": 2.0}}),
            ),
            (
                "wave.wavelength",
                json!({"wave": {"kind": "packet", "wavelength": -1.0}}),
            ),
            (
                "wave.cycles",
                json!({"wave": {"kind": "packet", "cycles": 1e12}}),
            ),
            (
                "wave.peak_wavenumber",
                json!({"wave": {"kind": "ricker", "peak_wavenumber": 0.0}}),
            ),
            (
                "wave.half_width",
                json!({"wave": {"kind": "gaussian", "half_width": "wide"}}),
            ),
            (
                "medium.layers[0].x_start",
                json!({"medium": {"layers": [{"x_start": 200.0, "c0": 1.0, "rho0": 1.0}]}}),
            ),
            (
                "medium.layers[1].x_start",
                json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0, "rho0": 1.0},
                                             {"x_start": 10.0, "c0": 1.0, "rho0": 1.0}]}}),
            ),
            (
                "medium.layers[0].c0",
                json!({"medium": {"layers": [{"x_start": 20.0, "c0": -1.0, "rho0": 1.0}]}}),
            ),
            // A missing field is named by its table, the message names the field.
            (
                "medium.layers[0]",
                json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0}]}}),
            ),
            (
                "medium.layers",
                json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0, "rho0": 1.0}]},
                       "numerics": {"method": "sph-printed"}}),
            ),
            // The pulse (eq. 39 at k = 1 reaches 260 m) may not straddle an interface.
            (
                "wave.x0",
                json!({"medium": {"layers": [{"x_start": 20.0, "c0": 1.0, "rho0": 1.0}]}}),
            ),
            (
                "boundary.right.signal",
                json!({"boundary": {"right": {"kind": "rigid", "signal": {"kind": "ricker"}}}}),
            ),
            (
                "boundary.left.signal.delay",
                json!({"boundary": {"left": {"kind": "source",
                    "signal": {"kind": "ricker", "frequency": 100.0, "delay": 0.01}}}}),
            ),
            (
                "boundary.left.signal.ramp",
                json!({"boundary": {"left": {"kind": "source", "signal": {"kind": "gaussian", "ramp": 2.0}}}}),
            ),
            (
                "boundary.left.signal.frequency",
                json!({"boundary": {"left": {"kind": "source", "signal": {"frequency": -3.0}}}}),
            ),
            (
                "boundary.left.signal.kind",
                json!({"boundary": {"left": {"kind": "source", "signal": {"kind": "chirp"}}}}),
            ),
            (
                "boundary.left.variant",
                json!({"boundary": {"left": {"kind": "source", "variant": "literal"}}}),
            ),
            (
                "output.receivers[1].every",
                json!({"output": {"receivers": [{"x": 1.0, "every": 3}, {"x": 2.0, "every": 0}]}}),
            ),
            (
                "output.receivers[0].x",
                json!({"output": {"receivers": [{"x": 1000.0, "every": 3}]}}),
            ),
            (
                "output.receivers[0].every",
                json!({"output": {"receivers": [{"x": 1.0, "every": 1}]},
                       "numerics": {"t_end": 20.0}}),
            ),
            // Between two walls a pulse far wider than the domain needs too many
            // images: refused under the field that sets its width.
            (
                "wave.half_width",
                json!({"wave": {"kind": "gaussian", "half_width": 1e6},
                       "boundary": {"left": {"kind": "rigid"}, "right": {"kind": "soft"}}}),
            ),
        ];
        for (field, value) in cases {
            let err = check(value.clone()).unwrap_err();
            assert_eq!(err.field, field, "{value}: {err}");
            assert!(!err.message.is_empty());
        }
    }

    #[test]
    fn set_path_expands_short_names_and_rejects_bad_paths() {
        let mut v = case("pulse").unwrap().to_value();
        set_path(&mut v, "dx", json!(0.05)).unwrap();
        set_path(&mut v, "boundary.right.kind", json!("soft")).unwrap();
        let s = Scene::from_value(v.clone()).unwrap();
        assert_eq!(s.numerics.dx, 0.05);
        assert_eq!(s.boundary.right.kind, BoundaryKind::Soft);
        assert!(set_path(&mut v, "numerics.dx.inner", json!(1)).is_err());
        assert!(set_path(&mut v, "numerics..dx", json!(1)).is_err());
    }

    #[test]
    fn merge_overrides_nested_fields_only() {
        let mut base = case("soft").unwrap().to_value();
        merge(&mut base, &json!({"numerics": {"h_ratio": 1.3}}));
        let s = Scene::from_value(base).unwrap();
        assert_eq!(s.numerics.h_ratio, 1.3);
        assert_eq!(s.numerics.dx, 0.04);
        assert_eq!(s.boundary.right.kind, BoundaryKind::Soft);
    }

    #[test]
    fn scene_round_trips_through_json() {
        for name in CASES {
            let s = case(name).unwrap();
            assert_eq!(Scene::from_value(s.to_value()).unwrap(), s);
        }
    }
}
