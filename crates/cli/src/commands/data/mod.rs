//! `m2v data info|cache|calibrate|stats`: the JIGSAWS layout (real or synthetic).

use anyhow::{Context as _, bail};

pub mod calibrate;
pub mod stats;

use m2v_data::classes::{ClassMap, Gesture};
use m2v_data::layout::Dataset;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Arguments of `m2v data`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, clap::Subcommand)]
enum Cmd {
    /// Per-trial frames, labels, durations and a class histogram.
    Info {
        /// Dataset root (containing Suturing/).
        #[arg(long)]
        root: PathBuf,
        /// Task directory name.
        #[arg(long, default_value = "Suturing")]
        task: String,
        /// JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Write memory-mapped frame caches (resampled, resized, with labels and pose targets).
    Cache {
        /// Dataset root.
        #[arg(long, required_unless_present = "verify")]
        root: Option<PathBuf>,
        /// Task.
        #[arg(long, default_value = "Suturing")]
        task: String,
        /// `train`, `test` (the paper's split) or `all`.
        #[arg(long, default_value = "all")]
        split: String,
        /// Frame rate of the cache (the paper: 3).
        #[arg(long, default_value_t = 3.0, value_parser = super::frame_rate)]
        fps: f64,
        /// Frame size WxH.
        #[arg(long, default_value = "160x120", value_parser = crate::commands::parse_size)]
        size: (u32, u32),
        /// Output directory (files `<trial>_capture{1,2}.m2vc`; existing files are kept).
        #[arg(long)]
        out: PathBuf,
        /// Check every cache in --out against its checksums instead (exit 1 on a damaged one).
        #[arg(long, conflicts_with = "root")]
        verify: bool,
    },
    /// Reader throughput (frames/s decoded and resampled) against ffmpeg alone on one video.
    Bench {
        /// A video file, e.g. Suturing/video/Suturing_B001_capture1.avi.
        #[arg(long)]
        video: PathBuf,
        /// Resampling rate.
        #[arg(long, default_value_t = 3.0, value_parser = super::frame_rate)]
        fps: f64,
        /// Output size WxH.
        #[arg(long, default_value = "160x120", value_parser = crate::commands::parse_size)]
        size: (u32, u32),
    },
    /// The image stages side by side: the old and the SIMD resize, JPEG/PNG encode and decode, at endoscope sizes.
    ImageBench {
        /// Source sizes.
        #[arg(long, value_delimiter = ',', default_value = "640x480,1280x720,1920x1080", value_parser = crate::commands::parse_size)]
        sizes: Vec<(u32, u32)>,
        /// Resized to (the shipped model's input).
        #[arg(long, default_value = "128x96", value_parser = crate::commands::parse_size)]
        to: (u32, u32),
        /// Repetitions per stage.
        #[arg(long, default_value_t = 20, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
        reps: usize,
    },
    /// The generator's calibration: 1-NN on raw pixels vs a simple sequence model on kinematics.
    Calibrate(calibrate::Args),
    /// Label and motion statistics beside real JIGSAWS Suturing's (gestures per trial,
    /// segment lengths, shares, transitions, tool-tip speed, gripper, classifiers).
    Stats(stats::Args),
}

/// Runs `m2v data`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    match &args.cmd {
        Cmd::Info { root, task, json } => info(root, task, *json),
        Cmd::Cache {
            root,
            task,
            split,
            fps,
            size,
            out,
            verify,
        } => match root {
            Some(root) if !*verify => cache(root, task, split, *fps, *size, out),
            _ => verify_caches(out),
        },
        Cmd::Calibrate(a) => calibrate::run(a),
        Cmd::Stats(a) => stats::run(a),
        Cmd::Bench { video, fps, size } => bench::run(video, *fps, *size),
        Cmd::ImageBench { sizes, to, reps } => bench::images(sizes, *to, *reps),
    }
}

