//! The scene schema: every field one run reads, as plain serde types with their
//! defaults (the paper's Table 1 pulse), TOML on disk and JSON over HTTP alike.

use serde::{Deserialize, Serialize};
use serde_json::Value;

use super::error::{finite, positive, SceneError};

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

    pub(crate) fn validate(&self, domain: &Domain) -> Result<(), SceneError> {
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
/// that spacing in both directions (../shared/DESIGN.md "Two dimensions"), with
/// `dims = 3` the box to `[z_min, z_max]` ("Three dimensions").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Domain {
    /// Left end, m. Default -50.
    pub x_min: f64,
    /// Right end, m. Default 150.
    pub x_max: f64,
    /// 1 (default, left out of the scene's JSON so 1D scenes keep their
    /// identity), 2 or 3.
    #[serde(skip_serializing_if = "is_one")]
    pub dims: u8,
    /// 2D only: bottom side, m. Default `x_min` (a square).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y_min: Option<f64>,
    /// 2D only: top side, m. Default `x_max`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub y_max: Option<f64>,
    /// 3D only: back side, m. Default `x_min` (a cube).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z_min: Option<f64>,
    /// 3D only: front side, m. Default `x_max`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z_max: Option<f64>,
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
    /// The back side in force, m (3D).
    pub fn z_min(&self) -> f64 {
        self.z_min.unwrap_or(self.x_min)
    }
    /// The front side in force, m (3D).
    pub fn z_max(&self) -> f64 {
        self.z_max.unwrap_or(self.x_max)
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
    /// 3D only: the `gaussian` pulse's centre's z at t = 0, m. Default 0.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub z0: Option<f64>,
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

/// The two ends (and in 2D the bottom and top sides, in 3D also back and front).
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
    /// 3D only: the side at z_min. Default rigid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub back: Option<Boundary>,
    /// 3D only: the side at z_max. Default rigid.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub front: Option<Boundary>,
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
    /// `pml` sides only: layers of particles the layer adds beyond the side
    /// (`super::layer::DEFAULT_THICKNESS` when not given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub thickness: Option<u32>,
    /// `pml` sides only: m in the damping profile sigma(d) = sigma_max (d / L)^m
    /// (`super::layer::DEFAULT_PROFILE_ORDER` when not given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub profile_order: Option<f64>,
    /// `pml` sides only: the design reflection R0 of a plane wave at normal
    /// incidence off the layer and its wall, which sets sigma_max = (m + 1) c0
    /// ln(1 / R0) / (2 L) (`super::layer::DEFAULT_REFLECTION` when not given).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reflection: Option<f64>,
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

    pub(crate) fn validate(&self, at: &str) -> Result<(), SceneError> {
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
    /// A perfectly matched layer (split-field, Berenger): `thickness` rows of
    /// particles beyond the side in which p and v are damped, graded from zero
    /// at the side, ending on a rigid wall; 2D only (`crate::pml`).
    Pml,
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
    /// pml: p split into its x and y parts, each damped by its direction's
    /// profile (Berenger's split field).
    SplitField,
}

impl BoundaryKind {
    /// The default variant of this kind (the better one measured; README.md).
    pub fn default_variant(self) -> BoundaryVariant {
        match self {
            BoundaryKind::Incident | BoundaryKind::Absorbing => BoundaryVariant::Mur,
            BoundaryKind::Soft | BoundaryKind::Rigid | BoundaryKind::Source => {
                BoundaryVariant::Image
            }
            BoundaryKind::Pml => BoundaryVariant::SplitField,
        }
    }

    pub(crate) fn allows(self, v: BoundaryVariant) -> bool {
        use BoundaryVariant::*;
        match self {
            BoundaryKind::Incident => matches!(v, Mur | Exact),
            BoundaryKind::Soft | BoundaryKind::Rigid => matches!(v, Image | Literal),
            BoundaryKind::Absorbing => matches!(v, Mur),
            BoundaryKind::Source => matches!(v, Image),
            BoundaryKind::Pml => matches!(v, SplitField),
        }
    }

    /// Reflection coefficient of the exact solution: -1 soft, +1 rigid, 0 open.
    pub fn reflection(self) -> f64 {
        match self {
            BoundaryKind::Soft | BoundaryKind::Source => -1.0,
            BoundaryKind::Rigid => 1.0,
            BoundaryKind::Incident | BoundaryKind::Absorbing | BoundaryKind::Pml => 0.0,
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
    /// 2D only: the particle cloud, `lattice` (default) or `relaxed` (blue noise,
    /// even spacing without a lattice), either moved by `jitter`. Not written
    /// when `lattice`, so scenes that do not set it keep their serialised form
    /// (and identity).
    #[serde(skip_serializing_if = "CloudKind::is_lattice")]
    pub cloud: CloudKind,
}

impl Numerics {
    /// Whether the particles start on the lattice: the lattice cloud, no jitter.
    pub fn on_lattice(&self) -> bool {
        self.cloud.is_lattice() && self.jitter == 0.0
    }
}

/// Particle clouds in the plane (`numerics.cloud`), each then moved by
/// `numerics.jitter`, seeded by `numerics.seed`, the boundary rows on the walls,
/// one particle per lattice site.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CloudKind {
    /// The lattice (moved by the jitter).
    #[default]
    Lattice,
    /// Blue noise: each interior particle drawn about its site, then relaxed
    /// by a few steps of a short-range repulsion between particles closer than
    /// dx (even spacing without a lattice).
    Relaxed,
}

impl CloudKind {
    /// Whether this is the default, the (jittered) lattice.
    pub fn is_lattice(&self) -> bool {
        *self == CloudKind::Lattice
    }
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
    /// 2D: one operator for the gradient and the divergence, skew in the
    /// particles' volumes (so the semi-discrete acoustic energy is conserved on
    /// any cloud, walls by images included) and exact for linear fields (so
    /// second order): the summation-by-parts weights of Chiu, Wang, Hu &
    /// Jameson (2012), the least change to `cspm-full` that is both
    /// (`space::stable`). On an undisturbed lattice it is `cspm-full`.
    CspmStable,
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
    /// Whether the run computes the scene's exact solution (default true): with
    /// `false` no exact field is evaluated, so `l_error`, `m_error` and `shift`
    /// are null (each snapshot's `notes` says none was asked), as are the exact
    /// values of probes, receivers and samples, and the snapshot fields carry no
    /// `p_exact`; a closed box may then run past the image pulses its exact
    /// solution would sum (the exact solution's term limit is the initial
    /// field's). The numerics are the same either way: the initial field (the
    /// wave at t = 0 with the images that reach the domain then) and an
    /// incident side's free wave are still evaluated, to the same bits. Left out
    /// of the scene's JSON when true, so scenes keep their identity.
    #[serde(skip_serializing_if = "is_true")]
    pub exact: bool,
}

/// Most field samples per snapshot time (`output.samples`).
pub const MAX_SAMPLES: usize = 4096;

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn is_true(b: &bool) -> bool {
    *b
}

/// A point in space recorded over time (`output.receivers[i]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Receiver {
    /// Position, m, in [x_min, x_max].
    pub x: f64,
    /// 2D and 3D: position along y, m, in [y_min, y_max] (left out of 1D
    /// scenes, whose JSON and identity it leaves as they were).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y: Option<f64>,
    /// 3D: position along z, m, in [z_min, z_max].
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub z: Option<f64>,
    /// Steps between samples (at least 1); the first at t = 0.
    pub every: u64,
}

/// A point in space and time (`output.probes[i]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Probe {
    /// Position, m, in [x_min, x_max].
    pub x: f64,
    /// 2D and 3D: position along y, m, in [y_min, y_max] (left out of 1D
    /// scenes).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub y: Option<f64>,
    /// 3D: position along z, m, in [z_min, z_max].
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub z: Option<f64>,
    /// Time, s, in [0, t_end].
    pub t: f64,
}

impl Receiver {
    /// Its position `[x, y, z]`, 0 along the axes the scene does not have.
    pub fn point(&self) -> [f64; 3] {
        [self.x, self.y.unwrap_or(0.0), self.z.unwrap_or(0.0)]
    }
}

impl Probe {
    /// Its position `[x, y, z]`, 0 along the axes the scene does not have.
    pub fn point(&self) -> [f64; 3] {
        [self.x, self.y.unwrap_or(0.0), self.z.unwrap_or(0.0)]
    }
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
            z_min: None,
            z_max: None,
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
            z0: None,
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
            thickness: None,
            profile_order: None,
            reflection: None,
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
            cloud: CloudKind::Lattice,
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
            exact: true,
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

/// The six sides of a 3D scene as `(field, boundary)`: left, right, bottom,
/// top, back, front; those not given are rigid (the 3D sides are walls).
pub fn space_sides(s: &Scene) -> [(&'static str, Boundary); 6] {
    let rigid = Boundary {
        kind: BoundaryKind::Rigid,
        ..Boundary::default()
    };
    let b = &s.boundary;
    [
        ("boundary.left", b.left),
        ("boundary.right", b.right),
        ("boundary.bottom", b.bottom.unwrap_or(rigid)),
        ("boundary.top", b.top.unwrap_or(rigid)),
        ("boundary.back", b.back.unwrap_or(rigid)),
        ("boundary.front", b.front.unwrap_or(rigid)),
    ]
}

/// The four sides as `(field, boundary)`; bottom and top default to absorbing.
pub fn plane_sides(s: &Scene) -> [(&'static str, Boundary); 4] {
    let absorbing = Boundary {
        kind: BoundaryKind::Absorbing,
        ..Boundary::default()
    };
    [
        ("boundary.left", s.boundary.left),
        ("boundary.right", s.boundary.right),
        ("boundary.bottom", s.boundary.bottom.unwrap_or(absorbing)),
        ("boundary.top", s.boundary.top.unwrap_or(absorbing)),
    ]
}
