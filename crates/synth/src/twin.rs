//! A video twin of any kinematics (`m2v synth --motion-from ROOT --out OUT`): stereo
//! videos rendered for every trial of an existing JIGSAWS-layout root from that root's
//! own kinematics and transcriptions, so that a user with only JIGSAWS' kinematics, or
//! a dVRK recording converted to that layout, gets a video benchmark whose motion is
//! real. The root's kinematics, transcriptions, meta file and splits are copied
//! unchanged.
//!
//! **Workspace fit.** Recorded tool tips are in the recording's endoscope frame, at
//! its scale and offset. Each trial is placed into our scene by one similarity in the
//! endoscope frame, fitted on that trial's PSM tool tips (both arms pooled):
//! `p_scene = scale * (p - centroid) + SCENE_CENTRE_IN_CAMERA`, `scale =
//! SCENE_RMS_M / rms`, where `centroid` and `rms` (the root-mean-square distance to
//! it) are the trial's own. Rotations are kept as recorded; where the arm model cannot
//! reach a recorded orientation, the generator's own orientation for that tip position
//! is used. Gripper angles open the drawn jaws (negative angles, squeezing, draw closed).
//! A trial whose tools move less than 2 mm (RMS about their means) cannot be placed
//! and is skipped.
//!
//! **Scene state** follows the gestures as in the generator
//! ([`motion::gesture_events`]): who holds the needle, when it is dropped, how many
//! stitches it has passed (one per completed G3); a trial that does not open with G1
//! starts with the needle in the right gripper.

use crate::motion::{self, ArmSolver, Event, Needle, SceneFrame};
use crate::render::{self, Camera};
use crate::{Stage, io_err, write_new};
use m2v_data::DataError;
use m2v_data::classes::Gesture;
use m2v_data::formats::{self, Arm, ArmState, Interval, KINEMATICS_COLUMNS};
use m2v_data::layout::Dataset;
use m2v_data::layout::SOURCE_FPS;
use m2v_data::video::FrameWriter;
use m2v_kinematics::Isometry3;
use nalgebra::{Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::path::Path;

/// Centre of our scene's tool-tip workspace in the endoscope frame (m): the mean PSM
/// tool tip of the default synthetic set.
pub const SCENE_CENTRE_IN_CAMERA: [f64; 3] = [-0.0015, 0.0027, 0.1635];
/// Spread of our scene's tool-tip workspace: RMS distance of the default set's PSM
/// tool tips to their mean (m).
pub const SCENE_RMS_M: f64 = 0.0255;
/// Tools that move less than this (RMS about their means, m) cannot be placed in the scene.
pub const MIN_RMS_M: f64 = 0.002;

/// How one trial is placed in the scene.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct WorkspaceMap {
    /// The trial's mean tool tip (endoscope frame, m).
    pub source_centroid: [f64; 3],
    /// Its RMS spread (m).
    pub source_rms_m: f64,
    /// The scale applied.
    pub scale: f64,
}

impl WorkspaceMap {
    /// Fits the map on a trial's kinematics rows; `Err` says why it cannot be placed.
    pub fn fit(rows: &[[f64; KINEMATICS_COLUMNS]]) -> Result<Self, String> {
        let tips: Vec<Vector3<f64>> = rows
            .iter()
            .flat_map(|r| {
                [Arm::PsmL, Arm::PsmR].map(|a| Vector3::from(ArmState::from_row(r, a).position_m))
            })
            .collect();
        if tips.is_empty() {
            return Err("no kinematics rows".into());
        }
        let rms_about = |pts: &[&Vector3<f64>]| {
            let n = pts.len().max(1) as f64;
            let c = pts.iter().copied().sum::<Vector3<f64>>() / n;
            let ms = pts.iter().map(|p| (*p - c).norm_squared()).sum::<f64>() / n;
            (c, ms.sqrt())
        };
        let all: Vec<&Vector3<f64>> = tips.iter().collect();
        let (c, rms) = rms_about(&all);
        // how far each tool moves about its own mean
        let (_, left) = rms_about(&all.iter().copied().step_by(2).collect::<Vec<_>>());
        let (_, right) = rms_about(&all.iter().copied().skip(1).step_by(2).collect::<Vec<_>>());
        let moved = ((left * left + right * right) / 2.0).sqrt();
        if !(rms.is_finite() && moved.is_finite() && moved >= MIN_RMS_M) {
            return Err(format!(
                "a degenerate workspace: the tools move {:.2} mm (RMS about their means), less than {} mm",
                moved * 1000.0,
                MIN_RMS_M * 1000.0
            ));
        }
        Ok(Self {
            source_centroid: [c.x, c.y, c.z],
            source_rms_m: rms,
            scale: SCENE_RMS_M / rms,
        })
    }