fn info(root: &std::path::Path, task: &str, json: bool) -> anyhow::Result<()> {
    let ds = Dataset::open(root, task)?;
    let mut hist: BTreeMap<Gesture, usize> = BTreeMap::new();
    let mut rows = Vec::new();
    for t in &ds.trials {
        let d = ds.load(t)?;
        let mut th: BTreeMap<Gesture, usize> = BTreeMap::new();
        for l in &d.labels {
            *th.entry(*l).or_default() += 1;
            *hist.entry(*l).or_default() += 1;
        }
        let videos: Vec<String> = t
            .video
            .iter()
            .map(|v| match m2v_data::video::probe(v) {
                Ok(i) => format!("{}x{} {} frames", i.width, i.height, i.frames),
                Err(_) if !v.is_file() => "missing".into(),
                // an empty, text or random file: say so, with ffprobe's reason
                Err(e) => format!("undecodable ({e})"),
            })
            .collect();
        rows.push((
            t.name.clone(),
            d.kinematics.len(),
            d.intervals.len(),
            th,
            videos,
        ));
    }
    let (train, test) = ds.paper_split();
    let total: usize = hist.values().sum();
    if json {
        let v = serde_json::json!({
            "root": root.display().to_string(), "task": task,
            "trials": rows.iter().map(|(n, f, g, th, v)| serde_json::json!({
                "trial": n, "frames": f, "duration_s": *f as f64 / m2v_data::layout::SOURCE_FPS, "gestures": g,
                "labels": th.iter().map(|(k, c)| (k.code().to_owned(), *c)).collect::<BTreeMap<_, _>>(),
                "video": v,
            })).collect::<Vec<_>>(),
            "histogram": hist.iter().map(|(k, c)| (k.code().to_owned(), *c)).collect::<BTreeMap<_, _>>(),
            "missing_trials": ds.missing, "paper_split": {"train": train, "test": test},
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    println!(
        "{} trials in {} ({} frames, {:.1} min at 30 fps)",
        rows.len(),
        ds.task_dir().display(),
        total,
        total as f64 / 1800.0
    );
    println!(
        "{:<16} {:>7} {:>8} {:>9}  video (capture1 | capture2)",
        "trial", "frames", "dur (s)", "gestures"
    );
    for (n, f, g, _, v) in &rows {
        println!(
            "{n:<16} {f:>7} {:>8.1} {g:>9}  {}",
            *f as f64 / m2v_data::layout::SOURCE_FPS,
            v.join(" | ")
        );
    }
    if !ds.missing.is_empty() {
        println!(
            "missing (in the meta file, no kinematics): {}",
            ds.missing.join(", ")
        );
    }
    println!("class histogram (frames):");
    let classes = ClassMap::all();
    for g in &classes.gestures {
        if let Some(c) = hist.get(g) {
            println!(
                "  {:<5} {:<10} {:>8}  {:>5.1} %",
                g.code(),
                g.surgeme(),
                c,
                100.0 * *c as f64 / total.max(1) as f64
            );
        }
    }
    println!(
        "paper split: {} train trials ({} videos), {} test trials ({} videos)",
        train.len(),
        2 * train.len(),
        test.len(),
        2 * test.len()
    );
    Ok(())
}

fn cache(
    root: &std::path::Path,
    task: &str,
    split: &str,
    fps: f64,
    size: (u32, u32),
    out: &std::path::Path,
) -> anyhow::Result<()> {
    let ds = Dataset::open(root, task)?;
    let (train, test) = ds.paper_split();
    let names: Vec<String> = match split {
        "train" => train,
        "test" => test,
        "all" => ds.trials.iter().map(|t| t.name.clone()).collect(),
        other => bail!("--split {other}: expected train, test or all"),
    };
    let bar = indicatif::ProgressBar::new((names.len() * 2) as u64);
    let r = m2v_data::cache::build_dir(&ds, &names, fps, size, out, &mut || bar.inc(1))?;
    bar.finish_and_clear();
    println!(
        "wrote {} cache files ({} of them replacing damaged or stale ones), kept {} current ones, for {} trials in {}",
        r.written,
        r.rebuilt,
        r.kept,
        names.len(),
        out.display()
    );
    Ok(())
}

/// `m2v data cache --verify`: every `.m2vc` of `dir` against its checksums.
fn verify_caches(dir: &std::path::Path) -> anyhow::Result<()> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .with_context(|| dir.display().to_string())?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "m2vc"))
        .collect();
    files.sort();
    if files.is_empty() {
        bail!("{}: no .m2vc frame caches here", dir.display());
    }
    let bar = indicatif::ProgressBar::new(files.len() as u64);
    let mut damaged = Vec::new();
    for f in &files {
        if let Err(e) = m2v_data::cache::CacheFile::open(f).and_then(|c| c.verify()) {
            bar.suspend(|| eprintln!("damaged: {e}"));
            damaged.push(f.display().to_string());
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!(
        "{} of {} frame caches in {} intact",
        files.len() - damaged.len(),
        files.len(),
        dir.display()
    );
    if !damaged.is_empty() {
        bail!(
            "{} damaged: {} (`m2v data cache` with the same flags rebuilds them)",
            damaged.len(),
            damaged.join(", ")
        );
    }
    Ok(())
}

/// `m2v data bench`: reader throughput against ffmpeg alone on the same video;
/// `m2v data image-bench`: the image stages side by side.
pub mod bench {
    use std::path::Path;

    /// Prints one table row per size: old and new resize (and their ratio), JPEG
    /// encode and decode, PNG decode (`m2v_data::bench::image_stages`).
    pub fn images(sizes: &[(u32, u32)], to: (u32, u32), reps: usize) -> anyhow::Result<()> {
        let rows = m2v_data::bench::image_stages(sizes, to, reps)?;
        println!(
            "| source | area average (old) ms | fast_image_resize box ms | old / new | mean abs diff | JPEG q90 encode ms | JPEG decode (zune-jpeg) ms | JPEG kB | PNG decode ms | PNG kB |"
        );
        println!("|---|---|---|---|---|---|---|---|---|---|");
        for r in &rows {
            println!(
                "| {}x{} -> {}x{} | {:.2} | {:.2} | {:.1}x | {:.3} | {:.2} | {:.2} | {:.0} | {:.2} | {:.0} |",
                r.size.0,
                r.size.1,
                r.to.0,
                r.to.1,
                r.resize_reference_ms,
                r.resize_ms,
                r.resize_reference_ms / r.resize_ms,
                r.resize_mean_abs_diff,
                r.jpeg_encode_ms,
                r.jpeg_decode_ms,
                r.jpeg_bytes as f64 / 1e3,
                r.png_decode_ms,
                r.png_bytes as f64 / 1e3
            );
        }
        Ok(())
    }

    /// Prints frames/s of: ffmpeg alone decoding to null; our reader at the native size;
    /// our reader scaled and resampled to `fps` (`m2v_data::bench`).
    pub fn run(video: &Path, fps: f64, size: (u32, u32)) -> anyhow::Result<()> {
        let b = m2v_data::bench::reader_throughput(video, fps, size)?;
        let (info, n, kept, src) = (&b.info, b.frames, b.kept, b.info.frames);
        let (ffmpeg_s, native_s, resampled_s, every_s) =
            (b.ffmpeg_s, b.native_s, b.resampled_s, b.select_s);
        println!(
            "{}: {}x{} {} frames at {} fps",
            video.display(),
            info.width,
            info.height,
            info.frames,
            info.fps
        );
        println!("| reader | source frames/s | ratio to ffmpeg alone |");
        println!("|---|---|---|");
        println!(
            "| ffmpeg alone, decode to null | {:.0} | 1.00 |",
            n as f64 / ffmpeg_s
        );
        println!(
            "| m2v FrameReader, native rgb24 | {:.0} | {:.2} |",
            n as f64 / native_s,
            ffmpeg_s / native_s
        );
        println!(
            "| m2v ResampledReader, {}x{} and {fps} fps ({kept} frames kept) | {:.0} | {:.2} |",
            size.0,
            size.1,
            src as f64 / resampled_s,
            ffmpeg_s / resampled_s
        );
        println!(
            "| m2v ResampledReader, ffmpeg drops the others | {:.0} | {:.2} |",
            src as f64 / every_s,
            ffmpeg_s / every_s
        );
        Ok(())
    }
}
