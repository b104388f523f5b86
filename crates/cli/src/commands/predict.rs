//! `m2v predict --model DIR (--root ROOT --trials test|all|NAME,... | --bag FILE)
//! [--policy offline|online] [--look-ahead L] --out PRED`: one CSV per trial (or bag)
//! with labels, probabilities, decoded poses and embeddings (m2v_learn::predict).
//!
//! Bags: the stereo pairs of `/stereo/left/image_raw` and `/stereo/right/image_raw`
//! with equal header stamps, rgb8, bgr8 or mono8 of any size (resized to the model's
//! input with the frame caches' resize); the `frame` column is the stamp times
//! `--source-fps` (the bags of `m2v bag from-jigsaws` stamp source frame / 30 s).

use anyhow::{Context as _, bail};
use m2v_learn::embed::{CameraPolicy, TrialSelection, embed_trial, resolve_trials};
use m2v_learn::predict::{Policy, Predictor, write_csv};
use motion2vec_msgs::{RosMessage, sensor_msgs::Image, topics};
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

/// Arguments of `m2v predict`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model directory (embedding, segmenter and pose parts).
    #[arg(long)]
    model: PathBuf,
    /// Dataset root (containing Suturing/).
    #[arg(long, conflicts_with = "bag", required_unless_present = "bag")]
    root: Option<PathBuf>,
    /// test (the model's test trials) | all | names separated by commas (with --root).
    #[arg(long, default_value = "test")]
    trials: TrialSelection,
    /// A bag with the stereo topics instead of --root.
    #[arg(long)]
    bag: Option<PathBuf>,
    /// offline (the paper's: the window centred on each frame) | online.
    #[arg(long, default_value = "offline")]
    policy: String,
    /// Online look-ahead in frames, 0 (causal) ..= 63.
    #[arg(long, value_parser = clap::value_parser!(u64).range(0..=63))]
    look_ahead: Option<u64>,
    /// Output directory: PRED/<trial>.csv (never overwritten).
    #[arg(long)]
    out: PathBuf,
    /// fused | left | right.
    #[arg(long, default_value = "fused")]
    camera: CameraPolicy,
    /// Leave the pose columns empty (for a model without a pose part).
    #[arg(long)]
    no_pose: bool,
    /// The surgeon's per-surgeon pose network for a bag (default: the all-surgeon one).
    #[arg(long)]
    surgeon: Option<char>,
    /// Source frame rate of a bag's stamps.
    #[arg(long, default_value_t = 30.0, value_parser = super::frame_rate)]
    source_fps: f64,
    /// Frame cache directory (with --root).
    #[arg(long)]
    cache: Option<PathBuf>,
}

fn policy(args: &Args) -> anyhow::Result<Policy> {
    Ok(match (args.policy.as_str(), args.look_ahead) {
        ("offline", None) => Policy::Offline,
        ("offline", Some(_)) => bail!("--look-ahead applies to --policy online"),
        ("online", l) => Policy::Online(l.unwrap_or(0) as usize),
        (p, _) => bail!("--policy {p:?}: expected offline or online"),
    })
}

