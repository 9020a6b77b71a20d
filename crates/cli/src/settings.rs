//! Typed settings of the binary, layered once at start-up: the embedded
//! `config/default.toml`, then a `--config FILE` (only what it names changes), then
//! `CSPM_<SECTION>_<KEY>` environment variables (`CSPM_SERVER_PORT=9000`,
//! `CSPM_DATABASE_PATH=/var/lib/cspm/cspm.db`), then command-line flags (applied by
//! the caller). Library crates read no environment: they get these values.

use std::net::IpAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use cspm_api::{ApiConfig, Token};
use cspm_queue::{QueueOptions, WorkerOptions};
use cspm_solver::scene::Limits;
use serde::Deserialize;

use crate::UsageError;

/// The embedded defaults, so the binary works from any folder.
pub const DEFAULTS: &str = include_str!("../../../config/default.toml");

/// Prefix of the environment overrides.
const ENV_PREFIX: &str = "CSPM_";

/// The short name of `CSPM_AUTH_TOKEN`.
const TOKEN_ENV: &str = "CSPM_TOKEN";

/// Everything `config/default.toml` holds.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Settings {
    /// Where the jobs live.
    pub database: DatabaseSettings,
    /// The HTTP server of `cspm serve` (and the default `--server` of the client).
    pub server: ServerSettings,
    /// The workers of `cspm serve`.
    pub workers: WorkerSettings,
    /// Who may change things.
    pub auth: AuthSettings,
    /// Bounds on what one sweep may ask for.
    pub limits: LimitSettings,
}

/// `[database]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DatabaseSettings {
    /// SQLite file, created on first start (relative paths from the working folder).
    pub path: PathBuf,
    /// A database URL (`postgres://...` or `sqlite:...`) used instead of `path`; the
    /// file's empty string is none.
    #[serde(deserialize_with = "database_url")]
    pub url: Option<String>,
}

impl DatabaseSettings {
    /// What `cspm_queue::Queue::open_url` opens: the URL if set, else the file path.
    pub fn target(&self) -> String {
        match &self.url {
            Some(url) => url.clone(),
            None => self.path.display().to_string(),
        }
    }

    /// Applies a `--database` flag: a URL, or a file path (which then wins over a
    /// configured URL).
    pub fn set(&mut self, target: &str) {
        if is_database_url(target) {
            self.url = Some(target.to_string());
        } else {
            self.url = None;
            self.path = PathBuf::from(target);
        }
    }
}

/// URL schemes `Queue::open_url` understands.
fn is_database_url(s: &str) -> bool {
    ["postgres://", "postgresql://", "sqlite:"]
        .iter()
        .any(|scheme| s.starts_with(scheme))
}

/// `""` as none; anything else must be a database URL.
fn database_url<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<String>, D::Error> {
    let s = String::deserialize(d)?;
    if s.is_empty() {
        Ok(None)
    } else if is_database_url(&s) {
        Ok(Some(s))
    } else {
        Err(serde::de::Error::custom(
            "must be empty or a URL starting postgres://, postgresql:// or sqlite: \
             (a file goes in database.path)",
        ))
    }
}

/// A positive, finite number of seconds.
fn positive_seconds<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
    let v = f64::deserialize(d)?;
    if v.is_finite() && v > 0.0 && v < 1e9 {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(serde::de::Error::custom(format!(
            "must be a positive number of seconds, got {v}"
        )))
    }
}

/// Zero or more seconds.
fn seconds<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
    let v = f64::deserialize(d)?;
    if (0.0..1e9).contains(&v) {
        Ok(Duration::from_secs_f64(v))
    } else {
        Err(serde::de::Error::custom(format!(
            "must be zero or more seconds, got {v}"
        )))
    }
}

/// `[server]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServerSettings {
    /// Address to listen on (`127.0.0.1`: this machine only).
    pub bind: String,
    /// TCP port; 0 picks a free one (the log line `listening on http://...` names it).
    pub port: u16,
    /// Largest request body, bytes.
    pub body_limit_bytes: usize,
    /// Longest a request may take before it is answered 408 (`request_timeout_s`).
    #[serde(rename = "request_timeout_s", deserialize_with = "positive_seconds")]
    pub request_timeout: Duration,
    /// Most requests answered at once (429 past it).
    pub max_in_flight: usize,
}

