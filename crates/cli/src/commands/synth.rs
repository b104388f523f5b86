//! `m2v synth --out DIR`: a synthetic JIGSAWS Suturing set (see m2v_synth).

use anyhow::Context as _;
use indicatif::{ProgressBar, ProgressStyle};
use m2v_synth::{self as synth, SynthConfig};
use std::path::PathBuf;

/// Arguments of `m2v synth`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output root: `OUT/Suturing/...` and `OUT/Experimental_setup/...` are written (never overwritten).
    #[arg(long)]
    out: PathBuf,
    /// Surgeons (letters B, C, ...).
    #[arg(long, default_value_t = 8, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    surgeons: usize,
    /// Trials per surgeon.
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    trials: usize,
    /// Stitches per trial (JIGSAWS' task: 4; ~21 s each).
    #[arg(long, default_value_t = 4, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    stitches: usize,
    /// Video size WxH (JIGSAWS: 640x480).
    #[arg(long, default_value = "320x240", value_parser = crate::commands::parse_size)]
    size: (u32, u32),
    /// Seed: the same seed writes the same set.
    #[arg(long, default_value_t = 2020)]
    seed: u64,
    /// Leave out one trial, as JIGSAWS lacks one (e.g. Suturing_I003).
    #[arg(long)]
    drop_trial: Option<String>,
    /// Write kinematics, transcriptions and splits only (no video): for `m2v data stats`.
    #[arg(long)]
    no_video: bool,
    /// Render the video twin of this JIGSAWS-layout root instead: stereo videos of every
    /// trial from the root's own kinematics and transcriptions (each trial's workspace
    /// fitted into our scene), its kinematics, transcriptions, meta file and splits
    /// copied unchanged. Uses --size and --seed only.
    #[arg(long, value_name = "ROOT", conflicts_with_all = ["surgeons", "trials", "stitches", "drop_trial", "no_video"])]
    motion_from: Option<PathBuf>,
}

/// Runs `m2v synth`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    if let Some(root) = &args.motion_from {
        return twin(args, root);
    }
    let cfg = SynthConfig {
        surgeons: args.surgeons,
        trials: args.trials,
        stitches: args.stitches,
        width: args.size.0,
        height: args.size.1,
        fps: m2v_data::layout::SOURCE_FPS,
        seed: args.seed,
        drop_trial: args.drop_trial.clone(),
        video: !args.no_video,
    };
    let bar = frames_bar("synth")?;
    let t0 = std::time::Instant::now();
    let report = synth::generate(&cfg, &args.out, |done, total| {
        bar.set_length(total);
        bar.set_position(done);
    })
    .with_context(|| format!("writing the synthetic set to {}", args.out.display()))?;
    bar.finish_and_clear();
    let frames: usize = report.frames.iter().sum();
    println!(
        "wrote {} trials ({} stereo frames, {:.1} min of video at 30 fps) to {} in {:.1} s",
        report.trials.len(),
        frames,
        frames as f64 / m2v_data::layout::SOURCE_FPS / 60.0,
        args.out.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn twin(args: &Args, root: &std::path::Path) -> anyhow::Result<()> {
    let bar = frames_bar("twin")?;
    let t0 = std::time::Instant::now();
    let report = synth::twin::twin(
        root,
        &args.out,
        args.size.0,
        args.size.1,
        args.seed,
        |done, total| {
            bar.set_length(total);
            bar.set_position(done);
        },
    )
    .with_context(|| {
        format!(
            "writing the video twin of {} to {}",
            root.display(),
            args.out.display()
        )
    })?;
    bar.finish_and_clear();
    let frames: usize = report.trials.iter().map(|t| t.1).sum();
    println!(
        "wrote the video twin of {} trials of {} ({} stereo frames) to {} in {:.1} s",
        report.trials.len(),
        root.display(),
        frames,
        args.out.display(),
        t0.elapsed().as_secs_f64()
    );
    for (name, why) in &report.skipped {
        eprintln!("skipped {name}: {why}");
    }
    if !report.skipped.is_empty() {
        anyhow::bail!(
            "{} of {} trials skipped (named above); the others are written",
            report.skipped.len(),
            report.skipped.len() + report.trials.len()
        );
    }
    Ok(())
}

fn frames_bar(what: &str) -> anyhow::Result<ProgressBar> {
    let bar = ProgressBar::new(1);
    bar.set_style(ProgressStyle::with_template(&format!(
        "{{spinner}} {what} [{{elapsed_precise}}] {{bar:40}} {{pos}}/{{len}} frames ({{eta}})"
    ))?);
    Ok(bar)
}
