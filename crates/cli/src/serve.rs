//! `cspm serve`: the HTTP API and the workers in one process, on one SQLite file.
//!
//! Both stop when the shutdown token is cancelled ([`cancel_on_signals`] does that on
//! SIGTERM or Ctrl-C): the server stops accepting and finishes the requests in
//! flight; the workers stop claiming, let running jobs go on for the grace period,
//! then stop them and hand them back to the queue, so the next start runs them.

use std::sync::Arc;

use anyhow::Context;
use cspm_api::{app, AppState, MeteredExecutor};
use cspm_queue::Queue;
use tokio::net::TcpListener;
use tokio_util::sync::CancellationToken;

use crate::executor::SolverExecutor;
use crate::settings::Settings;

/// Runs the API and the workers until `shutdown` is cancelled.
pub async fn serve(settings: &Settings, shutdown: CancellationToken) -> anyhow::Result<()> {
    let path = &settings.database.path;
    let queue = match Queue::open(path, settings.queue_options()).await {
        Ok(queue) => queue,
        Err(e) => {
            let why = why_not_writable(path).unwrap_or_default();
            return Err(anyhow::Error::new(e)
                .context(format!("opening the database {}{why}", path.display())));
        }
    };
    let state = AppState::new(queue.clone(), settings.api_config());
    let (bind, port) = (settings.server.bind.as_str(), settings.server.port);
    let listener = TcpListener::bind((bind, port))
        .await
        .with_context(|| format!("listening on {bind}:{port}"))?;
    let addr = listener.local_addr()?;

    let executor = MeteredExecutor::new(
        SolverExecutor {
            limits: settings.scene_limits(),
        },
        Arc::clone(&state.metrics),
    );
    let options = settings.worker_options();
    let workers = options.workers;
    let worker_loop = tokio::spawn(cspm_queue::run_workers(
        queue.clone(),
        Arc::new(executor),
        options,
        shutdown.clone(),
    ));
    // Tests and scripts read the address from this line (with --port 0 it is the
    // only place the port is named).
    tracing::info!(database = %path.display(), workers, "listening on http://{addr}");

    let served = axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown.clone().cancelled_owned())
        .await;
    // However the server ended, the workers stop too.
    shutdown.cancel();
    tracing::info!("server stopped; waiting for the workers");
    let stats = worker_loop
        .await
        .context("the worker loop panicked")?
        .context("the worker loop failed")?;
    tracing::info!(
        claimed = stats.claimed,
        handed_back = stats.handed_back,
        "workers stopped"
    );
    queue.close().await;
    served.context("the HTTP server failed")?;
    Ok(())
}

/// Why the database at `path` cannot be written, when a probe finds out: SQLite
/// needs the file and its folder writable (it keeps `-wal` and `-shm` files beside
/// it), and its own error ("unable to open database file") does not say which.
fn why_not_writable(path: &std::path::Path) -> Option<String> {
    let folder = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    if path.exists() {
        if let Err(e) = std::fs::OpenOptions::new().append(true).open(path) {
            return Some(format!(" (the file cannot be written: {e})"));
        }
    }
    let probe = folder.join(format!(".cspm-write-probe-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            None
        }
        Err(e) => Some(format!(
            " (its folder {} cannot be written: {e}; SQLite keeps -wal and -shm files \
             beside the database)",
            folder.display()
        )),
    }
}

/// Cancels `shutdown` on the first SIGTERM or Ctrl-C (SIGINT); a second one exits at
/// once with status 130.
pub fn cancel_on_signals(shutdown: CancellationToken) {
    tokio::spawn(async move {
        let mut signals = 0;
        loop {
            wait_for_signal().await;
            signals += 1;
            if signals > 1 {
                tracing::warn!("second signal: exiting without waiting for running jobs");
                std::process::exit(130);
            }
            tracing::info!("shutting down (signal again to exit at once)");
            shutdown.cancel();
        }
    });
}

#[cfg(unix)]
async fn wait_for_signal() {
    use tokio::signal::unix::{signal, SignalKind};
    match signal(SignalKind::terminate()) {
        Ok(mut term) => {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
        }
        Err(e) => {
            tracing::warn!(error = %e, "cannot listen for SIGTERM; Ctrl-C only");
            let _ = tokio::signal::ctrl_c().await;
        }
    }
}

#[cfg(not(unix))]
async fn wait_for_signal() {
    let _ = tokio::signal::ctrl_c().await;
}
