//! `cspm`: the command line of cspm-sweep. `run` solves one scene and prints one
//! JSON object; the other subcommands drive sweeps and the service.

/// `print!` to stdout that a closed pipe (`cspm sweep results 1 | head`) does not
/// panic on: the write's error returns from the enclosing function, and `main` ends
/// quietly on [`ClosedPipe`].
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::write_stdout(format_args!($($arg)*))?
    };
}

/// `println!` as [`out!`] does it.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::write_stdout(format_args!("{}\n", format_args!($($arg)*)))?
    };
}

mod bench;
mod client;
mod http;
mod progress;
mod scene_args;
mod serve;
mod settings;
mod sweep;
mod worker;

use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use cspm_solver::report::RunReport;
use cspm_solver::run::{run, Control};

// A worker and `bench` run job after job in one process; glibc's malloc gave
// each run's fields back to the kernel and faulted them in again (ARCHITECTURE.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Parameter sweeps of the corrective smoothed particle method for acoustics.
#[derive(Debug, Parser)]
#[command(name = "cspm", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve one scene and print its result as one JSON object on stdout.
    Run(scene_args::SceneArgs),
    /// Time one scene over repeated runs: median wall time against its error.
    Bench(bench::BenchArgs),
    /// The service: the HTTP API and the workers on the database (SQLite file or
    /// PostgreSQL URL), until SIGTERM or Ctrl-C.
    Serve(ServeArgs),
    /// Only workers, no HTTP: run the queued jobs of a shared database (PostgreSQL)
    /// until SIGTERM or Ctrl-C. Start any number, on any hosts.
    Worker(WorkerArgs),
    /// Sweeps: run a sweep file in-process on the embedded database, or drive the
    /// service (submit, status, results, rerun, cancel, ...).
    #[command(subcommand)]
    Sweep(SweepCommand),
}

/// The flags every command that opens the database shares; they override the
/// settings (config/default.toml, then --config, then CSPM_... variables).
#[derive(Debug, clap::Args)]
struct SettingsArgs {
    /// A TOML file layered over the embedded config/default.toml.
    #[arg(long, value_name = "FILE")]
    config: Option<std::path::PathBuf>,
    /// Database: postgres://user:password@host:port/db, sqlite://FILE, or a SQLite
    /// file path (created if missing). Default: database.url, else database.path
    /// (cspm.db).
    #[arg(long, value_name = "URL|PATH")]
    database: Option<String>,
    /// Jobs run at once (0: one per core).
    #[arg(long)]
    workers: Option<usize>,
}

impl SettingsArgs {
    /// The layered settings with these flags applied.
    fn load(&self) -> Result<settings::Settings, UsageError> {
        let mut settings = settings::Settings::load(self.config.as_deref(), std::env::vars())?;
        if let Some(database) = &self.database {
            settings.database.set(database);
        }
        if let Some(workers) = self.workers {
            settings.workers.count = workers;
        }
        let postgres_built = cspm_queue::Backend::Postgres.is_built();
        check_backend(&settings.database.target(), postgres_built)?;
        Ok(settings)
    }
}

/// Refuses, before anything is opened, a database this binary cannot open: a
/// PostgreSQL URL when it was built without the `postgres` feature (`postgres_built`),
/// saying how to build one that can.
fn check_backend(target: &str, postgres_built: bool) -> Result<(), UsageError> {
    if cspm_queue::Backend::of_url(target) == cspm_queue::Backend::Postgres && !postgres_built {
        return Err(UsageError(format!(
            "database {}: this cspm was built without PostgreSQL; build it with the \
             `postgres` feature: cargo run --profile quick --features postgres -- serve \
             (or cargo build --profile quick --features postgres, \
             cargo install --locked --path crates/cli --features postgres)",
            serve::redact(target)
        )));
    }
    Ok(())
}

/// `cspm serve`.
#[derive(Debug, clap::Args)]
struct ServeArgs {
    #[command(flatten)]
    settings: SettingsArgs,
    /// TCP port (0 picks a free one; the log names it).
    #[arg(long)]
    port: Option<u16>,
    /// Serve only the API: the jobs are run by `cspm worker` processes.
    #[arg(long)]
    no_workers: bool,
}

/// `cspm worker`: the database is the one the API and the other workers share
/// (PostgreSQL).
#[derive(Debug, clap::Args)]
struct WorkerArgs {
    #[command(flatten)]
    settings: SettingsArgs,
}

#[derive(Debug, Subcommand)]
enum SweepCommand {
    /// Run a sweep file (the HTTP sweep body, JSON) to completion on a SQLite file;
    /// running it again resumes it and recomputes nothing already done. Progress
    /// goes to stderr (a bar on a terminal); logs only warnings and errors unless
    /// RUST_LOG asks for more (RUST_LOG=info: a line per job).
    Run {
        /// The sweep file.
        file: std::path::PathBuf,
        #[command(flatten)]
        settings: SettingsArgs,
        /// Print one JSON object {sweep_id, points, jobs, results, convergence}
        /// (and stability, for a search; cheapest, for a target).
        #[arg(long)]
        json: bool,
    },
    #[command(flatten)]
    Client(client::ClientCommand),
}

/// Stdout was closed by its reader (`| head`): nothing more to say, exit 0 quietly.
#[derive(Debug)]
pub struct ClosedPipe;

impl std::fmt::Display for ClosedPipe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stdout was closed")
    }
}
impl std::error::Error for ClosedPipe {}

