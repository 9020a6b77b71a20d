//! `cspm worker`: only workers, no HTTP. Any number of these processes, on any hosts,
//! share one PostgreSQL database with a `cspm serve --no-workers` API: each claims jobs
//! with `FOR UPDATE SKIP LOCKED`, holds them by heartbeat, and rescues the jobs of
//! workers whose leases expired (a host that died).

use std::sync::Arc;

use anyhow::Context;
use tokio_util::sync::CancellationToken;

use crate::serve::{open_queue, redact};
use crate::settings::Settings;
use cspm_study::SolverExecutor;

/// Runs `settings.worker_count()` workers until `shutdown` is cancelled; running jobs
/// then get the grace period and are handed back.
pub async fn run(settings: &Settings, shutdown: CancellationToken) -> anyhow::Result<()> {
    let queue = open_queue(settings).await?;
    let mut options = settings.worker_options();
    // Worker ids name the host as well as the process: many hosts share the queue.
    options.worker_id_prefix = format!("{}-{}", hostname(), std::process::id());
    let workers = options.workers;
    let executor = SolverExecutor {
        limits: settings.scene_limits(),
    };
    tracing::info!(
        database = %redact(&settings.database.target()),
        backend = queue.backend().as_str(),
        workers,
        id = %options.worker_id_prefix,
        "workers started"
    );
    let stats = cspm_queue::run_workers(queue.clone(), Arc::new(executor), options, shutdown)
        .await
        .context("the worker loop failed")?;
    tracing::info!(
        claimed = stats.claimed,
        handed_back = stats.handed_back,
        "workers stopped"
    );
    queue.close().await;
    Ok(())
}

/// This host's name (for worker ids), or `host` when it cannot be read.
fn hostname() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "host".into())
}
