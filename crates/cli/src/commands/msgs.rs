//! `m2v msgs list` and `m2v msgs show TYPE` (like `ros2 interface list/show`).

use anyhow::{Context as _, bail};

/// Arguments of `m2v msgs`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Print every message type the suite uses.
    List,
    /// Print the full ros2msg schema text of a type (as embedded in bags).
    Show {
        /// e.g. sensor_msgs/msg/Image
        type_name: String,
    },
    /// Print every type with its schema text as JSON (for the interop tests).
    Json,
}

/// Runs `m2v msgs`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let types = motion2vec_msgs::known_types();
    match &args.cmd {
        Cmd::List => types.iter().for_each(|(name, _)| println!("{name}")),
        Cmd::Show { type_name } => {
            let Some((_, text)) = types.iter().find(|(n, _)| n == type_name) else {
                bail!(
                    "unknown message type {type_name:?}; known: {}",
                    types.iter().map(|t| t.0).collect::<Vec<_>>().join(", ")
                );
            };
            print!("{text}");
        }
        Cmd::Json => {
            let map: serde_json::Map<String, serde_json::Value> = types
                .into_iter()
                .map(|(n, t)| (n.to_owned(), t.into()))
                .collect();
            println!(
                "{}",
                serde_json::to_string_pretty(&map).context("serialising the types")?
            );
        }
    }
    Ok(())
}
