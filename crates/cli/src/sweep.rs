//! `cspm sweep run FILE`: a sweep file run in-process on the embedded database,
//! resumable: running the same file again finishes what an interrupted run left
//! and recomputes nothing already done.

use std::path::Path;
use std::sync::Arc;

use anyhow::Context;
use cspm_queue::Queue;
use cspm_solver::metrics::Rate;
use cspm_study::convergence::{ConvergenceGroup, SpaceTimeGroup};
use cspm_study::sweep::SweepSpec;
use cspm_study::verify::Order;
use cspm_study::{
    cheapest_of, convergence_of, orders_of, plan_sweep, stability_of, SolverExecutor,
};
use serde_json::{json, Value};
use tokio_util::sync::CancellationToken;

use crate::settings::Settings;
use crate::UsageError;

/// Reads and validates a sweep file (the HTTP sweep body, as JSON).
pub fn read_spec(path: &Path) -> Result<(Value, SweepSpec), UsageError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| UsageError(format!("{}: {e}", path.display())))?;
    let value: Value = serde_json::from_str(&text)
        .map_err(|e| UsageError(format!("{}: not JSON: {e}", path.display())))?;
    let spec = SweepSpec::from_value(value.clone()).map_err(|e| UsageError(e.to_string()))?;
    Ok((value, spec))
}

/// Submits `raw` to `queue` unless the same spec is already there (then that sweep
/// is resumed). Returns the sweep id and whether it was resumed.
pub async fn submit(
    queue: &Queue,
    raw: &Value,
    settings: &Settings,
) -> anyhow::Result<(i64, bool)> {
    // The API's validation under the same settings, so a file that runs here is a
    // body the server accepts.
    let sweep = plan_sweep(
        raw.clone(),
        &settings.scene_limits(),
        settings.limits.max_sweep_points,
    )
    .map_err(|e| UsageError(e.to_string()))?;
    if let Some(id) = queue.find_sweep_by_spec(raw).await? {
        return Ok((id, true));
    }
    let created = queue.create_sweep(sweep).await?;
    Ok((created.id, false))
}

/// Runs the sweep file to completion on the settings' database and workers, and
/// prints its results.
pub async fn run_file(file: &Path, settings: &Settings, as_json: bool) -> anyhow::Result<()> {
    let (raw, spec) = read_spec(file)?;
    let database = settings.database.target();
    let queue = Queue::open_url(&database, settings.queue_options())
        .await
        .with_context(|| format!("opening {}", crate::serve::redact(&database)))?;
    let (id, resumed) = submit(&queue, &raw, settings).await?;
    if resumed {
        // Said even at the quiet default: the run continues an earlier one.
        eprintln!("sweep {id}: resuming the sweep this file started before");
    }
    tracing::info!(sweep = id, resumed, "running sweep");
    let opts = cspm_queue::WorkerOptions {
        // In-process: nothing else claims these jobs, so a short poll costs nothing.
        poll: std::time::Duration::from_millis(100),
        ..settings.worker_options()
    };
    let shutdown = CancellationToken::new();
    let ctrl_c = shutdown.clone();
    tokio::spawn(async move {
        if tokio::signal::ctrl_c().await.is_ok() {
            ctrl_c.cancel();
        }
    });
    let exec = Arc::new(SolverExecutor {
        limits: settings.scene_limits(),
    });
    // The bar reads the sweep's status as the API serves it, on its own task: a
    // poll a fifth of a second apart costs a read on the reader pool.
    let stop_watching = CancellationToken::new();
    let watcher = {
        let queue = queue.clone();
        let stop = stop_watching.clone();
        let label = format!("sweep {id}");
        tokio::spawn(async move {
            // Plain lines (stderr not a terminal) at every tenth of the way.
            let mut progress = crate::progress::Progress::new(label, 10);
            loop {
                if let Ok(Some(status)) = queue.sweep(id).await {
                    progress.update(&status);
                }
                tokio::select! {
                    _ = stop.cancelled() => return progress,
                    _ = tokio::time::sleep(std::time::Duration::from_millis(200)) => {}
                }
            }
        })
    };
    let ran = cspm_queue::run_sweep_to_completion(queue.clone(), exec, opts, id, shutdown).await;
    stop_watching.cancel();
    let mut progress = watcher.await.context("the progress display panicked")?;
    let status = ran?;
    progress.finish(&status);
    let rows = queue.results(id).await?;
    let groups = convergence_of(&rows);
    let orders = orders_of(&rows);
    let stability = match &spec.search {
        Some(_) => {
            let (stored, plan) = queue
                .sweep_plan(id)
                .await?
                .context("the sweep just run is gone")?;
            Some(stability_of(stored, plan, None, &rows).map_err(|e| UsageError(e.to_string()))?)
        }
        None => None,
    };
    let cheapest = match &spec.target {
        Some(_) => {
            let (stored, plan) = queue
                .sweep_plan(id)
                .await?
                .context("the sweep just run is gone")?;
            cheapest_of(stored, plan, &rows).map_err(|e| UsageError(e.to_string()))?
        }
        None => None,
    };
    if as_json {
        let mut out = json!({"sweep_id": id, "points": status.points, "jobs": status.total,
            "reused": status.reused,
            "results": rows, "convergence": groups,
            "orders": (orders.len() == 1).then(|| &orders[0]), "orders_by_group": orders});
        if let Some(map) = &stability {
            out["stability"] = serde_json::to_value(map)?;
        }
        if let Some(map) = &cheapest {
            out["cheapest"] = serde_json::to_value(map)?;
        }
        outln!("{out}");
    } else {
        outln!("{}", headline(id, &spec.name, &status));
        out!("{}", results_table(&rows));
        out!("{}", convergence_table(&groups));
        out!("{}", orders_table(&orders));
        if let Some(map) = &stability {
            out!("{}", stability_table(&map.groups));
        }
        if let Some(map) = &cheapest {
            out!("{}", cheapest_table(&map.groups));
        }
    }
    queue.close().await;
    Ok(())
}

