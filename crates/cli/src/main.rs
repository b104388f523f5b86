//! `m2v`: the Motion2Vec command line. Results go to stdout, logs to stderr.

mod cli;
mod commands;

/// Dies of SIGPIPE on a closed pipe (`m2v msgs json | true`), quietly, as Unix tools do:
/// Rust ignores SIGPIPE, and `println!` then panics with "Broken pipe".
#[allow(unsafe_code)]
fn default_sigpipe() {
    // SAFETY: setting a signal's disposition to SIG_DFL at the start of main, before
    // any thread is spawned, has no memory-safety preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> std::process::ExitCode {
    default_sigpipe();
    let args = cli::parse();
    env_logger::Builder::from_env(
        env_logger::Env::default()
            .default_filter_or("info,rustdds=off,ros2_client=error,ros2_client::node=off"),
    )
    .format_timestamp_millis()
    .init();
    match commands::dispatch(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
