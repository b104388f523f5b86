//! The tokio runtime and the shutdown signal shared by the nodes and the DDS commands.

/// A tokio runtime for a node or a DDS command (two workers: our machines have two cores).
pub fn runtime() -> std::io::Result<tokio::runtime::Runtime> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
}

/// Resolves on SIGINT or SIGTERM.
pub async fn shutdown_signal() {
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(e) => {
                log::warn!("cannot watch SIGTERM: {e}");
                std::future::pending::<()>().await;
            }
        }
    };
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term => {}
    }
}

/// Logs to stderr with `RUST_LOG` (default `info`; RustDDS silenced, it warns on every
/// datagram over the MTU and errors on harmless multicast leaves at exit; ros2-client
/// below `error`).
pub fn init_logging() {
    let env = env_logger::Env::default().default_filter_or("info,rustdds=off,ros2_client=error");
    let _ = env_logger::Builder::from_env(env)
        .format_target(false)
        .try_init();
}