/// A stability map's groups, a line each: the bracket of the limit and its runs.
/// `cspm sweep run` and `cspm sweep stability` print it.
pub fn stability_table(groups: &[cspm_study::stability::StabilityGroup]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for g in groups {
        let v = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.6}"));
        let _ = writeln!(
            out,
            "stability {}: largest stable {}, smallest unstable {} ({} runs{})",
            Value::Object(g.group.clone()),
            v(g.largest_stable),
            v(g.smallest_unstable),
            g.runs,
            if g.resolved { "" } else { ", unresolved" }
        );
    }
    out
}

/// A target map's groups, a line each: the pick, its cost and margin.
/// `cspm sweep run` and `cspm sweep cheapest` print it.
pub fn cheapest_table(groups: &[cspm_study::target_map::TargetGroup]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    for g in groups {
        let unresolved = if g.resolved { "" } else { ", unresolved" };
        let _ = match &g.pick {
            Some(p) => writeln!(
                out,
                "cheapest {}: h/dx {}, cfl {}, dx {} (l_error {:.3e}, {:.3e} particle-steps, \
                 margin {:.4}; {} runs{unresolved})",
                Value::Object(g.group.clone()),
                p.h_ratio,
                p.cfl_requested,
                p.dx_requested,
                p.l_error.unwrap_or(f64::NAN),
                p.work.unwrap_or(f64::NAN),
                g.margin.unwrap_or(f64::NAN),
                g.runs
            ),
            None => writeln!(
                out,
                "cheapest {}: none reached the target ({} runs{unresolved})",
                Value::Object(g.group.clone()),
                g.runs
            ),
        };
    }
    out
}

/// The sweeps of a list, a line each: id, name, points and jobs, progress, counts.
/// `cspm sweep list` prints it.
pub fn list_table(sweeps: &[cspm_queue::SweepSummary]) -> String {
    use std::fmt::Write;
    let width = sweeps
        .iter()
        .map(|s| s.name.chars().count())
        .max()
        .unwrap_or(0)
        .max(4);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>6} {:<width$} {:>7} {:>6} {:>6} {:>9}  status",
        "id", "name", "points", "jobs", "reused", "progress"
    );
    for s in sweeps {
        let c = &s.counts;
        let mut status = if s.finished {
            "finished".to_string()
        } else {
            format!("{} running, {} queued", c.running, c.queued)
        };
        status.push_str(&format!(
            "; succeeded {}, diverged {}, failed {}, cancelled {}",
            c.succeeded, c.diverged, c.failed, c.cancelled
        ));
        let _ = writeln!(
            out,
            "{:>6} {:<width$} {:>7} {:>6} {:>6} {:>8.1}%  {status}",
            s.id,
            s.name,
            s.points,
            s.total,
            s.reused,
            100.0 * s.progress
        );
    }
    out
}

/// The first line of `sweep run`'s table: points (the grid's) and jobs (a search's
/// follow-ups included) counted apart.
pub fn headline(id: i64, name: &str, status: &cspm_queue::SweepStatus) -> String {
    let follow_ups = status.total - status.points;
    let jobs = if follow_ups > 0 {
        format!(
            "{} jobs ({} follow-ups of the search)",
            status.total, follow_ups
        )
    } else {
        format!("{} jobs", status.total)
    };
    let reused = if status.reused > 0 {
        format!(
            ", {} reused (results copied from earlier runs of the same scenes, not run again)",
            status.reused
        )
    } else {
        String::new()
    };
    format!(
        "sweep {id} ({name}): {} points, {jobs}{reused}",
        status.points
    )
}

