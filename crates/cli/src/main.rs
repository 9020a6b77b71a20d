//! `cspm`: the command line of cspm-sweep. `run` solves one scene and prints one
//! JSON object; the other subcommands drive sweeps and the service.

mod scene_args;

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
}

/// A failure the user can fix: printed as one line, exit status 2.
#[derive(Debug)]
pub struct UsageError(pub String);

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => cmd_run(&args),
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
