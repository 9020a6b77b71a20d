//! Scene selection on the command line: `--case` or `--scene FILE`, then `--set`
//! overrides and the short flags, resolved into a validated scene.

use std::path::PathBuf;

use clap::Args;
use cspm_solver::scene::{case, parse_value, resolve, Limits, ValidScene, CASES};
use serde_json::{json, Value};

use crate::UsageError;

/// Which scene to run and what to change in it.
#[derive(Debug, Clone, Args)]
pub struct SceneArgs {
    /// A built-in case: pulse, soft, rigid, absorbing.
    #[arg(long, conflicts_with = "scene")]
    pub case: Option<String>,
    /// A scene file (TOML).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Override a scene field by dotted path, e.g. numerics.dx=0.05 (repeatable).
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
    /// Derivative operator: cspm or sph.
    #[arg(long)]
    pub method: Option<String>,
    /// End time, s (snapshot times past it are dropped unless --times is given).
    #[arg(long, allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Snapshot times, s, comma separated.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub times: Option<Vec<f64>>,
    /// Include x, p and the exact p of the fluid particles in each snapshot.
    #[arg(long)]
    pub fields: bool,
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
            overrides.push((k.trim().to_string(), parse_value(v.trim())));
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
        if let Some(times) = &self.times {
            push("output.times", Some(json!(times)));
        } else if let Some(t_end) = self.t_end {
            let kept: Vec<f64> = base["output"]["times"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(Value::as_f64)
                        .filter(|&t| t <= t_end)
                        .collect()
                })
                .unwrap_or_default();
            push("output.times", Some(json!(kept)));
        }
        if self.fields {
            push("output.fields", Some(json!(true)));
        }
        resolve(base, &overrides, &Limits::default()).map_err(|e| UsageError(e.to_string()))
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
                let text = std::fs::read_to_string(path)
                    .map_err(|e| UsageError(format!("--scene {}: {e}", path.display())))?;
                let value: Value = toml::from_str(&text).map_err(|e| {
                    UsageError(format!(
                        "--scene {}: {}",
                        path.display(),
                        e.to_string()
                            .split_whitespace()
                            .collect::<Vec<_>>()
                            .join(" ")
                    ))
                })?;
                // A scene file names only what differs from the defaults; `name`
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
