//! `cspm bench`: run time against error. Each configuration (the scene flags,
//! times the Cartesian product of `--grid` lists) runs `--repeat` times after a
//! warm-up (the process's, `--warm-up`, then one run of its own); the report
//! gives wall time (median, min, max), particle-steps per second and the errors,
//! and marks the Pareto front: the configurations that no other one beats on
//! both wall time and l_error.

use std::time::Instant;

use cspm_solver::run::{run, Control};
use cspm_solver::scene::{parse_value, resolve};
use serde_json::{json, Value};

use crate::{scene_args, UsageError};

/// `cspm bench`: the scene flags of `run`, a grid, and how many times to run.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scene: scene_args::SceneArgs,
    /// Number of timed runs of each configuration (after one untimed warm-up).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Before timing anything, run the first configuration untimed for this long,
    /// s (at least once when positive; 0: no warm-up beyond each configuration's
    /// one). A young process runs slower (BENCHMARKS.md: up to 1.7x in its first
    /// ~0.3 s on the shared host); a worker, and a peer timed after its imports
    /// and JIT, is not young.
    #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
    pub warm_up: f64,
    /// A scene key and the values to try, e.g. `--grid dx=0.02,0.04` (repeatable;
    /// the configurations are the Cartesian product).
    #[arg(long = "grid", value_name = "KEY=V1,V2,..")]
    pub grid: Vec<String>,
    /// Instead of a grid: search dx, CFL and h/dx for the least work that reaches
    /// this l_error (the stability limit per h/dx, the CFL of least error below
    /// it, dx from the observed order); prints the pick, its stability margin,
    /// the limits and every run.
    #[arg(long, conflicts_with = "grid", allow_negative_numbers = true)]
    pub target: Option<f64>,
    /// With --target: the h/dx values to try, comma separated [default: 1.0,1.2,1.45]
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "R1,R2,..",
        default_values_t = [1.0, 1.2, 1.45],
        hide_default_value = true
    )]
    pub h_ratios: Vec<f64>,
    /// With --target: the CFL range searched, `lo,hi` or `lo hi` [default: 0.5,3.0]
    #[arg(
        long,
        num_args = 1..=2,
        value_name = "LO,HI",
        default_values = ["0.5,3.0"],
        hide_default_value = true,
        allow_negative_numbers = true
    )]
    pub cfl_range: Vec<String>,
    /// With --target: the coarse spacing of the stability and CFL stages, m.
    #[arg(long, default_value_t = 0.08)]
    pub coarse_dx: f64,
    /// Split each step over the threads (RAYON_NUM_THREADS) from this many
    /// particles (2D: fluid particles; 1D: active rows of the lattice step)
    /// instead of the solver's default (to measure the default).
    #[arg(long)]
    pub parallel_from: Option<usize>,
    /// Take the 1D SIMD lanes one step per pass over them instead of two (to
    /// measure the two-step pass; the results are the same)
    #[arg(long)]
    pub one_step_passes: bool,
}

fn grid_points(grid: &[String]) -> Result<Vec<Vec<(String, Value)>>, UsageError> {
    let mut points: Vec<Vec<(String, Value)>> = vec![Vec::new()];
    for item in grid {
        let (key, values) = item
            .split_once('=')
            .ok_or_else(|| UsageError(format!("--grid {item}: expected KEY=V1,V2,..")))?;
        let values: Vec<Value> = values.split(',').map(|v| parse_value(v.trim())).collect();
        points = points
            .into_iter()
            .flat_map(|p| {
                values
                    .iter()
                    .map(move |v| [p.clone(), vec![(key.trim().to_string(), v.clone())]].concat())
            })
            .collect();
    }
    Ok(points)
}

