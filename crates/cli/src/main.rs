//! `m2v`: the Motion2Vec command line. Results go to stdout, logs to stderr.

mod cli;
mod commands;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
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