    /// A recorded tool tip (endoscope frame) placed in the scene (endoscope frame).
    pub fn place(&self, p: &[f64; 3]) -> Vector3<f64> {
        (Vector3::from(*p) - Vector3::from(self.source_centroid)) * self.scale
            + Vector3::from(SCENE_CENTRE_IN_CAMERA)
    }
}

/// What the twin holds.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct TwinReport {
    /// Trials rendered, with their frame counts.
    pub trials: Vec<(String, usize)>,
    /// Their workspace maps.
    pub maps: Vec<(String, WorkspaceMap)>,
    /// Trials skipped, and why.
    pub skipped: Vec<(String, String)>,
}

/// A trial's kinematics and labels, checked: every transcription interval within the
/// kinematics. The error names the file and line.
fn load_trial(
    kin_path: &Path,
    tr_path: Option<&Path>,
) -> Result<(Vec<[f64; KINEMATICS_COLUMNS]>, Vec<Interval>), DataError> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(io_err(p));
    let rows = formats::parse_kinematics(&read(kin_path)?, &kin_path.display().to_string())?;
    let Some(tp) = tr_path else {
        return Ok((rows, Vec::new()));
    };
    let file = tp.display().to_string();
    let intervals = formats::parse_transcription(&read(tp)?, &file)?;
    if let Some((i, iv)) = intervals
        .iter()
        .enumerate()
        .find(|(_, iv)| iv.end > rows.len())
    {
        return Err(DataError::Line {
            file,
            line: i + 1,
            detail: format!(
                "{} frames {}..{} run past the kinematics' {} rows ({})",
                iv.gesture.code(),
                iv.start,
                iv.end,
                rows.len(),
                kin_path.display()
            ),
        });
    }
    Ok((rows, intervals))
}

/// The recorded rotation of a row (row-major 3x3) as a quaternion.
fn rotation(s: &ArmState) -> UnitQuaternion<f64> {
    let r = &s.rotation;
    let m = Matrix3::new(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix(&m))
}

/// The scene of every frame of a trial: arms on the placed kinematics, the needle as the
/// gestures move it.
pub fn scene_frames(
    stage: &Stage,
    rows: &[[f64; KINEMATICS_COLUMNS]],
    labels: &[Gesture],
    map: &WorkspaceMap,
) -> Vec<SceneFrame> {
    let mut solver = ArmSolver::new(&stage.dv);
    let needle_start = Isometry3::from_parts(
        Translation3::new(0.028, -0.02, 0.0015),
        UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
    );
    let mut needle = Needle {
        lying: needle_start,
        holder: None,
        passed: 0,
    };
    if labels
        .iter()
        .find(|g| **g != Gesture::Idle)
        .is_some_and(|g| *g != Gesture::G1)
    {
        needle.holder = Some(1);
    }
    // runs of labels: (gesture, first frame, length)
    let mut runs: Vec<(Gesture, usize, usize)> = Vec::new();
    for (i, &g) in labels.iter().enumerate() {
        match runs.last_mut() {
            Some((h, _, n)) if *h == g => *n += 1,
            _ => runs.push((g, i, 1)),
        }
    }
    let mut out: Vec<SceneFrame> = Vec::with_capacity(rows.len());
    let mut pushes = 0usize;
    for (g, first, len) in runs {
        let mut events = motion::gesture_events(g, pushes.min(4), needle.holder);
        if g == Gesture::G3 {
            pushes += 1;
        }
        for (f, row) in rows.iter().enumerate().skip(first).take(len) {
            let t = (f - first + 1) as f64 / len as f64;
            let last_tips = out.last().map(|s| s.tip_in_world);
            events.retain(|(at, e): &(f64, Event)| {
                let due = t >= *at;
                if due {
                    needle.apply(*e, last_tips.as_ref());
                }
                !due
            });
            out.push(frame(stage, &mut solver, row, map, g, &needle));
        }
    }
    out
}