/// `[auth]`.
#[derive(Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AuthSettings {
    /// Bearer token of mutating requests; empty for none (loopback only).
    pub token: String,
}

impl std::fmt::Debug for AuthSettings {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let token = if self.token.is_empty() {
            "<none>"
        } else {
            "<redacted>"
        };
        f.debug_struct("AuthSettings")
            .field("token", &token)
            .finish()
    }
}

/// `[workers]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkerSettings {
    /// Jobs run at once; 0 means one per core.
    pub count: usize,
    /// Lease a worker holds on a job, renewed by each heartbeat (`lease_s`).
    #[serde(rename = "lease_s", deserialize_with = "positive_seconds")]
    pub lease: Duration,
    /// Heartbeat interval, also how soon a cancel reaches a running job
    /// (`heartbeat_s`).
    #[serde(rename = "heartbeat_s", deserialize_with = "positive_seconds")]
    pub heartbeat: Duration,
    /// Failed attempts (errors, expired leases) before a job is failed for good.
    pub max_attempts: i64,
    /// On shutdown, how long running jobs may go on before they are stopped and
    /// handed back to the queue (`shutdown_grace_s`).
    #[serde(rename = "shutdown_grace_s", deserialize_with = "seconds")]
    pub shutdown_grace: Duration,
}

/// `[limits]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitSettings {
    /// Most fluid particles one scene may have.
    pub max_particles: usize,
    /// Most time steps one scene may take.
    pub max_steps: u64,
    /// Most snapshot times one scene may ask for.
    pub max_snapshots: usize,
    /// Most points one sweep may expand into.
    pub max_sweep_points: usize,
    /// Most snapshot field values (x, p, exact p) one scene may store.
    pub max_field_values: usize,
    /// Most particle-steps (fluid particles times steps) one scene may take.
    pub max_particle_steps: u64,
}

impl Settings {
    /// The embedded defaults, then `file`, then the `CSPM_...` variables among `env`.
    pub fn load(
        file: Option<&Path>,
        env: impl IntoIterator<Item = (String, String)>,
    ) -> Result<Settings, UsageError> {
        let mut table: toml::Table = toml::from_str(DEFAULTS)
            .map_err(|e| UsageError(format!("embedded config/default.toml: {e}")))?;
        if let Some(path) = file {
            let text = std::fs::read_to_string(path)
                .map_err(|e| UsageError(format!("--config {}: {e}", path.display())))?;
            let layer: toml::Table = toml::from_str(&text).map_err(|e| {
                UsageError(format!("--config {}: {}", path.display(), one_line(&e)))
            })?;
            merge(&mut table, layer);
        }
        let mut env: Vec<(String, String)> = env
            .into_iter()
            .filter(|(k, _)| k.starts_with(ENV_PREFIX))
            .collect();
        env.sort();
        for (name, value) in env {
            if name == TOKEN_ENV {
                apply_env(&mut table, "CSPM_AUTH_TOKEN", &value)?;
            } else {
                apply_env(&mut table, &name, &value)?;
            }
        }
        let settings: Settings = serde_path_to_error::deserialize(toml::Value::Table(table))
            .map_err(|e| UsageError(format!("config: {}: {}", e.path(), e.inner())))?;
        settings.check()?;
        Ok(settings)
    }

    fn check(&self) -> Result<(), UsageError> {
        let w = &self.workers;
        if w.heartbeat >= w.lease {
            return Err(UsageError(format!(
                "config: workers.heartbeat_s: must be shorter than workers.lease_s ({} >= {})",
                w.heartbeat.as_secs_f64(),
                w.lease.as_secs_f64()
            )));
        }
        if w.max_attempts < 1 {
            return Err(UsageError(format!(
                "config: workers.max_attempts: must be at least 1, got {}",
                w.max_attempts
            )));
        }
        if self.server.max_in_flight == 0 {
            return Err(UsageError(
                "config: server.max_in_flight: must be at least 1".into(),
            ));
        }
        if self
            .auth
            .token
            .chars()
            .any(|c| c.is_whitespace() || c.is_control())
        {
            // The value itself is not shown: it is a secret.
            return Err(UsageError(
                "config: auth.token: must not contain spaces or control characters".into(),
            ));
        }
        if self.limits.max_sweep_points == 0 {
            return Err(UsageError(
                "config: limits.max_sweep_points: must be at least 1".into(),
            ));
        }
        Ok(())
    }

