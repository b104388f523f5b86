//! `m2v bag from-jigsaws --root DIR --trial Suturing_B001 [--fps 3] [--size 320x240]
//! [--compress jpeg[:QUALITY]|png] --out FILE.mcap` (or `--all --out DIR` for one bag per
//! trial).
//!
//! Topics: the stereo pair as sensor_msgs/Image on `/stereo/left/image_raw`
//! (capture1) and `/stereo/right/image_raw` (capture2), one stamp shared by the
//! pair; the ground-truth kinematics as `/PSM1/measured_cp`, `/PSM2/measured_cp`
//! (PoseStamped, in the endoscope frame `ECM_tip`), `/PSM1/jaw/measured_js`,
//! `/PSM2/jaw/measured_js`, the masters as `/MTML/measured_cp`, `/MTMR/measured_cp`,
//! `/MTML/gripper/measured_js`, `/MTMR/gripper/measured_js`; and the ground-truth
//! gesture on `/jigsaws/gesture` (motion2vec_msgs/Segment, confidence 1). Every
//! message of output frame k is stamped `source_frame(k) / 30 s` (see m2v_data::resample).

use anyhow::{Context as _, bail};
use m2v_bag::Compression;
use m2v_data::codec::Compress;
use m2v_data::layout::{Dataset, TrialFiles};
use m2v_data::to_bag::{BagOptions, convert};
use std::path::PathBuf;

/// Arguments of `m2v bag from-jigsaws`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset root (containing Suturing/).
    #[arg(long)]
    root: PathBuf,
    /// The trial, e.g. Suturing_B001.
    #[arg(long, required_unless_present = "all")]
    trial: Option<String>,
    /// Every trial: --out is then a directory of `<trial>.mcap`.
    #[arg(long, conflicts_with = "trial")]
    all: bool,
    /// Output rate (the paper: 3 fps; JIGSAWS is 30).
    #[arg(long, default_value_t = 3.0, value_parser = super::super::frame_rate)]
    fps: f64,
    /// Image size WxH (default: the video's).
    #[arg(long, value_parser = crate::commands::parse_size)]
    size: Option<(u32, u32)>,
    /// Task.
    #[arg(long, default_value = "Suturing")]
    task: String,
    /// Chunk compression: zstd, lz4 or none.
    #[arg(long, default_value = "zstd")]
    compression: Compression,
    /// Camera images as image_transport's `compressed` topics
    /// (`/stereo/{left,right}/image_raw/compressed`, sensor_msgs/CompressedImage): `jpeg`,
    /// `jpeg:QUALITY` (1-100, default 90) or `png`. Default: raw sensor_msgs/Image.
    #[arg(long, value_name = "jpeg[:QUALITY]|png")]
    compress: Option<Compress>,
    /// Output: a `.mcap` file, or else a rosbag2 directory (with --all: a directory of
    /// `<trial>.mcap`). Never overwritten.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `m2v bag from-jigsaws`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let ds = Dataset::open(&args.root, &args.task)?;
    let trials: Vec<&TrialFiles> = if args.all {
        ds.trials.iter().collect()
    } else {
        vec![ds.trial(args.trial.as_deref().unwrap_or_default())?]
    };
    if args.all {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("creating {}", args.out.display()))?;
    }
    let opts = BagOptions {
        fps: args.fps,
        size: args.size,
        compression: args.compression,
        images: args.compress,
    };
    let bar = indicatif::ProgressBar::new(trials.len() as u64);
    let mut failed: Vec<String> = Vec::new();
    for t in trials {
        bar.inc(1);
        if !args.all {
            let n = convert(&ds, t, opts, &args.out)
                .with_context(|| format!("converting {}", t.name))?;
            println!(
                "{}: {n} frames at {} fps -> {}",
                t.name,
                args.fps,
                args.out.display()
            );
            continue;
        }
        // --all is resumable: a trial's bag is written as NAME.partial.mcap and renamed when
        // complete, so NAME.mcap is always complete (kept) and a .partial is redone
        let out = args.out.join(format!("{}.mcap", t.name));
        if out.exists() {
            println!("{}: {} exists: kept", t.name, out.display());
            continue;
        }
        let partial = args.out.join(format!("{}.partial.mcap", t.name));
        if partial.exists() {
            std::fs::remove_file(&partial)
                .with_context(|| format!("removing the partial {}", partial.display()))?;
        }
        match convert(&ds, t, opts, &partial) {
            Ok(n) => {
                std::fs::rename(&partial, &out).with_context(|| {
                    format!("renaming {} to {}", partial.display(), out.display())
                })?;
                println!(
                    "{}: {n} frames at {} fps -> {}",
                    t.name,
                    args.fps,
                    out.display()
                );
            }
            Err(e) => {
                let _ = std::fs::remove_file(&partial);
                log::error!("{}: skipped: {e:#}", t.name);
                failed.push(format!("{}: {e:#}", t.name));
            }
        }
    }
    bar.finish_and_clear();
    if !failed.is_empty() {
        bail!(
            "{} trial(s) not converted (the others are complete; run again to retry):\n  {}",
            failed.len(),
            failed.join("\n  ")
        );
    }
    Ok(())
}
