//! Process shutdown on SIGINT or SIGTERM, shared by every long-running binary (`leeway fly`,
//! `leeway-sitl`): systemd and `kill` send SIGTERM, a terminal sends SIGINT.

/// Resolves on SIGINT (Ctrl-C) or SIGTERM (systemd, `kill`). The SIGTERM handler is installed
/// when this is called (not when first polled), so a signal right after cannot kill the
/// process. Call it inside the tokio runtime.
pub fn shutdown_signal() -> impl std::future::Future<Output = ()> + Send {
    #[cfg(unix)]
    let term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    async move {
        #[cfg(unix)]
        if let Some(mut term) = term {
            tokio::select! {
                _ = tokio::signal::ctrl_c() => {}
                _ = term.recv() => {}
            }
            return;
        }
        let _ = tokio::signal::ctrl_c().await;
    }
}
