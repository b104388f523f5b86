//! `m2v bag from-jigsaws --root DIR --trial Suturing_B001 [--fps 3] [--size 320x240] --out FILE.mcap`
//! (or `--all --out DIR` for one bag per trial).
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
use m2v_bag::{BagWriter, Compression, Qos, WriteConfig};
use m2v_data::classes::ClassMap;
use m2v_data::formats::{Arm, ArmState};
use m2v_data::layout::{Dataset, TrialFiles};
use m2v_data::resample::aligned_len;
use m2v_data::video::{ResampledReader, probe};
use motion2vec_msgs::{
    builtin_interfaces::Time, geometry_msgs, motion2vec::Segment, sensor_msgs, std_msgs::Header,
    topics,
};
use std::path::{Path, PathBuf};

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
    /// Output: a `.mcap` file, or else a rosbag2 directory (with --all: a directory of
    /// `<trial>.mcap`). Never overwritten.
    #[arg(long)]
    out: PathBuf,
}

fn header(stamp_ns: u64, frame: &str) -> Header {
    Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: frame.to_owned(),
    }
}

fn pose(stamp_ns: u64, s: &ArmState) -> geometry_msgs::PoseStamped {
    let q = m2v_kinematics::quaternion_from_matrix(&s.rotation).coords;
    geometry_msgs::PoseStamped {
        header: header(stamp_ns, "ECM_tip"),
        pose: geometry_msgs::Pose {
            position: geometry_msgs::Point {
                x: s.position_m[0],
                y: s.position_m[1],
                z: s.position_m[2],
            },
            orientation: geometry_msgs::Quaternion {
                x: q[0],
                y: q[1],
                z: q[2],
                w: q[3],
            },
        },
    }
}

fn jaw(stamp_ns: u64, name: &str, angle: f64) -> sensor_msgs::JointState {
    sensor_msgs::JointState {
        header: header(stamp_ns, ""),
        name: vec![name.to_owned()],
        position: vec![angle],
        velocity: vec![],
        effort: vec![],
    }
}

/// Converts one trial; returns the number of frames written.
pub fn convert(
    ds: &Dataset,
    t: &TrialFiles,
    fps: f64,
    size: Option<(u32, u32)>,
    compression: Compression,
    out: &Path,
) -> anyhow::Result<usize> {
    if out.exists() {
        bail!(
            "{}: already exists (refusing to overwrite; nothing was decoded)",
            out.display()
        );
    }
    let data = ds.load(t)?;
    if data.kinematics.is_empty() {
        bail!(
            "{}: no kinematics rows: nothing to convert",
            t.kinematics.display()
        );
    }
    let info = [probe(&t.video[0])?, probe(&t.video[1])?];
    let n = aligned_len(
        &t.name,
        info[0].frames.min(info[1].frames),
        data.kinematics.len(),
    );
    // for an integer step (30 -> 3 fps) ffmpeg drops the frames that are not kept
    let mut readers = [
        ResampledReader::open(&t.video[0], size, n, info[0].fps, fps, true)?,
        ResampledReader::open(&t.video[1], size, n, info[0].fps, fps, true)?,
    ];
    let keep = readers[0].keep().to_vec();
    let (w, h) = readers[0].size();
    let cfg = WriteConfig {
        compression,
        ..Default::default()
    };
    let mut bag = if out.extension().is_some_and(|e| e == "mcap") {
        BagWriter::create_file(out, cfg)?
    } else {
        BagWriter::create_dir(out, cfg)?
    };
    let qos = Qos::default();
    let cams = [
        bag.add_topic::<sensor_msgs::Image>(topics::LEFT_IMAGE, &qos)?,
        bag.add_topic::<sensor_msgs::Image>(topics::RIGHT_IMAGE, &qos)?,
    ];
    let arms = [
        (
            Arm::PsmL,
            "/PSM1/measured_cp",
            "/PSM1/jaw/measured_js",
            "jaw",
        ),
        (
            Arm::PsmR,
            "/PSM2/measured_cp",
            "/PSM2/jaw/measured_js",
            "jaw",
        ),
        (
            Arm::MtmL,
            "/MTML/measured_cp",
            "/MTML/gripper/measured_js",
            "gripper",
        ),
        (
            Arm::MtmR,
            "/MTMR/measured_cp",
            "/MTMR/gripper/measured_js",
            "gripper",
        ),
    ];
    let mut arm_ch = Vec::new();
    for (_, cp, js, _) in &arms {
        arm_ch.push((
            bag.add_topic::<geometry_msgs::PoseStamped>(cp, &qos)?,
            bag.add_topic::<sensor_msgs::JointState>(js, &qos)?,
        ));
    }
    let gesture = bag.add_topic::<Segment>(topics::GESTURE, &qos)?;
    let classes = ClassMap::suturing();
    let mut bufs = [Vec::new(), Vec::new()];
    let mut written = 0usize;
    for (k, &s) in keep.iter().enumerate() {
        for (i, r) in readers.iter_mut().enumerate() {
            if r.next_frame(&mut bufs[i])? != Some(s) {
                bail!("{}: no frame {s} (expected {n})", t.video[i].display());
            }
        }
        let stamp = (s as f64 * 1e9 / info[0].fps).round() as u64;
        for (i, ch) in cams.iter().enumerate() {
            let frame = if i == 0 {
                "camera_left_optical"
            } else {
                "camera_right_optical"
            };
            let img =
                sensor_msgs::Image::packed(header(stamp, frame), w, h, "rgb8", bufs[i].clone())?;
            bag.write(*ch, stamp, &img)?;
        }
        let row = &data.kinematics[s];
        for ((arm, _, _, jname), (cp, js)) in arms.iter().zip(&arm_ch) {
            let st = ArmState::from_row(row, *arm);
            bag.write(*cp, stamp, &pose(stamp, &st))?;
            bag.write(*js, stamp, &jaw(stamp, jname, st.gripper_angle))?;
        }
        let g = data.labels[s];
        let seg = Segment {
            header: header(stamp, "camera_left_optical"),
            frame_index: k as u64,
            label_index: classes.index(g).map_or(-1, |i| i as i32),
            surgeme: g.surgeme().to_owned(),
            gesture: g.code().to_owned(),
            confidence: 1.0,
            probabilities: vec![],
            future_frames: 0,
        };
        bag.write(gesture, stamp, &seg)?;
        written += 1;
    }
    bag.finish()?;
    Ok(written)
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
    let bar = indicatif::ProgressBar::new(trials.len() as u64);
    let mut failed: Vec<String> = Vec::new();
    for t in trials {
        bar.inc(1);
        if !args.all {
            let n = convert(&ds, t, args.fps, args.size, args.compression, &args.out)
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
        match convert(&ds, t, args.fps, args.size, args.compression, &partial) {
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
