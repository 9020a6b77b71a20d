//! Scene selection on the command line: `--case` or `--scene FILE`, then `--set`
//! overrides and the short flags, resolved into a validated scene.

use std::path::PathBuf;

use clap::Args;
use cspm_solver::scene::{case, parse_value, resolve_scene, Limits, ValidScene, CASES};
use serde_json::{json, Value};

use crate::UsageError;

/// Which scene to run and what to change in it.
#[derive(Debug, Clone, Args)]
pub struct SceneArgs {
    /// A built-in case: pulse, soft, rigid, absorbing, bounce, packet, interface,
    /// source; in 2D pulse2d, duct2d, plane2d; in 3D pulse3d.
    #[arg(long, conflicts_with = "scene")]
    pub case: Option<String>,
    /// A scene file (TOML).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Override a scene field by dotted path, e.g. numerics.dx=0.05 (repeatable).
    /// The value is JSON or TOML (arrays and inline tables:
    /// output.receivers=[{x=10.0,every=1000}]), else a bare string (method=sph).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Particle spacing dx, m.
    #[arg(long, allow_negative_numbers = true)]
    pub dx: Option<f64>,
    /// Courant number c0 dt / dx.
    #[arg(long, allow_negative_numbers = true)]
    pub cfl: Option<f64>,
    /// Smoothing length over spacing, h / dx.
    #[arg(long, allow_negative_numbers = true)]
    pub h_ratio: Option<f64>,
    /// Derivative operator: cspm, sph (linearised; alias sph-linear), sph-printed
    /// (eq. 17/19 as printed), cspm-adjoint, or in 2D and 3D cspm-full (the full
    /// corrective matrix) and cspm-stable (skew and exact for linear fields on any
    /// cloud: energy-stable).
    #[arg(long)]
    pub method: Option<String>,
    /// End time, s (a case's snapshot times past it are dropped; times given with
    /// --times or in a scene file are kept, and one past t_end is an error).
    #[arg(long, allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Snapshot times, s, comma separated.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub times: Option<Vec<f64>>,
    /// Include x (y, z), p and the exact p of the fluid particles in each
    /// snapshot.
    #[arg(long)]
    pub fields: bool,
    /// A TOML file layered over the embedded config/default.toml, for its
    /// [limits] (as are CSPM_LIMITS_* variables: CSPM_LIMITS_MAX_PARTICLES=10000000
    /// lets a 10^7-particle scene run).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
}

impl SceneArgs {
    /// The validated scene these arguments describe.
    pub fn resolve(&self) -> Result<ValidScene, UsageError> {
        let base = self.base()?;
        let mut overrides = Vec::new();
        for item in &self.set {
            let (k, v) = item
                .split_once('=')
                .ok_or_else(|| UsageError(format!("--set {item}: expected KEY=VALUE")))?;
            overrides.push((k.trim().to_string(), set_value(v.trim())));
        }
        for (field, v) in [
            ("numerics.dx", self.dx),
            ("numerics.cfl", self.cfl),
            ("numerics.h_ratio", self.h_ratio),
            ("numerics.t_end", self.t_end),
        ] {
            // JSON has no NaN or infinity: catch them before they turn into null.
            if let Some(v) = v.filter(|v| !v.is_finite()) {
                return Err(UsageError(format!(
                    "{field}: must be a finite number, got {v}"
                )));
            }
        }
        if let Some(t) = self.times.iter().flatten().find(|t| !t.is_finite()) {
            return Err(UsageError(format!(
                "output.times: must be finite numbers, got {t}"
            )));
        }
        let mut push = |k: &str, v: Option<Value>| {
            if let Some(v) = v {
                overrides.push((k.to_string(), v));
            }
        };
        push("numerics.dx", self.dx.map(|v| json!(v)));
        push("numerics.cfl", self.cfl.map(|v| json!(v)));
        push("numerics.h_ratio", self.h_ratio.map(|v| json!(v)));
        push("numerics.method", self.method.as_ref().map(|v| json!(v)));
        push("numerics.t_end", self.t_end.map(|v| json!(v)));
        push("output.times", self.times.as_ref().map(|t| json!(t)));
        if self.fields {
            push("output.fields", Some(json!(true)));
        }
        // A case's snapshot times follow t_end however it was set; times the user
        // wrote (a scene file's, --times, --set output.times) are kept as given.
        let times_given = self.file_gives_times()?;
        resolve_scene(base, &overrides, &self.limits()?, times_given)
            .map_err(|e| UsageError(e.to_string()))
    }