    /// The scene limits.
    pub fn scene_limits(&self) -> Limits {
        Limits {
            max_particles: self.limits.max_particles,
            max_steps: self.limits.max_steps,
            max_snapshots: self.limits.max_snapshots,
            max_field_values: self.limits.max_field_values,
            max_particle_steps: self.limits.max_particle_steps,
        }
    }

    /// The bearer token, if one is configured.
    pub fn token(&self) -> Option<Token> {
        Token::new(self.auth.token.clone())
    }

    /// Refuses to serve without a token anywhere but on a loopback address: an open
    /// API on a reachable address lets anyone submit and cancel work.
    pub fn check_exposure(&self) -> Result<(), UsageError> {
        let bind = self.server.bind.as_str();
        let loopback = bind.eq_ignore_ascii_case("localhost")
            || bind
                .trim_start_matches('[')
                .trim_end_matches(']')
                .parse::<IpAddr>()
                .is_ok_and(|ip| ip.is_loopback());
        if loopback || self.token().is_some() {
            return Ok(());
        }
        Err(UsageError(format!(
            "refusing to listen on {bind} without a token: anyone who can reach it could \
             submit and cancel sweeps. Set auth.token in the config or CSPM_TOKEN in the \
             environment, or bind to 127.0.0.1"
        )))
    }

    /// What the API enforces.
    pub fn api_config(&self) -> ApiConfig {
        ApiConfig {
            limits: self.scene_limits(),
            max_sweep_points: self.limits.max_sweep_points,
            body_limit: self.server.body_limit_bytes,
            request_timeout: self.server.request_timeout,
            max_in_flight: self.server.max_in_flight,
            token: self.token(),
        }
    }

    /// Worker count, with 0 meaning one per core.
    pub fn worker_count(&self) -> usize {
        match self.workers.count {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        }
    }

    /// How `cspm serve` opens the queue.
    pub fn queue_options(&self) -> QueueOptions {
        QueueOptions {
            max_attempts: self.workers.max_attempts,
            ..QueueOptions::default()
        }
    }

    /// How the workers of `cspm serve`, `cspm worker` and `cspm sweep run` run.
    pub fn worker_options(&self) -> WorkerOptions {
        let w = &self.workers;
        WorkerOptions {
            workers: self.worker_count(),
            lease: w.lease,
            heartbeat: w.heartbeat,
            poll: Duration::from_millis(250),
            shutdown_grace: w.shutdown_grace,
            rescue_every: w.lease / 2,
            ..WorkerOptions::default()
        }
    }

    /// The URL a client on this machine reaches the server at: the bind address (a
    /// loopback one in place of "any") and port.
    pub fn server_url(&self) -> String {
        let host = match self.server.bind.parse::<IpAddr>() {
            Ok(ip) if ip.is_unspecified() && ip.is_ipv4() => "127.0.0.1".to_string(),
            Ok(ip) if ip.is_unspecified() => "[::1]".to_string(),
            Ok(IpAddr::V6(ip)) => format!("[{ip}]"),
            _ => self.server.bind.clone(),
        };
        format!("http://{host}:{}", self.server.port)
    }
}

