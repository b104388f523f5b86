//! One module per subcommand, each with `run(args) -> Result`.

pub mod bag;
pub mod demo;
pub mod kin;
pub mod msgs;

use crate::cli::{Cli, Command};

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bag(args) => bag::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Kin(args) => kin::run(&args),
        Command::Msgs(args) => msgs::run(&args),
    }
}
