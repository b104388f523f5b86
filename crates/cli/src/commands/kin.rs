//! `m2v kin fk` and `m2v kin ik`: query the da Vinci model with JSON on stdin.
//!
//! Input is one JSON object, or an array of them (a trajectory: IK then warm-starts
//! each solve from the previous solution). Output has the same shape on stdout.

use anyhow::Context as _;
use m2v_kinematics::DaVinci;
use m2v_kinematics::query::{FkRequest, IkRequest, fk, ik};
use serde::{Deserialize, Serialize};
use std::io::Read as _;
use std::path::PathBuf;

/// Arguments of `m2v kin`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
    /// URDF to load instead of the built-in urdf/davinci.urdf.
    #[arg(long, global = true)]
    urdf: Option<PathBuf>,
    /// Arm: PSM1 (left) or PSM2 (right).
    #[arg(long, global = true, default_value = "PSM1")]
    arm: String,
    /// Frame of the poses: `base` (the arm's RCM) or any fixed frame of the URDF
    /// (`world`, `ECM_tip`, `camera_left_optical`, ...).
    #[arg(long, global = true, default_value = "base")]
    frame: String,
}

#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Forward kinematics. stdin: {"joints": [6 values], "jaw": rad} (a missing "jaw" is 0 rad: closed)
    Fk,
    /// Inverse kinematics. stdin: {"position_m": [x,y,z], "orientation_xyzw": [x,y,z,w], "jaw": rad, "seed": [6]} (a missing "jaw" is 0 rad: closed; "seed" is optional)
    Ik,
}

/// One value or an array of values.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum OneOrMany<T> {
    Many(Vec<T>),
    One(T),
}

fn read_input<T: serde::de::DeserializeOwned>() -> anyhow::Result<(Vec<T>, bool)> {
    let mut text = String::new();
    std::io::stdin()
        .read_to_string(&mut text)
        .context("reading stdin")?;
    // parse as the item type first so that errors name the field and column
    if let Ok(many) = serde_json::from_str::<Vec<T>>(&text) {
        return Ok((many, true));
    }
    match serde_json::from_str::<OneOrMany<T>>(&text) {
        Ok(OneOrMany::Many(v)) => Ok((v, true)),
        Ok(OneOrMany::One(v)) => Ok((vec![v], false)),
        Err(_) => {
            let one: T = serde_json::from_str(&text).context("stdin: not a valid input object")?;
            Ok((vec![one], false))
        }
    }
}

fn print_out<T: Serialize>(items: &[T], many: bool) -> anyhow::Result<()> {
    let text = if many {
        serde_json::to_string_pretty(items)?
    } else {
        serde_json::to_string_pretty(&items[0])?
    };
    println!("{text}");
    Ok(())
}

/// Runs `m2v kin`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let dv = match &args.urdf {
        Some(p) => DaVinci::from_urdf_file(p)?,
        None => DaVinci::default_model()?,
    };
    match args.cmd {
        Cmd::Fk => {
            let (inputs, many) = read_input::<FkRequest>()?;
            let out = fk(&dv, &args.arm, &args.frame, &inputs).with_context(|| frame_hint(args))?;
            print_out(&out, many)
        }
        Cmd::Ik => {
            let (inputs, many) = read_input::<IkRequest>()?;
            let out = ik(&dv, &args.arm, &args.frame, &inputs).with_context(|| frame_hint(args))?;
            print_out(&out, many)
        }
    }
}

fn frame_hint(args: &Args) -> String {
    format!("--arm {} --frame {}", args.arm, args.frame)
}