    /// The scene limits of the settings (config/default.toml, `--config`, then
    /// the CSPM_LIMITS_* variables).
    pub fn limits(&self) -> Result<Limits, UsageError> {
        let settings = crate::settings::Settings::load(self.config.as_deref(), std::env::vars())?;
        Ok(settings.scene_limits())
    }

    /// Whether the scene file (if any) sets `output.times` itself.
    fn file_gives_times(&self) -> Result<bool, UsageError> {
        Ok(match &self.scene {
            Some(path) if self.case.is_none() => {
                read_toml(path)?.pointer("/output/times").is_some()
            }
            _ => false,
        })
    }

    fn base(&self) -> Result<Value, UsageError> {
        match (&self.case, &self.scene) {
            (Some(name), _) => case(name).map(|s| s.to_value()).ok_or_else(|| {
                UsageError(format!(
                    "--case: unknown case `{name}` (one of {})",
                    CASES.join(", ")
                ))
            }),
            (None, Some(path)) => {
                let value = read_toml(path)?;
                // A scene file names only what differs from the defaults; `case`
                // may also pick a built-in case to start from.
                let mut base = value
                    .get("case")
                    .and_then(Value::as_str)
                    .map(|n| case(n).ok_or_else(|| UsageError(format!("case: unknown case `{n}`"))))
                    .transpose()?
                    .unwrap_or_default()
                    .to_value();
                let mut value = value;
                if let Value::Object(map) = &mut value {
                    map.remove("case");
                }
                cspm_solver::scene::merge(&mut base, &value);
                Ok(base)
            }
            (None, None) => Err(UsageError("give --case NAME or --scene FILE".into())),
        }
    }
}

/// A `--set` value: JSON if it parses (numbers, booleans, `[0.1, 0.2]`), else a TOML
/// value (`[{x=10.0,every=1000}]`, `{kind="soft"}`, `'text'`), else the bare text
/// (`sph`). A TOML infinity or NaN, or a date, stays text: JSON has no such number,
/// and the scene's own error then names the field.
pub fn set_value(text: &str) -> Value {
    if let Ok(value) = serde_json::from_str(text) {
        return value;
    }
    fn finite(v: &toml::Value) -> bool {
        match v {
            toml::Value::Float(f) => f.is_finite(),
            toml::Value::Datetime(_) => false,
            toml::Value::Array(items) => items.iter().all(finite),
            toml::Value::Table(t) => t.values().all(finite),
            _ => true,
        }
    }
    toml::from_str::<toml::Table>(&format!("value = {text}"))
        .ok()
        .and_then(|mut t| t.remove("value"))
        .filter(finite)
        .and_then(|v| serde_json::to_value(v).ok())
        .unwrap_or_else(|| parse_value(text))
}

/// A scene file as a JSON value, its errors naming the file.
fn read_toml(path: &std::path::Path) -> Result<Value, UsageError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| UsageError(format!("--scene {}: {e}", path.display())))?;
    toml::from_str(&text).map_err(|e| {
        UsageError(format!(
            "--scene {}: {}",
            path.display(),
            e.to_string()
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" ")
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_values_read_json_then_toml_then_text() {
        assert_eq!(set_value("0.05"), json!(0.05));
        assert_eq!(set_value("[0.1, 0.2]"), json!([0.1, 0.2]));
        assert_eq!(set_value("sph"), json!("sph"));
        assert_eq!(set_value("true"), json!(true));
        assert_eq!(
            set_value("[{x=10.0,every=1000}]"),
            json!([{"x": 10.0, "every": 1000}])
        );
        assert_eq!(set_value("{kind = 'soft'}"), json!({"kind": "soft"}));
        assert_eq!(set_value("'quoted'"), json!("quoted"));
        assert_eq!(set_value("inf"), json!("inf"));
        assert_eq!(set_value("[1.0, nan]"), json!("[1.0, nan]"));
        assert_eq!(set_value("1979-05-27"), json!("1979-05-27"));
    }
}
