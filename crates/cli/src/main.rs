//! `m2v`: the Motion2Vec command line. Results go to stdout, logs to stderr.

mod cli;
mod commands;

use cli::{Cli, Command};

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
    match dispatch(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Runs the chosen subcommand.
fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bag(args) => commands::bag::run(&args),
        Command::Data(args) => commands::data::run(&args),
        #[cfg(feature = "learn")]
        Command::Demo(args) => commands::demo::run(&args),
        Command::Synth(args) => commands::synth::run(&args),
        Command::Kin(args) => commands::kin::run(&args),
        Command::Msgs(args) => commands::msgs::run(&args),
        #[cfg(feature = "learn")]
        Command::Train(args) => commands::train::run(&args),
        #[cfg(feature = "learn")]
        Command::Model(args) => commands::model::run(&args),
        #[cfg(feature = "learn")]
        Command::Embed(args) => commands::embed::run(&args),
        #[cfg(feature = "learn")]
        Command::Learn(args) => commands::learn::run(&args),
        #[cfg(feature = "learn")]
        Command::Predict(args) => commands::predict::run(&args),
        Command::Eval(args) => commands::eval::run(&args),
        #[cfg(feature = "learn")]
        Command::Seqmodel(args) => commands::seqmodel::run(&args),
        #[cfg(feature = "learn")]
        Command::Experiment(args) => commands::experiment::run(&args),
        #[cfg(feature = "learn")]
        Command::Suite(args) => commands::suite::run(&args),
        #[cfg(feature = "learn")]
        Command::SuiteBench(args) => commands::suite_bench::run(&args),
    }
}