pub fn cmd_bench(args: &BenchArgs) -> anyhow::Result<()> {
    if args.repeat == 0 {
        return Err(UsageError("--repeat: must be at least 1".into()).into());
    }
    if !(args.warm_up.is_finite() && args.warm_up >= 0.0) {
        return Err(UsageError(format!(
            "--warm-up {}: must be a finite number of seconds, at least 0",
            args.warm_up
        ))
        .into());
    }
    let base = args.scene.resolve()?.scene().to_value();
    if args.target.is_some() && base.pointer("/output/exact") == Some(&Value::Bool(false)) {
        return Err(UsageError(
            "--target: the search reaches an l_error, which is measured against the exact \
             solution, and the scene sets output.exact = false"
                .into(),
        )
        .into());
    }
    let limits = args.scene.limits()?;
    let points = grid_points(&args.grid)?;
    let first = resolve(base.clone(), &points[0], &limits)
        .map_err(|e| UsageError(format!("--grid: {e}")))?;
    warm_up(&first, args.warm_up);
    if let Some(target) = args.target {
        return cheapest_for(args, base, target);
    }
    let mut configs = Vec::new();
    for point in points {
        let scene = resolve(base.clone(), &point, &limits)
            .map_err(|e| UsageError(format!("--grid: {e}")))?;
        let origin = Instant::now();
        let clock = || origin.elapsed().as_secs_f64();
        let control = Control {
            parallel_from: args.parallel_from,
            one_step_passes: args.one_step_passes,
            clock: Some(&clock),
            ..Control::default()
        };
        let _warm = run(&scene, &control);
        let mut times = Vec::with_capacity(args.repeat);
        let mut solves = Vec::with_capacity(args.repeat);
        let mut last = None;
        for _ in 0..args.repeat {
            let start = Instant::now();
            let out = run(&scene, &control);
            times.push(start.elapsed().as_secs_f64());
            solves.push(out.solve_s.expect("a clock was given"));
            last = Some(out);
        }
        times.sort_by(f64::total_cmp);
        solves.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let out = last.expect("at least one run");
        let report = cspm_solver::report::RunReport::new(&scene, &out, median);
        let work = out.particles as f64 * out.steps_done as f64;
        let params: serde_json::Map<String, Value> = point.into_iter().collect();
        configs.push(json!({
            "params": params, "scene": report.scene, "method": report.method, "integrator": report.integrator,
            "kinematics": report.kinematics, "dx": report.dx, "dx_requested": report.dx_requested,
            "cfl": report.cfl, "cfl_requested": report.cfl_requested, "h": report.h,
            "particles": report.particles, "steps": report.steps, "status": report.status,
            "l_error": report.l_error, "m_error": report.m_error,
            "runs": times.len(), "median_s": median, "min_s": times[0], "max_s": times[times.len() - 1],
            "solve_median_s": solves[solves.len() / 2], "solve_min_s": solves[0],
            "particle_steps_per_s": work / median, "ns_per_particle_step": median / work * 1e9,
        }));
    }
    mark_pareto(&mut configs);
    outln!("{}", json!({ "configs": configs }));
    Ok(())
}

/// Runs `scene` untimed until `seconds` have passed (at least once when positive).
fn warm_up(scene: &cspm_solver::scene::ValidScene, seconds: f64) {
    if seconds <= 0.0 {
        return;
    }
    let start = Instant::now();
    loop {
        let _ = run(scene, &Control::default());
        if start.elapsed().as_secs_f64() >= seconds {
            return;
        }
    }
}

/// `cspm bench --target`: the search of `cspm_study::cheapest`, each run timed
/// once and the pick `--repeat` times.
/// `--cfl-range`'s two numbers, written `lo,hi` (one argument) or `lo hi` (two).
fn cfl_range(args: &[String]) -> Result<(f64, f64), UsageError> {
    let joined = args.join(",");
    let parts: Vec<&str> = joined
        .split(',')
        .map(str::trim)
        .filter(|p| !p.is_empty())
        .collect();
    let number = |text: &str| {
        text.parse::<f64>()
            .map_err(|_| UsageError(format!("--cfl-range {joined}: `{text}` is not a number")))
    };
    match parts[..] {
        [lo, hi] => Ok((number(lo)?, number(hi)?)),
        _ => Err(UsageError(format!(
            "--cfl-range {joined}: expected two numbers, lo,hi (or lo hi), e.g. 0.5,3.0"
        ))),
    }
}

