//! `cspm sweep submit|status|results|convergence|stability|cheapest|list|rerun|cancel|job`: a thin client
//! of the HTTP API, so scripts need no curl. Each command is one request; the
//! server's JSON (or CSV) goes to stdout as it came. An error body is shown as one
//! line on stderr: a 4xx (the request was wrong) exits 2, anything else 1.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context;
use clap::{Args, Subcommand};
use serde_json::{json, Value};

use cspm_api::Token;

use crate::UsageError;

/// Where the server is.
#[derive(Debug, Clone, Args)]
pub struct ServerArg {
    /// Base URL of the service (default: CSPM_URL, else
    /// http://<server.bind>:<server.port> of the config, i.e. http://127.0.0.1:8080).
    #[arg(long, value_name = "URL")]
    pub server: Option<String>,
    /// Bearer token for a server that requires one (default: CSPM_TOKEN, or
    /// auth.token of the config). Prefer the variable: arguments show up in `ps`.
    #[arg(long, value_name = "TOKEN")]
    pub token: Option<String>,
}

/// The client commands.
#[derive(Debug, Subcommand)]
pub enum ClientCommand {
    /// Submit a sweep file (the HTTP sweep body, JSON); prints {"id", "points", "jobs",
    /// "reused", "max_jobs"}.
    Submit {
        /// The sweep file.
        file: PathBuf,
        #[command(flatten)]
        format: Format,
        #[command(flatten)]
        server: ServerArg,
    },
    /// A sweep's counts per job status and progress.
    Status {
        /// Sweep id.
        id: i64,
        /// Show a progress bar until the sweep is finished, then print its status.
        #[arg(long)]
        watch: bool,
        /// Seconds between polls with --watch.
        #[arg(long, default_value_t = 0.5)]
        interval: f64,
        #[command(flatten)]
        format: Format,
        #[command(flatten)]
        server: ServerArg,
    },
    /// A sweep's results, one row per job (a search's or target's follow-ups
    /// included): a table on a terminal, JSON otherwise or with --json.
    Results {
        /// Sweep id.
        id: i64,
        /// CSV with a header row instead of JSON.
        #[arg(long, conflicts_with_all = ["json", "table"])]
        csv: bool,
        /// Print the JSON body (the default when stdout is not a terminal).
        #[arg(long)]
        json: bool,
        /// Print the table (the default on a terminal).
        #[arg(long, conflicts_with = "json")]
        table: bool,
        #[command(flatten)]
        server: ServerArg,
    },
    /// A sweep's convergence per group of points that differ only in dx: observed
    /// orders with their 95 % intervals, eq. 42's rates, the asymptotic range.
    Convergence {
        /// Sweep id.
        id: i64,
        /// Print the JSON body instead of the table.
        #[arg(long)]
        json: bool,
        /// Print the CSV table (one row per group).
        #[arg(long, conflicts_with = "json")]
        csv: bool,
        #[command(flatten)]
        server: ServerArg,
    },
    /// A sweep's stability limits per group of points that differ only in the
    /// searched key (its `search.key`, else `--key`, default cfl): a line per group
    /// on a terminal, JSON otherwise or with --json.
    Stability {
        /// Sweep id.
        id: i64,
        /// Key of a plain grid to read limits of (a search sweep uses its own).
        #[arg(long)]
        key: Option<String>,
        /// Print the JSON body (the default when stdout is not a terminal).
        #[arg(long)]
        json: bool,
        /// Print the table (the default on a terminal).
        #[arg(long, conflicts_with = "json")]
        table: bool,
        #[command(flatten)]
        server: ServerArg,
    },
    /// A target sweep's cheapest configuration per group: the pick, its
    /// stability margin, the limits per h/dx and every run of the search: a line
    /// per group on a terminal, JSON otherwise or with --json.
    Cheapest {
        /// Sweep id.
        id: i64,
        /// Print the JSON body (the default when stdout is not a terminal).
        #[arg(long)]
        json: bool,
        /// Print the table (the default on a terminal).
        #[arg(long, conflicts_with = "json")]
        table: bool,
        #[command(flatten)]
        server: ServerArg,
    },
    /// Sweeps, newest first: a table on a terminal, JSON otherwise or with --json.
    List {
        /// Page size.
        #[arg(long, default_value_t = 50)]
        limit: i64,
        /// Sweeps to skip.
        #[arg(long, default_value_t = 0)]
        offset: i64,
        /// Print the JSON body (the default when stdout is not a terminal).
        #[arg(long)]
        json: bool,
        /// Print the table (the default on a terminal).
        #[arg(long, conflicts_with = "json")]
        table: bool,
        #[command(flatten)]
        server: ServerArg,
    },
    /// Queue finished jobs of a sweep again (new attempts; history is kept).
    Rerun {
        /// Sweep id.
        id: i64,
        /// Which jobs: all, failed or diverged.
        #[arg(long, value_parser = ["all", "failed", "diverged"])]
        select: String,
        #[command(flatten)]
        format: Format,
        #[command(flatten)]
        server: ServerArg,
    },
    /// Cancel what has not finished in a sweep.
    Cancel {
        /// Sweep id.
        id: i64,
        #[command(flatten)]
        format: Format,
        #[command(flatten)]
        server: ServerArg,
    },
    /// One job: params, status, attempts, progress, result.
    Job {
        /// Job id.
        id: i64,
        #[command(flatten)]
        format: Format,
        #[command(flatten)]
        server: ServerArg,
    },
}