fn frame(
    stage: &Stage,
    solver: &mut ArmSolver<'_>,
    row: &[f64; KINEMATICS_COLUMNS],
    map: &WorkspaceMap,
    gesture: Gesture,
    needle: &Needle,
) -> SceneFrame {
    let mut poses = Vec::with_capacity(2);
    let mut grip = [0.0; 2];
    for (a, arm) in [Arm::PsmL, Arm::PsmR].into_iter().enumerate() {
        let s = ArmState::from_row(row, arm);
        let in_cam =
            Isometry3::from_parts(Translation3::from(map.place(&s.position_m)), rotation(&s));
        let target = stage.world_from_cam * in_cam;
        let jaw = s.gripper_angle.max(0.0);
        let (pose, ok) = solver.solve(a, &target, jaw);
        let pose = if ok {
            pose
        } else {
            // an orientation the model cannot reach: the generator's for this position
            let p = target.translation.vector;
            let t = Isometry3::from_parts(Translation3::from(p), solver.orientation(a, &p, 0.0));
            solver.solve(a, &t, jaw).0
        };
        grip[a] = s.gripper_angle;
        poses.push(pose);
    }
    SceneFrame::of(&[poses[0], poses[1]], grip, needle, gesture)
}

/// The stereo cameras the twin renders from: the recorded endoscope frame itself (no
/// viewpoint jitter), so that a placed tool tip projects where the kinematics say.
pub fn cameras(stage: &Stage) -> [Camera; 2] {
    let demo = render::DemoStyle {
        view_jitter: ([0.0; 3], [0.0; 3]),
        ..render::DemoStyle::random(&mut ChaCha8Rng::seed_from_u64(0))
    };
    stage.cameras(&stage.world_from_cam, &demo)
}

/// The appearance of trial `i` of a twin made with `seed`, and the random stream its
/// frames are rendered with (noise, flicker).
pub fn appearance(seed: u64, i: usize) -> (render::DemoStyle, ChaCha8Rng) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ (0x7717_0000 + i as u64));
    let demo = render::DemoStyle {
        view_jitter: ([0.0; 3], [0.0; 3]),
        ..render::DemoStyle::random(&mut rng)
    };
    (demo, rng)
}

/// Copies a file to a path that must not exist yet.
fn copy_new(from: &Path, to: &Path) -> Result<(), DataError> {
    let mut src = std::fs::File::open(from).map_err(io_err(from))?;
    let mut dst = std::fs::File::create_new(to).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            DataError::Exists {
                path: to.display().to_string(),
            }
        } else {
            io_err(to)(e)
        }
    })?;
    std::io::copy(&mut src, &mut dst).map_err(io_err(to))?;
    Ok(())
}

/// `text` without the lines that name any of `trials` (all of it when none is named).
fn without(text: &str, trials: &[&str]) -> String {
    if trials.is_empty() {
        return text.to_owned();
    }
    text.split_inclusive('\n')
        .filter(|l| {
            !trials
                .iter()
                .any(|t| l.starts_with(&format!("{t}_")) || l.split_whitespace().next() == Some(t))
        })
        .collect()
}

fn copy_tree(from: &Path, to: &Path, skipped: &[&str]) -> Result<(), DataError> {
    std::fs::create_dir_all(to).map_err(io_err(to))?;
    for e in std::fs::read_dir(from).map_err(io_err(from))? {
        let e = e.map_err(io_err(from))?;
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if src.is_dir() {
            copy_tree(&src, &dst, skipped)?;
        } else if skipped.is_empty() {
            copy_new(&src, &dst)?;
        } else {
            let text = std::fs::read_to_string(&src).map_err(io_err(&src))?;
            write_new(&dst, &without(&text, skipped))?;
        }
    }
    Ok(())
}