/// One line per job, the params column as wide as its widest value so the columns
/// after it stay aligned.
pub fn results_table(rows: &[cspm_queue::ResultRow]) -> String {
    use std::fmt::Write;
    let params: Vec<String> = rows.iter().map(|r| r.params.to_string()).collect();
    let width = params
        .iter()
        .map(|p| p.chars().count())
        .max()
        .unwrap_or(0)
        .max(6);
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>6} {:<width$} {:>10} {:>12} {:>12} {:>9}  reused",
        "job", "params", "status", "l_error", "m_error", "wall_s"
    );
    for (r, p) in rows.iter().zip(&params) {
        let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4e}"));
        // A reused row's wall time is the run it was copied from.
        let reused = match r.reused_from {
            Some(from) if r.reused => format!("from job {from}"),
            _ => "-".to_string(),
        };
        let _ = writeln!(
            out,
            "{:>6} {:<width$} {:>10} {:>12} {:>12} {:>9}  {reused}",
            r.job_id,
            p,
            r.status.as_str(),
            f(r.l_error),
            f(r.m_error),
            r.wall_s.map_or("-".into(), |w| format!("{w:.3}"))
        );
    }
    out
}

/// The convergence groups as text a person reads: per group its observed orders
/// with their 95 % intervals, eq. 42's rates, the asymptotic-range verdict and the
/// points left out. `cspm sweep run` and `cspm sweep convergence` print it.
pub fn convergence_table(groups: &[ConvergenceGroup]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let order = |o: &Option<Order>| match o {
        None => "-".to_string(),
        Some(o) => match (o.ci95, &o.reason) {
            (Some([lo, hi]), _) => {
                format!("{:.3} [{lo:.3}, {hi:.3}] over {} points", o.fit, o.points)
            }
            (None, reason) => format!(
                "{:.3} over {} points ({})",
                o.fit,
                o.points,
                reason.as_deref().unwrap_or("no interval")
            ),
        },
    };
    let rate = |r: Option<Rate>| {
        r.map_or("-".to_string(), |r| {
            format!("{:.3} (fit {:.3})", r.endpoints, r.fit)
        })
    };
    for g in groups {
        let _ = writeln!(out, "group {}:", Value::Object(g.group.clone()));
        let _ = writeln!(out, "  order_l {}", order(&g.order_l));
        let _ = writeln!(out, "  order_m {}", order(&g.order_m));
        let _ = writeln!(
            out,
            "  rate_l {}, rate_m {} (eq. 42, against particles)",
            rate(g.rate_l),
            rate(g.rate_m)
        );
        let verdict = match g.asymptotic.in_range {
            Some(true) => "in the asymptotic range",
            Some(false) => "NOT in the asymptotic range",
            None => "asymptotic range unknown",
        };
        let _ = writeln!(out, "  {verdict}: {}", g.asymptotic.reason);
        if let Some(s) = &g.self_convergence {
            let ci = s
                .ci95
                .map_or(String::new(), |[lo, hi]| format!(" [{lo:.3}, {hi:.3}]"));
            let _ = writeln!(
                out,
                "  self-convergence {:.3}{ci} over {} grids, {} common points ({})",
                s.order, s.points, s.probes, s.over
            );
        }
        for p in &g.gci {
            let c = &p.gci;
            let flags: Vec<String> = c
                .flags
                .iter()
                .map(|f| {
                    serde_json::to_value(f).map_or(String::new(), |v| {
                        v.as_str().unwrap_or_default().to_string()
                    })
                })
                .collect();
            let _ = writeln!(
                out,
                "  GCI probe {} (x {}, t {}): p {:.3}, finest {:.6e}, extrapolated {:.6e}{}, GCI_fine {:.3}%{}",
                p.probe,
                p.x,
                p.t,
                c.p,
                p.finest,
                c.extrapolated,
                p.p_exact.map_or(String::new(), |e| format!(", exact {e:.6e}")),
                100.0 * c.gci_fine,
                if flags.is_empty() { String::new() } else { format!(" [{}]", flags.join(", ")) }
            );
        }
        for e in &g.excluded {
            let _ = writeln!(
                out,
                "  left out: {} (dx {}): {}",
                Value::Object(e.params.clone()),
                e.dx,
                e.reason
            );
        }
    }
    out
}

/// Space and time orders apart, as text: per set of points that differ only in
/// dx and cfl, the fitted orders with their intervals.
pub fn orders_table(orders: &[SpaceTimeGroup]) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let order = |o: &Order| match o.ci95 {
        Some([lo, hi]) => format!("{:.3} [{lo:.3}, {hi:.3}]", o.fit),
        None => format!(
            "{:.3} ({})",
            o.fit,
            o.reason.as_deref().unwrap_or("no interval")
        ),
    };
    for g in orders {
        let o = &g.orders;
        let _ = writeln!(
            out,
            "orders {} ({} = A dx^p + B (cfl dx)^q over {} points): space {}, time {}; A {:.4e}, B {:.4e}",
            Value::Object(g.group.clone()),
            g.functional,
            o.space.points,
            order(&o.space),
            order(&o.time),
            o.space_coefficient,
            o.time_coefficient
        );
        let verdict = match o.asymptotic.in_range {
            Some(true) => "in the asymptotic range",
            Some(false) => "NOT in the asymptotic range",
            None => "asymptotic range unknown",
        };
        let _ = writeln!(out, "  {verdict}: {}", o.asymptotic.reason);
    }
    out
}