/// How a command that answers one object prints it.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct Format {
    /// Print the JSON answer, whatever stdout is.
    #[arg(long)]
    json: bool,
    /// Print the answer as aligned `field value` lines, whatever stdout is.
    #[arg(long, conflicts_with = "json")]
    table: bool,
}

impl ClientCommand {
    /// The answer's format flags of a command that answers one object.
    fn format(&self) -> Option<Format> {
        match self {
            // --watch ends its progress bar with the JSON on a line of its
            // own, on a terminal too (what a script under a pty reads).
            ClientCommand::Status { watch: true, .. } => None,
            ClientCommand::Submit { format, .. }
            | ClientCommand::Status { format, .. }
            | ClientCommand::Rerun { format, .. }
            | ClientCommand::Cancel { format, .. }
            | ClientCommand::Job { format, .. } => Some(*format),
            _ => None,
        }
    }

    fn server(&self) -> &ServerArg {
        match self {
            ClientCommand::Submit { server, .. }
            | ClientCommand::Status { server, .. }
            | ClientCommand::Results { server, .. }
            | ClientCommand::Convergence { server, .. }
            | ClientCommand::Stability { server, .. }
            | ClientCommand::Cheapest { server, .. }
            | ClientCommand::List { server, .. }
            | ClientCommand::Rerun { server, .. }
            | ClientCommand::Cancel { server, .. }
            | ClientCommand::Job { server, .. } => server,
        }
    }
}