/// Writes (and flushes) `args` to stdout: a closed pipe is [`ClosedPipe`], any other
/// failure an error that says it was stdout.
pub fn write_stdout(args: std::fmt::Arguments<'_>) -> anyhow::Result<()> {
    use std::io::Write;
    let mut stdout = std::io::stdout().lock();
    match stdout.write_fmt(args).and_then(|()| stdout.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(ClosedPipe.into()),
        Err(e) => Err(anyhow::Error::new(e).context("writing to stdout")),
    }
}

/// A failure the user can fix: printed as one line, exit status 2.
#[derive(Debug)]
pub struct UsageError(pub String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The service logs what it does (a line per request); commands that print a
    // result log only warnings and errors unless RUST_LOG asks for more, so their
    // output is not buried in a line per job.
    let default_level = match &cli.command {
        Command::Serve(_) | Command::Worker(_) => tracing_subscriber::filter::LevelFilter::INFO,
        _ => tracing_subscriber::filter::LevelFilter::WARN,
    };
    init_tracing(default_level);
    let result = match cli.command {
        Command::Run(args) => cmd_run(&args),
        Command::Bench(args) => bench::cmd_bench(&args),
        Command::Serve(args) => cmd_serve(&args),
        Command::Worker(args) => cmd_worker(&args),
        Command::Sweep(SweepCommand::Run {
            file,
            settings,
            json,
        }) => cmd_sweep_run(&file, &settings, json),
        Command::Sweep(SweepCommand::Client(command)) => {
            settings::Settings::load(None, std::env::vars())
                .map_err(anyhow::Error::from)
                .and_then(|settings| {
                    // CSPM_URL names the service for every client command; the
                    // server's own CSPM_SERVER_* settings are only the fallback.
                    let url = std::env::var("CSPM_URL")
                        .ok()
                        .filter(|u| !u.is_empty())
                        .unwrap_or_else(|| settings.server_url());
                    client::run(&command, &url, settings.token())
                })
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<ClosedPipe>().is_some() => ExitCode::SUCCESS,
        Err(e) => {
            if let Some(UsageError(msg)) = e.downcast_ref::<UsageError>() {
                eprintln!("error: {msg}");
                ExitCode::from(2)
            } else {
                eprintln!("error: {e:#}");
                ExitCode::from(1)
            }
        }
    }
}

/// Logs go to stderr (stdout is for results), filtered by RUST_LOG (default
/// `default_level`): `target=level` directives (`warn,cspm::serve=info`). `Targets`
/// rather than `EnvFilter`: no span or field filters, and no regex engine to build.
fn init_tracing(default_level: tracing_subscriber::filter::LevelFilter) {
    use tracing_subscriber::filter::{LevelFilter, Targets};
    use tracing_subscriber::prelude::*;
    let filter = std::env::var("RUST_LOG")
        .ok()
        .and_then(|v| v.parse::<Targets>().ok())
        .unwrap_or_else(|| Targets::new().with_default(default_level));
    let _ = tracing_subscriber::fmt()
        // The builder's own filter stops at INFO; `filter` decides instead.
        .with_max_level(LevelFilter::TRACE)
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .finish()
        .with(filter)
        .try_init();
}

/// `cspm serve`: settings layered once (embedded defaults, --config, CSPM_...,
/// flags), then the API and the workers until a signal.
fn cmd_serve(args: &ServeArgs) -> anyhow::Result<()> {
    let mut settings = args.settings.load()?;
    if let Some(port) = args.port {
        settings.server.port = port;
    }
    settings.check_exposure()?;
    let rt = runtime()?;
    rt.block_on(async {
        let shutdown = tokio_util::sync::CancellationToken::new();
        serve::cancel_on_signals(shutdown.clone());
        serve::serve(&settings, !args.no_workers, shutdown).await
    })
}

fn cmd_worker(args: &WorkerArgs) -> anyhow::Result<()> {
    let settings = args.settings.load()?;
    let rt = runtime()?;
    rt.block_on(async {
        let shutdown = tokio_util::sync::CancellationToken::new();
        serve::cancel_on_signals(shutdown.clone());
        worker::run(&settings, shutdown).await
    })
}

fn cmd_sweep_run(file: &std::path::Path, args: &SettingsArgs, json: bool) -> anyhow::Result<()> {
    if args.workers == Some(0) {
        return Err(UsageError("--workers: must be at least 1".into()).into());
    }
    let settings = args.load()?;
    runtime()?.block_on(sweep::run_file(file, &settings, json))
}

fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?)
}

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for UsageError {}

fn cmd_run(args: &scene_args::SceneArgs) -> anyhow::Result<()> {
    let scene = args.resolve()?;
    let start = Instant::now();
    let clock = || start.elapsed().as_secs_f64();
    let control = Control {
        clock: Some(&clock),
        ..Control::default()
    };
    let out = run(&scene, &control);
    let wall = start.elapsed().as_secs_f64();
    let report = RunReport::new(&scene, &out, wall);
    outln!("{}", serde_json::to_string(&report)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_postgres_url_without_the_postgres_feature_says_how_to_build_it() {
        let url = "postgres://cspm:s3cret@127.0.0.1:5432/cspm";
        let UsageError(message) = check_backend(url, false).unwrap_err();
        assert!(message.contains("`postgres` feature"), "{message}");
        assert!(message.contains("--features postgres"), "{message}");
        assert!(!message.contains("s3cret"), "{message}");
        assert!(check_backend("postgresql://u@h/db", false).is_err());
        assert!(check_backend(url, true).is_ok());
        assert!(check_backend("cspm.db", false).is_ok());
        assert!(check_backend("sqlite://cspm.db", false).is_ok());
    }
}
