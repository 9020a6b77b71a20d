//! `cspm`: the command line of cspm-sweep. `run` solves one scene and prints one
//! JSON object; the other subcommands drive sweeps and the service.

mod bench;
mod executor;
mod scene_args;
mod sweep;

use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use cspm_solver::report::RunReport;
use cspm_solver::run::{run, Control};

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
    /// Sweeps: run a sweep file in-process on the embedded database.
    #[command(subcommand)]
    Sweep(SweepCommand),
}

#[derive(Debug, Subcommand)]
enum SweepCommand {
    /// Run a sweep file (the HTTP sweep body, JSON) to completion on a SQLite file;
    /// running it again resumes it and recomputes nothing already done.
    Run {
        /// The sweep file.
        file: std::path::PathBuf,
        /// SQLite database file (created if missing).
        #[arg(long, default_value = "cspm.db")]
        database: std::path::PathBuf,
        /// Print one JSON object {sweep_id, results, convergence}.
        #[arg(long)]
        json: bool,
        /// Worker threads (default: one per core).
        #[arg(long)]
        workers: Option<usize>,
    },
}

/// A failure the user can fix: printed as one line, exit status 2.
#[derive(Debug)]
pub struct UsageError(pub String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    init_tracing();
    let result = match cli.command {
        Command::Run(args) => cmd_run(&args),
        Command::Bench(args) => bench::cmd_bench(&args),
        Command::Sweep(SweepCommand::Run {
            file,
            database,
            json,
            workers,
        }) => {
            let workers = workers
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            if workers == 0 {
                Err(UsageError("--workers: must be at least 1".into()).into())
            } else {
                runtime()
                    .and_then(|rt| rt.block_on(sweep::run_file(&file, &database, workers, json)))
            }
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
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

/// Logs go to stderr (stdout is for results), filtered by RUST_LOG (default info).
fn init_tracing() {
    let filter =
        tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into());
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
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
    let out = run(&scene, &Control::default());
    let wall = start.elapsed().as_secs_f64();
    let report = RunReport::new(&scene, &out, wall);
    println!("{}", serde_json::to_string(&report)?);
    Ok(())
}