/// Runs `m2v predict`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let policy = policy(args)?;
    if !(args.source_fps.is_finite() && args.source_fps > 0.0) {
        bail!(
            "--source-fps {}: must be a finite number > 0",
            args.source_fps
        );
    }
    let p = Predictor::load(&args.model, !args.no_pose)
        .with_context(|| format!("loading {}", args.model.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    if let Some(bag) = &args.bag {
        return predict_bag(args, &p, bag, policy);
    }
    let Some(root) = &args.root else {
        bail!("--root or --bag is required")
    };
    let ds = m2v_data::layout::Dataset::open(root, "Suturing")?;
    let names = resolve_trials(&ds, &args.trials, &p.model.training.split)?;
    for n in &names {
        let csv = args.out.join(format!("{n}.csv"));
        if csv.exists() {
            bail!("{} already exists: refusing to overwrite it", csv.display());
        }
    }
    let cache_root = args
        .cache
        .clone()
        .unwrap_or_else(|| m2v_learn::data::default_cache_dir(root));
    let spec = m2v_learn::data::FrameSpec {
        fps: p.model.fps,
        size: (p.net.spec.input_width, p.net.spec.input_height),
        cache_root: &cache_root,
        classes: &p.classes,
    };
    let bar = indicatif::ProgressBar::new(names.len() as u64);
    let mut frames_total = 0;
    for n in &names {
        bar.set_message(n.clone());
        let set = m2v_learn::data::FrameSet::open(
            &ds,
            std::slice::from_ref(n),
            &BTreeSet::new(),
            &spec,
            &indicatif::ProgressBar::hidden(),
        )?;
        let (emb, src) = embed_trial(&p.net, &set, 0, args.camera)?;
        let labels = p.label(&emb, policy)?;
        let poses = p.poses(&emb, Some(ds.trial(n)?.user))?;
        let frames: Vec<usize> = src.iter().map(|&s| s as usize).collect();
        let fps = set.videos[0].cache.header.source_fps;
        write_csv(
            &args.out.join(format!("{n}.csv")),
            &p.classes,
            &frames,
            fps,
            &labels,
            poses.as_deref(),
            &emb,
        )?;
        frames_total += frames.len();
        bar.inc(1);
    }
    bar.finish_and_clear();
    println!(
        "predicted {} trials ({frames_total} frames, {} policy) into {}",
        names.len(),
        match policy {
            Policy::Offline => "offline".to_owned(),
            Policy::Online(l) => format!("online, look-ahead {l}"),
        },
        args.out.display()
    );
    Ok(())
}

/// An rgb8 frame and its (width, height).
type Frame = (Vec<u8>, (u32, u32));

fn predict_bag(
    args: &Args,
    p: &Predictor,
    path: &std::path::Path,
    policy: Policy,
) -> anyhow::Result<()> {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".into());
    let csv = args.out.join(format!("{stem}.csv"));
    if csv.exists() {
        bail!("{} already exists: refusing to overwrite it", csv.display());
    }
    let file = m2v_bag::BagFile::open(path)?;
    let bag = file.bag()?;
    let topics_here: Vec<String> = bag.topics().iter().map(|t| t.topic.clone()).collect();
    for t in [topics::LEFT_IMAGE, topics::RIGHT_IMAGE] {
        if !topics_here.iter().any(|x| x == t) {
            bail!(
                "{}: no {t} topic (it has: {}): predict needs both stereo topics",
                path.display(),
                topics_here.join(", ")
            );
        }
    }
    // stereo pairs by header stamp
    let mut sides: [BTreeMap<u64, Frame>; 2] = [BTreeMap::new(), BTreeMap::new()];
    let mut bad = 0usize;
    for m in bag.messages() {
        let m = m?;
        let cam = match m.channel.topic.as_str() {
            topics::LEFT_IMAGE => 0,
            topics::RIGHT_IMAGE => 1,
            _ => continue,
        };
        if m.channel.type_name != Image::TYPE_NAME {
            bail!(
                "{}: {} has type {}, expected {}",
                path.display(),
                m.channel.topic,
                m.channel.type_name,
                Image::TYPE_NAME
            );
        }
        let img: Image = m.decode()?;
        match img.to_rgb8() {
            Ok(rgb) => {
                sides[cam].insert(img.header.stamp.to_nanos(), (rgb, (img.width, img.height)));
            }
            Err(e) => {
                bad += 1;
                log::warn!(
                    "{}: {} at {} ns: {e} (skipped)",
                    path.display(),
                    m.channel.topic,
                    m.log_time_ns
                );
            }
        }
    }
    let stamps: Vec<u64> = sides[0]
        .keys()
        .filter(|s| sides[1].contains_key(s))
        .copied()
        .collect();
    let unpaired = sides[0].len() + sides[1].len() - 2 * stamps.len();
    if unpaired > 0 || bad > 0 {
        eprintln!(
            "{}: {unpaired} images without a partner of the same stamp, {bad} undecodable: skipped",
            path.display()
        );
    }
    let pairs: Vec<m2v_learn::predict::StereoFrame<'_>> = stamps
        .iter()
        .map(|s| {
            let (l, ls) = &sides[0][s];
            let (r, rs) = &sides[1][s];
            anyhow::ensure!(
                ls == rs,
                "{}: left {}x{} and right {}x{} images at {s} ns differ in size",
                path.display(),
                ls.0,
                ls.1,
                rs.0,
                rs.1
            );
            Ok(([l.as_slice(), r.as_slice()], *ls))
        })
        .collect::<anyhow::Result<_>>()?;
    let emb = p.embed_pairs(&pairs, args.camera)?;
    let labels = p.label(&emb, policy)?;
    let poses = p.poses(&emb, args.surgeon)?;
    let frames: Vec<usize> = stamps
        .iter()
        .map(|&s| (s as f64 * args.source_fps / 1e9).round() as usize)
        .collect();
    write_csv(
        &csv,
        &p.classes,
        &frames,
        args.source_fps,
        &labels,
        poses.as_deref(),
        &emb,
    )?;
    println!(
        "predicted {} ({} stereo pairs) into {}",
        path.display(),
        frames.len(),
        csv.display()
    );
    Ok(())
}
