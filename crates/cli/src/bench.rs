//! `cspm bench`: wall time against error for one scene over repeated runs.

use std::time::Instant;

use cspm_solver::report::RunReport;
use cspm_solver::run::{run, Control};

use crate::{scene_args, UsageError};

/// `cspm bench`: the scene flags of `run`, plus how many times to run it.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scene: scene_args::SceneArgs,
    /// Number of timed runs (after one untimed warm-up).
    #[arg(long, default_value_t = 11)]
    pub repeat: usize,
}

pub fn cmd_bench(args: &BenchArgs) -> anyhow::Result<()> {
    if args.repeat == 0 {
        return Err(UsageError("--repeat: must be at least 1".into()).into());
    }
    let scene = args.scene.resolve()?;
    let _warm = run(&scene, &Control::default());
    let mut times = Vec::with_capacity(args.repeat);
    let mut last = None;
    for _ in 0..args.repeat {
        let start = Instant::now();
        let out = run(&scene, &Control::default());
        times.push(start.elapsed().as_secs_f64());
        last = Some(out);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let out = last.expect("at least one run");
    let report = RunReport::new(&scene, &out, median);
    let work = (out.particles as f64) * (out.steps_done as f64);
    let summary = serde_json::json!({
        "scene": report.scene, "method": report.method, "integrator": report.integrator,
        "kinematics": report.kinematics, "dx": report.dx, "cfl": report.cfl,
        "particles": report.particles, "steps": report.steps, "status": report.status,
        "l_error": report.l_error, "m_error": report.m_error,
        "runs": times.len(), "median_s": median, "min_s": times[0], "max_s": times[times.len() - 1],
        "ns_per_particle_step": median / work * 1e9,
    });
    println!("{summary}");
    Ok(())
}