/// Runs one client command against `--server` or `default_server`, with `--token`
/// or `default_token`.
pub fn run(
    command: &ClientCommand,
    default_server: &str,
    default_token: Option<Token>,
) -> anyhow::Result<()> {
    let args = command.server();
    let base = args
        .server
        .clone()
        .unwrap_or_else(|| default_server.to_string());
    let token = match &args.token {
        Some(text) => Some(
            Token::new(text.clone())
                .ok_or_else(|| UsageError("--token: must not be empty".into()))?,
        ),
        None => default_token,
    };
    let client = Client::new(&base, token)?;
    let out = match command {
        ClientCommand::Submit { file, .. } => {
            let body =
                std::fs::read(file).map_err(|e| UsageError(format!("{}: {e}", file.display())))?;
            client.post("/v1/sweeps", body)?
        }
        ClientCommand::Status {
            id,
            watch,
            interval,
            ..
        } => {
            if *watch {
                if !(interval.is_finite() && *interval > 0.0) {
                    return Err(UsageError("--interval: must be a positive number".into()).into());
                }
                watch_status(&client, *id, Duration::from_secs_f64(*interval))?
            } else {
                client.get(&format!("/v1/sweeps/{id}"))?
            }
        }
        ClientCommand::Results {
            id,
            csv,
            json,
            table,
            ..
        } => {
            let format = if *csv { "?format=csv" } else { "" };
            let text = client.get(&format!("/v1/sweeps/{id}/results{format}"))?;
            if !*csv && wants_table(*json, *table) {
                let body: cspm_api::model::ResultsBody = read_body(&text, "results")?;
                crate::sweep::results_table(&body.results)
            } else {
                text
            }
        }
        ClientCommand::Convergence { id, json, csv, .. } => {
            if *csv {
                client.get(&format!("/v1/sweeps/{id}/convergence?format=csv"))?
            } else {
                let text = client.get(&format!("/v1/sweeps/{id}/convergence"))?;
                if *json {
                    text
                } else {
                    #[derive(serde::Deserialize)]
                    struct Body {
                        convergence: Vec<cspm_study::convergence::ConvergenceGroup>,
                        #[serde(default)]
                        orders_by_group: Vec<cspm_study::convergence::SpaceTimeGroup>,
                    }
                    let body: Body = serde_json::from_str(&text)
                        .context("the server sent a convergence body this client cannot read")?;
                    crate::sweep::convergence_table(&body.convergence)
                        + &crate::sweep::orders_table(&body.orders_by_group)
                }
            }
        }
        ClientCommand::Stability {
            id,
            key,
            json,
            table,
            ..
        } => {
            let query = key.as_ref().map_or(String::new(), |k| format!("?key={k}"));
            let text = client.get(&format!("/v1/sweeps/{id}/stability{query}"))?;
            if wants_table(*json, *table) {
                let body: cspm_api::model::StabilityBody = read_body(&text, "stability")?;
                format!("key {}\n", body.key) + &crate::sweep::stability_table(&body.groups)
            } else {
                text
            }
        }
        ClientCommand::Cheapest {
            id, json, table, ..
        } => {
            let text = client.get(&format!("/v1/sweeps/{id}/cheapest"))?;
            if wants_table(*json, *table) {
                let body: cspm_api::model::CheapestBody = read_body(&text, "cheapest")?;
                crate::sweep::cheapest_table(&body.groups)
            } else {
                text
            }
        }
        ClientCommand::List {
            limit,
            offset,
            json,
            table,
            ..
        } => {
            let text = client.get(&format!("/v1/sweeps?limit={limit}&offset={offset}"))?;
            if wants_table(*json, *table) {
                let body: cspm_api::model::SweepListBody = read_body(&text, "list")?;
                crate::sweep::list_table(&body.sweeps)
            } else {
                text
            }
        }
        ClientCommand::Rerun { id, select, .. } => client.post(
            &format!("/v1/sweeps/{id}/rerun"),
            json!({ "select": select }).to_string().into_bytes(),
        )?,
        ClientCommand::Cancel { id, .. } => {
            client.post(&format!("/v1/sweeps/{id}/cancel"), b"{}".to_vec())?
        }
        ClientCommand::Job { id, .. } => client.get(&format!("/v1/jobs/{id}"))?,
    };
    let out = match command.format() {
        Some(f) if wants_table(f.json, f.table) => fields_table(&out),
        _ => out,
    };
    if out.ends_with('\n') {
        out!("{out}");
    } else {
        outln!("{out}");
    }
    Ok(())
}

/// A JSON object as aligned `field value` lines, for a terminal: nested values
/// that would not fit a line are summarised (`--json` prints them whole). A body
/// that is no object comes back as it is.
fn fields_table(text: &str) -> String {
    const WIDE: usize = 96;
    let Ok(Value::Object(map)) = serde_json::from_str::<Value>(text) else {
        return text.to_string();
    };
    let width = map.keys().map(|k| k.len()).max().unwrap_or(0);
    let mut summarised = false;
    let mut out = String::new();
    for (k, v) in &map {
        let shown = match v {
            Value::String(s) => s.clone(),
            Value::Null => "-".to_string(),
            Value::Object(o) if v.to_string().len() > WIDE => {
                summarised = true;
                format!("{{{} fields}}", o.len())
            }
            Value::Array(a) if v.to_string().len() > WIDE => {
                summarised = true;
                format!("[{} items]", a.len())
            }
            other => other.to_string(),
        };
        out += &format!("{k:<width$}  {shown}\n");
    }
    if summarised {
        out += "(--json prints the whole answer)\n";
    }
    out
}

/// Whether to print a table rather than the JSON body: `--table`, or a terminal
/// without `--json` (a pipe or a file gets the JSON, as scripts read it).
fn wants_table(json: bool, table: bool) -> bool {
    table || (!json && std::io::IsTerminal::is_terminal(&std::io::stdout()))
}

/// A body of the server's, read as `what`'s shape.
fn read_body<T: serde::de::DeserializeOwned>(text: &str, what: &str) -> anyhow::Result<T> {
    serde_json::from_str(text)
        .with_context(|| format!("the server sent a {what} body this client cannot read"))
}

/// Polls a sweep's status until no job is queued or running, showing its progress
/// on stderr (a bar on a terminal, a plain line per change otherwise); returns the
/// last status.
fn watch_status(client: &Client, id: i64, interval: Duration) -> anyhow::Result<String> {
    let mut progress = crate::progress::Progress::new(format!("sweep {id}"), 1);
    loop {
        let text = client.get(&format!("/v1/sweeps/{id}"))?;
        let status: cspm_queue::SweepStatus = serde_json::from_str(&text)
            .context("the server sent a status this client cannot read")?;
        if status.counts.is_idle() {
            progress.finish(&status);
            return Ok(text);
        }
        progress.update(&status);
        std::thread::sleep(interval);
    }
}