fn cheapest_for(args: &BenchArgs, base: Value, target: f64) -> anyhow::Result<()> {
    let positive = |name: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(UsageError(format!(
                "{name}: must be a positive number, got {v}"
            )))
        }
    };
    positive("--target", target)?;
    positive("--coarse-dx", args.coarse_dx)?;
    let limits = args.scene.limits()?;
    for &h in &args.h_ratios {
        positive("--h-ratios", h)?;
    }
    let (lo, hi) = cfl_range(&args.cfl_range)?;
    let (lo, hi) = (positive("--cfl-range", lo)?, positive("--cfl-range", hi)?);
    if lo >= hi {
        return Err(UsageError(format!("--cfl-range: lo {lo} must be below hi {hi}")).into());
    }
    let search = cspm_study::cheapest::Search {
        target,
        h_ratios: args.h_ratios.clone(),
        cfl: (lo, hi),
        // The same tolerances as a target sweep's defaults (`cspm_study::target`).
        cfl_tol: cspm_study::target::DEFAULT_CFL_TOL,
        dx: args.coarse_dx,
        dx_min: args.coarse_dx * cspm_study::target::DX_MIN_FRACTION,
    };
    let scene_of = |h: f64, cfl: f64, dx: f64| {
        let set = [
            ("numerics.h_ratio".to_string(), json!(h)),
            ("numerics.cfl".to_string(), json!(cfl)),
            ("numerics.dx".to_string(), json!(dx)),
        ];
        resolve(base.clone(), &set, &limits)
    };
    let mut wall = Vec::new();
    let mut refused = None;
    let found = cspm_study::cheapest::cheapest(&search, &mut |h, cfl, dx| {
        let scene = match scene_of(h, cfl, dx) {
            Ok(s) => s,
            Err(e) => {
                // A configuration the limits refuse counts as unreachable.
                refused.get_or_insert_with(|| e.to_string());
                wall.push(f64::NAN);
                return cspm_study::cheapest::Evaluated {
                    l_error: None,
                    work: f64::INFINITY,
                    dx,
                    cfl,
                };
            }
        };
        let start = Instant::now();
        let out = run(&scene, &Control::default());
        wall.push(start.elapsed().as_secs_f64());
        let report = cspm_solver::report::RunReport::new(&scene, &out, 0.0);
        cspm_study::cheapest::Evaluated {
            l_error: report.l_error,
            work: out.particles as f64 * out.steps_done as f64,
            dx: report.dx,
            cfl: report.cfl,
        }
    });
    let mut trials: Vec<Value> = found
        .trials
        .iter()
        .zip(&wall)
        .map(|(t, w)| {
            let mut v = serde_json::to_value(t).expect("a trial serialises");
            v["median_s"] = json!(w);
            v
        })
        .collect();
    mark_pareto(&mut trials);
    let pick = match &found.pick {
        Some(p) => {
            let scene = scene_of(p.h_ratio, p.cfl_requested, p.dx_requested)
                .map_err(|e| UsageError(e.to_string()))?;
            let mut times: Vec<f64> = (0..args.repeat)
                .map(|_| {
                    let start = Instant::now();
                    let _ = run(&scene, &Control::default());
                    start.elapsed().as_secs_f64()
                })
                .collect();
            times.sort_by(f64::total_cmp);
            let mut v = serde_json::to_value(p).expect("a trial serialises");
            v["median_s"] = json!(times[times.len() / 2]);
            v["runs"] = json!(times.len());
            v["steps"] = json!(scene.steps());
            v
        }
        None => Value::Null,
    };
    outln!(
        "{}",
        json!({"target": target, "pick": pick, "margin": found.margin, "limits": found.limits,
               "runs": trials.len(), "refused": refused, "trials": trials})
    );
    Ok(())
}

/// Marks `pareto: true` on every configuration that no other is at least as fast
/// and as accurate as, and strictly better in one; diverged ones are never on it.
fn mark_pareto(configs: &mut [Value]) {
    let key = |c: &Value| {
        (
            c["median_s"].as_f64().unwrap_or(f64::INFINITY),
            c["l_error"].as_f64().unwrap_or(f64::INFINITY),
        )
    };
    let points: Vec<(f64, f64)> = configs.iter().map(key).collect();
    for (i, c) in configs.iter_mut().enumerate() {
        let (t, e) = points[i];
        let dominated = points
            .iter()
            .enumerate()
            .any(|(j, &(t2, e2))| j != i && t2 <= t && e2 <= e && (t2 < t || e2 < e));
        c["pareto"] = json!(e.is_finite() && !dominated);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pareto_front_keeps_only_undominated_points() {
        let mut c = vec![
            json!({"median_s": 1.0, "l_error": 0.1}),
            json!({"median_s": 2.0, "l_error": 0.01}),
            json!({"median_s": 3.0, "l_error": 0.05}),
            json!({"median_s": 0.5, "l_error": null}),
        ];
        mark_pareto(&mut c);
        let flags: Vec<bool> = c.iter().map(|c| c["pareto"].as_bool().unwrap()).collect();
        assert_eq!(flags, [true, true, false, false]);
    }

    #[test]
    fn grid_is_a_cartesian_product() {
        let g = grid_points(&["dx=0.02,0.04".into(), "method=cspm,sph".into()]).unwrap();
        assert_eq!(g.len(), 4);
        assert_eq!(
            g[1],
            vec![
                ("dx".to_string(), json!(0.02)),
                ("method".to_string(), json!("sph"))
            ]
        );
        assert!(grid_points(&["dx".into()]).is_err());
    }

    fn strings(items: &[&str]) -> Vec<String> {
        items.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_cfl_range_reads_with_a_comma_or_a_space() {
        assert_eq!(cfl_range(&strings(&["0.5,3.0"])).unwrap(), (0.5, 3.0));
        assert_eq!(cfl_range(&strings(&["0.5", "3"])).unwrap(), (0.5, 3.0));
        assert_eq!(cfl_range(&strings(&["0.5, 3"])).unwrap(), (0.5, 3.0));
        assert!(cfl_range(&strings(&["0.5"]))
            .unwrap_err()
            .0
            .contains("expected two numbers"));
        assert!(cfl_range(&strings(&["0.5,3,4"])).is_err());
        assert!(cfl_range(&strings(&["a,3"])).unwrap_err().0.contains("`a`"));
    }
}
