//! `m2v kin fk` and `m2v kin ik`: query the da Vinci model with JSON on stdin.
//!
//! Input is one JSON object, or an array of them (a trajectory: IK then warm-starts
//! each solve from the previous solution). Output has the same shape on stdout.

use anyhow::{Context as _, bail};
use m2v_kinematics::{ARM_JOINTS, DaVinci, IkConfig, Isometry3, Psm};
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

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FkIn {
    joints: Vec<f64>,
    #[serde(default)]
    jaw: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct IkIn {
    position_m: [f64; 3],
    orientation_xyzw: [f64; 4],
    #[serde(default)]
    jaw: f64,
    seed: Option<[f64; 6]>,
}

#[derive(Debug, Serialize)]
struct PoseOut<'a> {
    arm: &'a str,
    frame: &'a str,
    joint_names: [&'static str; 6],
    joints: Vec<f64>,
    jaw: f64,
    position_m: [f64; 3],
    orientation_xyzw: [f64; 4],
}

#[derive(Debug, Serialize)]
struct IkOut<'a> {
    arm: &'a str,
    frame: &'a str,
    joint_names: [&'static str; 6],
    #[serde(flatten)]
    solution: m2v_kinematics::IkSolution,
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

fn xyzw(iso: &Isometry3<f64>) -> [f64; 4] {
    let q = iso.rotation.coords; // (i, j, k, w)
    [q[0], q[1], q[2], q[3]]
}

/// Runs `m2v kin`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let dv = match &args.urdf {
        Some(p) => DaVinci::from_urdf_file(p)?,
        None => DaVinci::default_model()?,
    };
    let psm: &Psm = dv.arm(&args.arm)?;
    // frame_from_base, and its inverse
    let frame_from_base = if args.frame == "base" {
        Isometry3::identity()
    } else {
        dv.base_from(&args.arm, &args.frame)
            .with_context(|| format!("--frame {}: not a fixed frame of the model", args.frame))?
            .inverse()
    };
    match args.cmd {
        Cmd::Fk => {
            let (inputs, many) = read_input::<FkIn>()?;
            let mut out = Vec::with_capacity(inputs.len());
            for (i, inp) in inputs.iter().enumerate() {
                let tip = psm
                    .chain
                    .tip_in_base(&inp.joints)
                    .with_context(|| format!("input {i}"))?;
                let (lo, hi) = psm.jaw_limits;
                if !(lo..=hi).contains(&inp.jaw) {
                    bail!("input {i}: jaw {} is outside [{lo}, {hi}]", inp.jaw);
                }
                let pose = frame_from_base * tip;
                out.push(PoseOut {
                    arm: &args.arm,
                    frame: &args.frame,
                    joint_names: ARM_JOINTS,
                    joints: inp.joints.clone(),
                    jaw: inp.jaw,
                    position_m: pose.translation.vector.into(),
                    orientation_xyzw: xyzw(&pose),
                });
            }
            print_out(&out, many)
        }
        Cmd::Ik => {
            let (inputs, many) = read_input::<IkIn>()?;
            let cfg = IkConfig::default();
            let mut out = Vec::with_capacity(inputs.len());
            let mut prev: Option<[f64; 6]> = None;
            for (i, inp) in inputs.iter().enumerate() {
                let target = Psm::target(inp.position_m, inp.orientation_xyzw, &cfg)
                    .with_context(|| format!("input {i}"))?;
                let tip_in_base = frame_from_base.inverse() * target;
                let seed = inp.seed.or(prev);
                let sol = psm
                    .ik(&tip_in_base, inp.jaw, seed.as_ref(), &cfg)
                    .with_context(|| format!("input {i}"))?;
                if !sol.reached {
                    log::warn!(
                        "input {i}: target not reached, clamped to the closest pose within limits \
                         ({:.2} mm, {:.2} deg off{})",
                        sol.position_error_m * 1e3,
                        sol.orientation_error_rad.to_degrees(),
                        if sol.jaw_clamped { ", jaw clamped" } else { "" }
                    );
                }
                prev = Some(sol.joints);
                out.push(IkOut {
                    arm: &args.arm,
                    frame: &args.frame,
                    joint_names: ARM_JOINTS,
                    solution: sol,
                });
            }
            print_out(&out, many)
        }
    }
}
