//! `cspm serve`: the HTTP API and (unless `--no-workers`) the workers in one process,
//! on the database the settings name (a SQLite file or PostgreSQL).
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

use crate::settings::Settings;
use cspm_study::SolverExecutor;

/// Runs the API, and the workers when `with_workers`, until `shutdown` is cancelled.
pub async fn serve(
    settings: &Settings,
    with_workers: bool,
    shutdown: CancellationToken,
) -> anyhow::Result<()> {
    let queue = open_queue(settings).await?;
    let state = AppState::new(queue.clone(), settings.api_config());
    let (bind, port) = (settings.server.bind.as_str(), settings.server.port);
    let listener = TcpListener::bind((bind, port))
        .await
        .map_err(|e| bind_error(bind, port, &e))?;
    let addr = listener.local_addr()?;

    let executor = MeteredExecutor::new(
        SolverExecutor {
            limits: settings.scene_limits(),
        },
        Arc::clone(&state.metrics),
    );
    let options = settings.worker_options();
    // Without workers nothing here rescues expired leases either: the `cspm worker`
    // processes do that for one another.
    let workers = if with_workers { options.workers } else { 0 };
    let worker_loop = with_workers.then(|| {
        tokio::spawn(cspm_queue::run_workers(
            queue.clone(),
            Arc::new(executor),
            options,
            shutdown.clone(),
        ))
    });
    // Tests and scripts read the address from this line (with --port 0 it is the
    // only place the port is named).
    let backend = queue.backend().as_str();
    tracing::info!(backend, workers, "listening on http://{addr}");

    let served = axum::serve(listener, app(state))
        .with_graceful_shutdown(shutdown.clone().cancelled_owned())
        .await;
    // However the server ended, the workers stop too.
    shutdown.cancel();
    if let Some(worker_loop) = worker_loop {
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
    }
    queue.close().await;
    served.context("the HTTP server failed")?;
    Ok(())
}

/// Why `cspm serve` cannot listen on `bind:port`, and what to do about it: a port in
/// use (or not ours to take) names `--port` and `CSPM_SERVER_PORT`.
fn bind_error(bind: &str, port: u16, e: &std::io::Error) -> anyhow::Error {
    let what = match e.kind() {
        std::io::ErrorKind::AddrInUse => format!(
            "port {port} is already in use (another `cspm serve`?); stop that process or \
             pick another port with --port N or CSPM_SERVER_PORT=N (--port 0 picks a free one)"
        ),
        std::io::ErrorKind::PermissionDenied => format!(
            "not allowed to listen on port {port}; pick another with --port N or \
             CSPM_SERVER_PORT=N (ports below 1024 need privileges)"
        ),
        std::io::ErrorKind::AddrNotAvailable => format!(
            "{bind} is not an address of this machine; set server.bind in the config or \
             CSPM_SERVER_BIND (127.0.0.1 by default)"
        ),
        _ => String::from("set another --port N or CSPM_SERVER_PORT=N, or CSPM_SERVER_BIND"),
    };
    crate::UsageError(format!("cannot listen on {bind}:{port}: {e}: {what}")).into()
}

/// Opens the queue on the database of the settings (a URL or a SQLite file path).
/// A SQLite file that cannot be opened gets the reason a write probe finds.
pub async fn open_queue(settings: &Settings) -> anyhow::Result<Queue> {
    let target = settings.database.target();
    match Queue::open_url(&target, settings.queue_options()).await {
        Ok(queue) => Ok(queue),
        Err(e) => {
            let sqlite_file = (!target.contains("://") || target.starts_with("sqlite://"))
                .then(|| std::path::PathBuf::from(target.trim_start_matches("sqlite://")));
            let why = sqlite_file
                .and_then(|path| why_not_writable(&path))
                .unwrap_or_default();
            Err(anyhow::Error::new(e)
                .context(format!("opening the database {}{why}", redact(&target))))
        }
    }
}

/// A database URL without its password, for messages and logs.
pub fn redact(target: &str) -> String {
    match (target.find("://"), target.rfind('@')) {
        (Some(scheme), Some(at)) if at > scheme => {
            let userinfo = &target[scheme + 3..at];
            let user = userinfo.split(':').next().unwrap_or("");
            format!("{}{user}:***{}", &target[..scheme + 3], &target[at..])
        }
        _ => target.to_string(),
    }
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

#[cfg(test)]
mod tests {
    use super::redact;

    #[test]
    fn database_urls_are_logged_without_their_password() {
        assert_eq!(
            redact("postgres://cspm:s3cret@127.0.0.1:5432/cspm"),
            "postgres://cspm:***@127.0.0.1:5432/cspm"
        );
        assert_eq!(redact("cspm.db"), "cspm.db");
        assert_eq!(redact("sqlite://data/cspm.db"), "sqlite://data/cspm.db");
    }
}
