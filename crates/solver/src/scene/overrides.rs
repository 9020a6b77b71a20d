//! Dotted-path overrides (`--set numerics.dx=0.05`, a sweep's grid keys) on a
//! scene's JSON value, and the resolution of a base with overrides into a
//! validated scene.

use serde_json::Value;

use super::error::SceneError;
use super::limits::Limits;
use super::schema::Scene;
use super::valid::ValidScene;

/// The short names [`expand_key`] accepts, each with the dotted path it stands for.
pub const SHORT_KEYS: &[&str] = &[
    "dx",
    "h_ratio",
    "cfl",
    "method",
    "integrator",
    "kinematics",
    "t_end",
    "kernel",
    "reuse_tolerance",
    "jitter",
    "seed",
    "cloud",
    "c0",
    "rho0",
    "x_min",
    "x_max",
    "omega",
    "direction",
    "scale",
    "x0",
    "times",
    "fields",
    "probes",
    "samples",
    "receivers",
    "exact",
];

/// A scene's refusal of an unknown top-level field that `key` (a `--set` or grid
/// key) put there, told as what a key may be: one of [`SHORT_KEYS`] or a dotted
/// path into a section. Any other error comes back as it was.
pub fn explain_unknown_key(key: &str, error: SceneError) -> SceneError {
    let path = expand_key(key);
    if path.contains('.') || error.field != path || !error.message.starts_with("unknown field") {
        return error;
    }
    let sections = error
        .message
        .split_once("expected one of ")
        .map_or(String::new(), |(_, s)| format!(" (sections: {s})"));
    let message = format!(
        "`{key}` is not a scene key: use a short key ({}) or a dotted path into a scene \
         section, e.g. numerics.h_ratio, boundary.right.kind, wave.x0{sections}",
        SHORT_KEYS.join(", ")
    );
    SceneError::with_kind(error.kind, error.field, message)
}

/// Short names accepted wherever a scene key is expected (`--set`, sweep grids):
/// [`SHORT_KEYS`].
pub fn expand_key(key: &str) -> String {
    match key {
        "dx" | "h_ratio" | "cfl" | "method" | "integrator" | "kinematics" | "t_end" | "kernel"
        | "reuse_tolerance" | "jitter" | "seed" | "cloud" => format!("numerics.{key}"),
        "c0" | "rho0" => format!("medium.{key}"),
        "x_min" | "x_max" => format!("domain.{key}"),
        "omega" | "direction" | "scale" | "x0" => format!("wave.{key}"),
        "times" | "fields" | "probes" | "samples" | "receivers" | "exact" => {
            format!("output.{key}")
        }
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
    let scene = Scene::from_value(value).map_err(|e| {
        match overrides.iter().find(|(k, _)| expand_key(k) == e.field) {
            Some((k, _)) => explain_unknown_key(k, e),
            None => e,
        }
    })?;
    ValidScene::new(scene, limits)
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

    #[test]
    fn every_short_key_expands_and_an_unknown_key_names_them() {
        for key in SHORT_KEYS {
            assert!(expand_key(key).contains('.'), "{key}");
        }
        let base = super::super::case("pulse").unwrap().to_value();
        let e = resolve(
            base,
            &[("h/dx".to_string(), Value::from(1.45))],
            &Limits::default(),
        )
        .unwrap_err();
        assert_eq!(e.field, "h/dx");
        for word in [
            "short key",
            "dx, h_ratio, cfl, method",
            "dotted path",
            "numerics",
        ] {
            assert!(e.message.contains(word), "{word}: {}", e.message);
        }
    }
}