/// The meta file and the splits of `source`, without the lines of skipped trials.
fn copy_setup(
    ds: &Dataset,
    source: &Path,
    out: &Path,
    task_dir: &Path,
    report: &TwinReport,
) -> Result<(), DataError> {
    let skipped: Vec<&str> = report.skipped.iter().map(|s| s.0.as_str()).collect();
    let meta = ds.task_dir().join("meta_file_Suturing.txt");
    if meta.is_file() {
        let text = std::fs::read_to_string(&meta).map_err(io_err(&meta))?;
        write_new(
            &task_dir.join("meta_file_Suturing.txt"),
            &without(&text, &skipped),
        )?;
    }
    let setup = source.join("Experimental_setup");
    if setup.is_dir() {
        copy_tree(&setup, &out.join("Experimental_setup"), &skipped)?;
    }
    Ok(())
}

/// Writes the twin of `source` under `out` (`out/Suturing/...`; never over an existing
/// one) with videos of `width` x `height` at 30 fps; `progress(done, total)` in frames.
/// A trial whose files are malformed, or that cannot be placed in the scene, is skipped
/// and reported (its files are not copied).
pub fn twin(
    source: &Path,
    out: &Path,
    width: u32,
    height: u32,
    seed: u64,
    mut progress: impl FnMut(u64, u64),
) -> Result<TwinReport, DataError> {
    let ds = Dataset::open(source, "Suturing")?;
    let task_dir = out.join("Suturing");
    for existing in [task_dir.clone(), out.join("Experimental_setup")] {
        if existing.exists() {
            return Err(DataError::Exists {
                path: existing.display().to_string(),
            });
        }
    }
    let stage = Stage::new(width, height, SOURCE_FPS)?;
    for d in ["video", "kinematics/AllGestures", "transcriptions"] {
        std::fs::create_dir_all(task_dir.join(d)).map_err(io_err(&task_dir))?;
    }
    let mut report = TwinReport::default();
    let mut loaded = Vec::new();
    for (index, t) in ds.trials.iter().enumerate() {
        match load_trial(&t.kinematics, t.transcription.as_deref()) {
            Ok((rows, intervals)) => match WorkspaceMap::fit(&rows) {
                Ok(map) => loaded.push((index, t, rows, intervals, map)),
                Err(why) => report.skipped.push((
                    t.name.clone(),
                    format!(
                        "{}: cannot be placed in the scene: {why}",
                        t.kinematics.display()
                    ),
                )),
            },
            Err(e) => report.skipped.push((t.name.clone(), e.to_string())),
        }
    }
    let total: u64 = loaded.iter().map(|l| l.2.len() as u64).sum();
    let mut done = 0u64;
    let cams = cameras(&stage);
    for (i, t, rows, intervals, map) in loaded {
        let labels = formats::frame_labels(&intervals, rows.len());
        let frames = scene_frames(&stage, &rows, &labels, &map);
        let (demo, mut rng) = appearance(seed, i);
        let bgs: Vec<_> = cams.iter().map(|c| render::background(c, &demo)).collect();
        let mut writers = Vec::new();
        for c in 1..=2 {
            writers.push(FrameWriter::create(
                &task_dir.join(format!("video/{}_capture{c}.avi", t.name)),
                width,
                height,
                SOURCE_FPS,
            )?);
        }
        let mut rgb = vec![0u8; width as usize * height as usize * 3];
        for fr in &frames {
            for (c, w) in writers.iter_mut().enumerate() {
                render::render(fr, &cams[c], &bgs[c], &demo, &mut rng, &mut rgb);
                w.write_frame(&rgb)?;
            }
            done += 1;
            if done.is_multiple_of(30) {
                progress(done, total);
            }
        }
        for w in writers {
            w.finish()?;
        }
        let kin_to = task_dir.join(format!("kinematics/AllGestures/{}.txt", t.name));
        copy_new(&t.kinematics, &kin_to)?;
        if let Some(tp) = &t.transcription {
            let to = task_dir.join(format!("transcriptions/{}.txt", t.name));
            copy_new(tp, &to)?;
        }
        report.trials.push((t.name.clone(), frames.len()));
        log::info!(
            "{}: tool tips centred at ({:.4}, {:.4}, {:.4}) m, spread {:.1} mm, scaled by {:.3}",
            t.name,
            map.source_centroid[0],
            map.source_centroid[1],
            map.source_centroid[2],
            map.source_rms_m * 1000.0,
            map.scale
        );
        report.maps.push((t.name.clone(), map));
    }
    progress(total, total);
    copy_setup(&ds, source, out, &task_dir, &report)?;
    Ok(report)
}