/// A blocking HTTP client of one server ([`crate::http`]: plain HTTP/1.1 on std's
/// sockets, no async runtime, no proxy and no TLS, as the service speaks).
struct Client {
    base: String,
    origin: crate::http::Origin,
    /// `Bearer TOKEN`; the struct has no `Debug`, so it is never printed.
    authorization: Option<String>,
}

/// How long a connect, a read or a write may wait.
const TIMEOUT: Duration = Duration::from_secs(60);

impl Client {
    fn new(base: &str, token: Option<Token>) -> anyhow::Result<Self> {
        let origin = crate::http::Origin::parse(base)
            .map_err(|what| UsageError(format!("--server {base}: {what}")))?;
        let authorization = match token {
            Some(token) => {
                let value = format!("Bearer {}", token.expose());
                // What a header may carry: visible ASCII, spaces and tabs.
                if !value
                    .bytes()
                    .all(|b| b == b'\t' || (b' '..=b'~').contains(&b))
                {
                    return Err(UsageError("the token is not a valid header value".into()).into());
                }
                Some(value)
            }
            None => None,
        };
        Ok(Client {
            base: base.trim_end_matches('/').to_string(),
            origin,
            authorization,
        })
    }

    fn get(&self, path: &str) -> anyhow::Result<String> {
        self.send("GET", path, None)
    }

    fn post(&self, path: &str, json_body: Vec<u8>) -> anyhow::Result<String> {
        self.send("POST", path, Some(&json_body))
    }

    /// The body of a success, else the error body as one line: a [`UsageError`] for
    /// a 4xx.
    fn send(&self, method: &str, path: &str, json_body: Option<&[u8]>) -> anyhow::Result<String> {
        let mut headers = Vec::new();
        if json_body.is_some() {
            headers.push(("content-type", "application/json"));
        }
        if let Some(value) = &self.authorization {
            headers.push(("authorization", value.as_str()));
        }
        let (status, body) = self
            .origin
            .request(method, path, &headers, json_body, TIMEOUT)
            .map_err(|e| unreachable(&self.base, e))?;
        let text = String::from_utf8(body).context("reading the response: not UTF-8")?;
        if (200..300).contains(&status) {
            return Ok(text);
        }
        let line = error_line(status, &text);
        if (400..500).contains(&status) {
            Err(UsageError(line).into())
        } else {
            Err(anyhow::anyhow!(line))
        }
    }
}

/// A request that got no answer from `base`; where nothing listens there, what to do:
/// start the service, or point the client at the one that runs.
fn unreachable(base: &str, e: std::io::Error) -> anyhow::Error {
    use std::io::ErrorKind as K;
    let hint = match e.kind() {
        K::ConnectionRefused
        | K::NotFound
        | K::TimedOut
        | K::AddrNotAvailable
        | K::HostUnreachable
        | K::NetworkUnreachable => {
            "; is the service running? Start it with `cspm serve` (in another shell), \
             or name the one that runs with --server URL or CSPM_URL=URL"
        }
        _ => "",
    };
    anyhow::anyhow!("cannot reach the server at {base}: {e}{hint}")
}

/// An error response as one line: `HTTP 422 invalid: grid.dx[2]: must be positive`.
fn error_line(status: u16, body: &str) -> String {
    let parsed: Option<Value> = serde_json::from_str(body).ok();
    match parsed.as_ref().map(|v| &v["error"]) {
        Some(e) if e["message"].is_string() => {
            let code = e["code"].as_str().unwrap_or("error");
            let message = e["message"].as_str().unwrap_or_default();
            match e["field"].as_str() {
                Some(field) => format!("HTTP {status} {code}: {field}: {message}"),
                None => format!("HTTP {status} {code}: {message}"),
            }
        }
        _ => {
            let body: String = body.split_whitespace().collect::<Vec<_>>().join(" ");
            format!("HTTP {status}: {body}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_bodies_become_one_line() {
        assert_eq!(
            error_line(
                422,
                r#"{"error": {"code": "invalid", "field": "grid.dx[2]", "message": "must be positive"}}"#
            ),
            "HTTP 422 invalid: grid.dx[2]: must be positive"
        );
        assert_eq!(
            error_line(
                404,
                r#"{"error": {"code": "not_found", "field": null, "message": "no such route"}}"#
            ),
            "HTTP 404 not_found: no such route"
        );
        assert_eq!(error_line(502, "bad\ngateway\n"), "HTTP 502: bad gateway");
    }
}