/// Deep merge: tables merge key by key, anything else in `layer` replaces.
fn merge(base: &mut toml::Table, layer: toml::Table) {
    for (key, value) in layer {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(l)) => merge(b, l),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

/// Applies one `CSPM_<SECTION>_<KEY>` variable. Variables whose section is not one of
/// the settings' are left alone; an unknown key of a known section is an error.
fn apply_env(table: &mut toml::Table, name: &str, value: &str) -> Result<(), UsageError> {
    let rest = name[ENV_PREFIX.len()..].to_ascii_lowercase();
    let Some((section, key)) = table
        .keys()
        .find(|s| rest.starts_with(&format!("{s}_")))
        .map(|s| (s.clone(), rest[s.len() + 1..].to_string()))
    else {
        return Ok(());
    };
    let Some(toml::Value::Table(entries)) = table.get_mut(&section) else {
        return Ok(());
    };
    let Some(current) = entries.get(&key) else {
        let known: Vec<String> = entries
            .keys()
            .map(|k| format!("{ENV_PREFIX}{}_{}", section, k).to_ascii_uppercase())
            .collect();
        return Err(UsageError(format!(
            "{name}: no setting {section}.{key} (known: {})",
            known.join(", ")
        )));
    };
    let parsed = match current {
        toml::Value::String(_) => toml::Value::String(value.to_string()),
        _ => toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .ok_or_else(|| {
                UsageError(format!(
                    "{name}: `{value}` is not a valid value for {section}.{key}"
                ))
            })?,
    };
    entries.insert(key, parsed);
    Ok(())
}

fn one_line(e: &impl std::fmt::Display) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
        pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn embedded_defaults_parse() {
        let s = Settings::load(None, env(&[])).unwrap();
        assert_eq!(s.server.bind, "127.0.0.1");
        assert_eq!(s.server.port, 8080);
        assert_eq!(s.database.path, PathBuf::from("cspm.db"));
        assert_eq!(s.server_url(), "http://127.0.0.1:8080");
        assert_eq!(s.scene_limits().max_particles, 2_000_000);
        assert_eq!(s.api_config().max_sweep_points, 2000);
    }

    #[test]
    fn the_libraries_defaults_are_the_embedded_ones() {
        let s = Settings::load(None, env(&[])).unwrap();
        let (api, ours) = (ApiConfig::default(), s.api_config());
        assert_eq!(
            (api.limits, api.max_sweep_points, api.body_limit),
            (ours.limits, ours.max_sweep_points, ours.body_limit)
        );
        assert_eq!(
            (api.request_timeout, api.max_in_flight),
            (ours.request_timeout, ours.max_in_flight)
        );
        let (lib, ours) = (WorkerOptions::default(), s.worker_options());
        assert_eq!(
            (lib.lease, lib.heartbeat, lib.shutdown_grace, lib.poll),
            (ours.lease, ours.heartbeat, ours.shutdown_grace, ours.poll)
        );
    }

    #[test]
    fn env_overrides_the_file_which_overrides_the_defaults() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("c.toml");
        std::fs::write(
            &file,
            "[server]\nport = 9000\nbind = \"0.0.0.0\"\n[workers]\ncount = 3\n",
        )
        .unwrap();
        let s = Settings::load(Some(&file), env(&[])).unwrap();
        assert_eq!((s.server.port, s.workers.count), (9000, 3));
        assert_eq!(
            s.server.request_timeout,
            Duration::from_secs(30),
            "untouched keys keep their default"
        );
        assert_eq!(s.server_url(), "http://127.0.0.1:9000");
        let s = Settings::load(
            Some(&file),
            env(&[
                ("CSPM_SERVER_PORT", "9100"),
                ("CSPM_DATABASE_PATH", "/tmp/x.db"),
                ("CSPM_WORKERS_HEARTBEAT_S", "0.5"),
                ("CSPM_LIMITS_MAX_SWEEP_POINTS", "10"),
                ("OTHER_THING", "1"),
                ("CSPM_UNRELATED", "ignored: not a section"),
            ]),
        )
        .unwrap();
        assert_eq!(s.server.port, 9100);
        assert_eq!(s.database.path, PathBuf::from("/tmp/x.db"));
        assert_eq!(s.database.target(), "/tmp/x.db", "no URL: the path");
        let by_url =
            Settings::load(None, env(&[("CSPM_DATABASE_URL", "postgres://u@h/db")])).unwrap();
        assert_eq!(
            by_url.database.target(),
            "postgres://u@h/db",
            "a URL wins over the path"
        );
        assert_eq!(s.database.url, None, "the file's empty string is no URL");
        let mut flagged = by_url.clone();
        flagged.database.set("/tmp/y.db");
        assert_eq!(
            flagged.database.target(),
            "/tmp/y.db",
            "a --database path wins"
        );
        flagged.database.set("sqlite:/tmp/z.db");
        assert_eq!(flagged.database.target(), "sqlite:/tmp/z.db");
        assert_eq!(s.workers.heartbeat, Duration::from_millis(500));
        assert_eq!(s.limits.max_sweep_points, 10);
        assert_eq!(s.workers.count, 3);
    }

    #[test]
    fn the_token_comes_from_the_config_or_cspm_token_and_is_never_printed() {
        let s = Settings::load(None, env(&[])).unwrap();
        assert!(s.token().is_none());
        assert!(s.api_config().token.is_none());
        let s = Settings::load(None, env(&[("CSPM_TOKEN", "tok-123")])).unwrap();
        assert_eq!(s.auth.token, "tok-123");
        assert_eq!(s.api_config().token, Token::new("tok-123"));
        let s = Settings::load(None, env(&[("CSPM_AUTH_TOKEN", "tok-456")])).unwrap();
        assert_eq!(s.auth.token, "tok-456");
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("c.toml");
        std::fs::write(&file, "[auth]\ntoken = \"tok-789\"\n").unwrap();
        let s = Settings::load(Some(&file), env(&[])).unwrap();
        assert_eq!(s.auth.token, "tok-789");
        assert!(!format!("{s:?}").contains("tok-789"), "{s:?}");
        assert!(!format!("{:?}", s.api_config()).contains("tok-789"));
        let e = Settings::load(None, env(&[("CSPM_TOKEN", "has space")])).unwrap_err();
        assert!(
            e.0.contains("auth.token") && !e.0.contains("has space"),
            "{}",
            e.0
        );
    }

    #[test]
    fn a_reachable_address_needs_a_token() {
        for bind in ["127.0.0.1", "127.0.0.2", "::1", "[::1]", "localhost"] {
            let s = Settings::load(None, env(&[("CSPM_SERVER_BIND", bind)])).unwrap();
            assert!(s.check_exposure().is_ok(), "{bind}");
        }
        for bind in ["0.0.0.0", "::", "192.0.2.7", "example.org"] {
            let s = Settings::load(None, env(&[("CSPM_SERVER_BIND", bind)])).unwrap();
            let e = s.check_exposure().unwrap_err();
            assert!(
                e.0.contains("without a token") && e.0.contains(bind),
                "{}",
                e.0
            );
            let s = Settings::load(
                None,
                env(&[("CSPM_SERVER_BIND", bind), ("CSPM_TOKEN", "t0k")]),
            )
            .unwrap();
            assert!(s.check_exposure().is_ok(), "{bind} with a token");
        }
    }

    #[test]
    fn bad_settings_name_the_key() {
        for (vars, needle) in [
            (&[("CSPM_SERVER_PORT", "eighty")][..], "CSPM_SERVER_PORT"),
            (&[("CSPM_SERVER_PORT", "70000")][..], "server.port"),
            (&[("CSPM_SERVER_PROT", "80")][..], "server.prot"),
            (
                &[("CSPM_WORKERS_HEARTBEAT_S", "60")][..],
                "workers.heartbeat_s",
            ),
            (&[("CSPM_WORKERS_LEASE_S", "-1")][..], "workers.lease_s"),
            (&[("CSPM_WORKERS_LEASE_S", "nan")][..], "workers.lease_s"),
            (
                &[("CSPM_WORKERS_SHUTDOWN_GRACE_S", "-2")][..],
                "workers.shutdown_grace_s",
            ),
            (
                &[("CSPM_SERVER_REQUEST_TIMEOUT_S", "0")][..],
                "server.request_timeout_s",
            ),
            (&[("CSPM_DATABASE_URL", "cspm.db")][..], "database.url"),
        ] {
            let e = Settings::load(None, env(vars)).unwrap_err();
            assert!(e.0.contains(needle), "{vars:?}: {}", e.0);
        }
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("c.toml");
        std::fs::write(&file, "[server]\nprot = 1\n").unwrap();
        let e = Settings::load(Some(&file), env(&[])).unwrap_err();
        assert!(e.0.contains("server") && e.0.contains("prot"), "{}", e.0);
    }
}
