//! Why a scene was refused: the field named, the kind of refusal, and the
//! configured limit it was over.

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

/// `v`, if finite; else the error naming `field`.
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

/// `v`, if finite and positive; else the error naming `field`.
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
