//! `m2v data calibrate`: how hard a JIGSAWS-layout set is, measured two ways on the
//! paper's split at 3 fps: (a) frame accuracy of 1-nearest-neighbour on raw
//! downsampled pixels (capture1, 32x24 grey), (b) frame accuracy of a simple
//! sequence model on the ground-truth kinematics (k-NN over a +-1.3 s window of
//! standardised PSM positions, velocities and grippers, then a temporal majority
//! filter). A set where (a) is well below (b) shows gestures through motion, not
//! through appearance. Results go to stdout and, with --json, to a file.

use m2v_data::layout::Dataset;
use std::path::PathBuf;

/// Arguments of `m2v data calibrate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Dataset root (containing Suturing/).
    #[arg(long)]
    root: PathBuf,
    /// Rate of the evaluation.
    #[arg(long, default_value_t = 3.0, value_parser = crate::commands::frame_rate)]
    fps: f64,
    /// Write the figures as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Runs `m2v data calibrate`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let ds = Dataset::open(&args.root, "Suturing")?;
    let (train, test) = ds.paper_split();
    let bar = indicatif::ProgressBar::new((train.len() + test.len()) as u64);
    let c = m2v_data::calibrate::calibrate(&ds, args.fps, &mut || bar.inc(1))?;
    bar.finish_and_clear();
    println!(
        "calibration of {} at {} fps, paper split ({} train / {} test trials):",
        args.root.display(),
        args.fps,
        c.train_trials.len(),
        c.test_trials.len()
    );
    println!(
        "  (a) 1-NN on raw 32x24 grey pixels:            frame accuracy {:.3} ({} test frames)",
        c.pixel_1nn_accuracy, c.test_frames
    );
    println!(
        "  (b) windowed k-NN on kinematics + smoothing:  frame accuracy {:.3}",
        c.kinematics_sequence_accuracy
    );
    if let Some(p) = &args.json {
        crate::commands::write_new(p, &serde_json::to_string_pretty(&c)?)?;
    }
    Ok(())
}
