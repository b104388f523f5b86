//! `m2v synth`: a synthetic JIGSAWS Suturing set in the exact JIGSAWS layout.
//!
//! Both PSMs are driven on our da Vinci model (`m2v-kinematics`) through the
//! suturing grammar ([`grammar`], its optional gestures planned for the whole set)
//! with per-surgeon style ([`grammar::SurgeonStyle`]): skill changes speed, tremor,
//! hesitation and path length. The kinematics files are written from the same motion
//! ([`motion`]): PSM-L/PSM-R tool tips in the endoscope frame (`ECM_tip`), the MTM
//! columns as the master motion that produced it (3:1 motion scaling). The stereo
//! video is rendered by [`render`] with per-demonstration nuisances and encoded with
//! ffmpeg's MPEG-4 codec. [`stats`] compares any JIGSAWS-layout set with real
//! JIGSAWS; [`twin`] renders the videos of an existing set's own kinematics.
//! Everything is deterministic for a seed.
//!
//! ```
//! use m2v_synth::grammar::{plan_set, sequence, SurgeonStyle};
//! use m2v_data::{classes::Gesture, formats::Skill};
//! use rand::SeedableRng;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! let plans = plan_set(1, 4, &mut rng);
//! let style = SurgeonStyle::new('D', Skill::E, &mut rng);
//! let segments = sequence(&style, &plans[0], 4, 30.0, &mut rng);
//! let pushes = segments.iter().filter(|s| s.gesture == Gesture::G3).count();
//! assert_eq!(pushes, 4); // JIGSAWS' task: four stitches
//! ```

pub mod grammar;
pub mod motion;
pub mod render;
pub mod stats;
pub mod twin;

use grammar::{SurgeonStyle, TrialPlan};
use m2v_data::DataError;
use m2v_data::classes::Gesture;
use m2v_data::formats::{self, Arm, ArmState, Interval, KINEMATICS_COLUMNS, Skill, SplitEntry};
use m2v_data::video::FrameWriter;
use m2v_kinematics::{DaVinci, Isometry3};
use motion::SceneFrame;
use nalgebra::{Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::path::{Path, PathBuf};

/// What to generate.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthConfig {
    /// Number of surgeons (letters from B).
    pub surgeons: usize,
    /// Trials per surgeon.
    pub trials: usize,
    /// Stitches per trial (JIGSAWS: 4; each adds about 21 s).
    pub stitches: usize,
    /// Video width.
    pub width: u32,
    /// Video height.
    pub height: u32,
    /// Video and kinematics rate.
    pub fps: f64,
    /// Seed.
    pub seed: u64,
    /// Leave this trial out (as JIGSAWS lacks one), e.g. `Suturing_I003`.
    pub drop_trial: Option<String>,
    /// Render the stereo videos (without: kinematics, transcriptions and splits only).
    #[serde(default = "yes")]
    pub video: bool,
}

fn yes() -> bool {
    true
}

impl Default for SynthConfig {
    /// The default set: 8 surgeons x 5 trials, 4 stitches (~85-130 s each), 320x240.
    fn default() -> Self {
        Self {
            surgeons: 8,
            trials: 5,
            stitches: 4,
            width: 320,
            height: 240,
            fps: m2v_data::layout::SOURCE_FPS,
            seed: 2020,
            drop_trial: None,
            video: true,
        }
    }
}

/// Skill of surgeon letters as in JIGSAWS (D, E experts; C, F intermediates; the rest novices).
pub fn skill_of(user: char) -> Skill {
    match user {
        'D' | 'E' => Skill::E,
        'C' | 'F' => Skill::I,
        _ => Skill::N,
    }
}

/// What was written.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SynthReport {
    /// Trials written.
    pub trials: Vec<String>,
    /// Frames per trial (30 Hz).
    pub frames: Vec<usize>,
}

pub(crate) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> DataError + '_ {
    move |source| DataError::Io {
        path: path.display().to_string(),
        source,
    }
}

pub(crate) fn write_new(path: &Path, text: &str) -> Result<(), DataError> {
    if path.exists() {
        return Err(DataError::Exists {
            path: path.display().to_string(),
        });
    }
    std::fs::write(path, text).map_err(io_err(path))
}

fn arm_state(
    pose_in_cam: &Isometry3<f64>,
    prev: Option<&Isometry3<f64>>,
    fps: f64,
    jaw: f64,
) -> ArmState {
    let r = pose_in_cam.rotation.to_rotation_matrix();
    let m = r.matrix();
    let p = pose_in_cam.translation.vector;
    let (lin, ang) = match prev {
        Some(q) => {
            let dv = (p - q.translation.vector) * fps;
            let dw = (pose_in_cam.rotation * q.rotation.inverse()).scaled_axis() * fps;
            ([dv.x, dv.y, dv.z], [dw.x, dw.y, dw.z])
        }
        None => ([0.0; 3], [0.0; 3]),
    };
    ArmState {
        position_m: [p.x, p.y, p.z],
        rotation: [
            m[(0, 0)],
            m[(0, 1)],
            m[(0, 2)],
            m[(1, 0)],
            m[(1, 1)],
            m[(1, 2)],
            m[(2, 0)],
            m[(2, 1)],
            m[(2, 2)],
        ],
        linear_velocity: lin,
        angular_velocity: ang,
        gripper_angle: jaw,
    }
}

/// The fixed parts of the scene: the model, the endoscope and its stereo cameras.
pub struct Stage {
    /// The da Vinci model.
    pub dv: DaVinci,
    /// The endoscope tip (`ECM_tip`) in the world.
    pub world_from_cam: Isometry3<f64>,
    /// Stereo baseline (m).
    pub baseline_m: f64,
    /// Focal length (px) at the video width.
    pub f_px: f64,
    /// Video size.
    pub size: (u32, u32),
    /// Video and kinematics rate.
    pub fps: f64,
}

impl std::fmt::Debug for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Stage")
            .field("baseline_m", &self.baseline_m)
            .field("f_px", &self.f_px)
            .field("size", &self.size)
            .finish_non_exhaustive()
    }
}

impl Stage {
    /// The stage for videos of `width` x `height` at `fps`.
    pub fn new(width: u32, height: u32, fps: f64) -> Result<Self, DataError> {
        let layout = |detail: String| DataError::Layout {
            path: "urdf/davinci.urdf".into(),
            detail,
        };
        let dv = DaVinci::default_model().map_err(|e| layout(e.to_string()))?;
        let world_from_cam = dv
            .robot
            .fixed_transform("world", "ECM_tip")
            .map_err(|e| layout(e.to_string()))?;
        let baseline_m = dv
            .robot
            .fixed_transform("camera_left_optical", "camera_right_optical")
            .map(|t| t.translation.vector.norm())
            .unwrap_or(0.005);
        Ok(Self {
            dv,
            world_from_cam,
            baseline_m,
            f_px: width as f64 / 2.0 / (0.07 / 0.18),
            size: (width, height),
            fps,
        })
    }

    /// The endoscope of one trial: the pad sits a little differently under it each time
    /// (a few mm, a few degrees); its kinematics are recorded in this frame.
    pub fn trial_camera(&self, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
        let mut j = |m: f64| rng.random_range(-m..m);
        let (x, y, z) = (j(0.005), j(0.004), j(0.003));
        let (rx, ry, rz) = (j(0.04), j(0.04), j(0.06));
        self.world_from_cam
            * Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(rx, ry, rz),
            )
    }

    /// The two cameras of one demonstration with the endoscope at `world_from_cam`,
    /// moved by its viewpoint jitter.
    pub fn cameras(
        &self,
        world_from_cam: &Isometry3<f64>,
        demo: &render::DemoStyle,
    ) -> [render::Camera; 2] {
        let (rj, tj) = demo.view_jitter;
        let jitter = Isometry3::from_parts(
            Translation3::new(tj[0], tj[1], tj[2]),
            UnitQuaternion::from_euler_angles(rj[0], rj[1], rj[2]),
        );
        [-self.baseline_m / 2.0, self.baseline_m / 2.0].map(|dx| render::Camera {
            camera_from_world: (world_from_cam * jitter * Isometry3::translation(dx, 0.0, 0.0))
                .inverse(),
            f_px: self.f_px,
            width: self.size.0,
            height: self.size.1,
        })
    }
}

/// The transcription of a segment sequence: gesture segments, 1-based inclusive; IDLE
/// is left out (as in JIGSAWS, it is what no interval covers).
pub fn transcription(segments: &[grammar::Segment]) -> Vec<Interval> {
    let mut intervals = Vec::new();
    let mut f0 = 1;
    for seg in segments {
        if seg.gesture != Gesture::Idle {
            intervals.push(Interval {
                start: f0,
                end: f0 + seg.frames - 1,
                gesture: seg.gesture,
            });
        }
        f0 += seg.frames;
    }
    intervals
}

/// The transcription an annotator writes of `segments`: [`transcription`] with each
/// boundary between two touching gestures moved by up to
/// [`grammar::scatter::LABEL_FRAMES`] frames either way (real annotations put boundaries
/// a few frames off the motion, and differently each time); every gesture keeps at
/// least two frames.
pub fn annotated(segments: &[grammar::Segment], rng: &mut ChaCha8Rng) -> Vec<Interval> {
    let mut ivs = transcription(segments);
    let l = grammar::scatter::LABEL_FRAMES;
    for i in 1..ivs.len() {
        if ivs[i - 1].end + 1 != ivs[i].start || l == 0 {
            continue;
        }
        let d = rng.random_range(-l..=l);
        // room on either side: both keep two frames
        let lo = -(ivs[i - 1].end as i64 - ivs[i - 1].start as i64 - 1);
        let hi = ivs[i].end as i64 - ivs[i].start as i64 - 1;
        let d = d.clamp(lo.min(0), hi.max(0));
        let b = (ivs[i].start as i64 + d) as usize;
        ivs[i - 1].end = b - 1;
        ivs[i].start = b;
    }
    ivs
}

/// The 76-column kinematics of a trial: PSM tool tips in the endoscope frame, velocities
/// by differences, gripper angles as recorded; MTM columns as the master motion (3:1
/// scaling, a gripper of 1.3x the PSM's minus 0.2).
pub fn kinematics_rows(
    frames: &[SceneFrame],
    world_from_cam: &Isometry3<f64>,
    fps: f64,
) -> Vec<[f64; KINEMATICS_COLUMNS]> {
    let cam_from_world = world_from_cam.inverse();
    let mut rows = Vec::with_capacity(frames.len());
    let mut prev: [Option<Isometry3<f64>>; 2] = [None, None];
    let master_offset = [Vector3::new(-0.1, 0.0, 0.0), Vector3::new(0.1, 0.0, 0.0)];
    let master = |p: &Isometry3<f64>, a: usize| {
        Isometry3::from_parts(
            Translation3::from(p.translation.vector * 3.0 + master_offset[a]),
            p.rotation,
        )
    };
    for fr in frames {
        let mut row = [0.0; KINEMATICS_COLUMNS];
        for (a, prev) in prev.iter_mut().enumerate() {
            let pose = cam_from_world * fr.tip_in_world[a];
            let st = arm_state(&pose, prev.as_ref(), fps, fr.grip[a]);
            st.write_row(&mut row, if a == 0 { Arm::PsmL } else { Arm::PsmR });
            let m_prev = prev.map(|p| master(&p, a));
            let mut ms = arm_state(&master(&pose, a), m_prev.as_ref(), fps, 0.0);
            ms.gripper_angle = fr.grip[a] * 1.3 - 0.2;
            ms.write_row(&mut row, if a == 0 { Arm::MtmL } else { Arm::MtmR });
            *prev = Some(pose);
        }
        rows.push(row);
    }
    rows
}

/// Renders the stereo videos of `frames` to `video/<name>_capture{1,2}.avi` under
/// `task_dir`; `tick` after each stereo frame.
pub fn render_videos(
    stage: &Stage,
    world_from_cam: &Isometry3<f64>,
    frames: &[SceneFrame],
    task_dir: &Path,
    name: &str,
    rng: &mut ChaCha8Rng,
    mut tick: impl FnMut(),
) -> Result<(), DataError> {
    let demo = render::DemoStyle::random(rng);
    let cams = stage.cameras(world_from_cam, &demo);
    let bgs: Vec<_> = cams.iter().map(|c| render::background(c, &demo)).collect();
    let mut writers = Vec::new();
    for c in 1..=2 {
        writers.push(FrameWriter::create(
            &task_dir.join(format!("video/{name}_capture{c}.avi")),
            stage.size.0,
            stage.size.1,
            stage.fps,
        )?);
    }
    let mut rgb = vec![0u8; stage.size.0 as usize * stage.size.1 as usize * 3];
    for fr in frames {
        for (i, w) in writers.iter_mut().enumerate() {
            render::render(fr, &cams[i], &bgs[i], &demo, rng, &mut rgb);
            w.write_frame(&rgb)?;
        }
        tick();
    }
    for w in writers {
        w.finish()?;
    }
    Ok(())
}

/// The meta-file line of a trial: skill, GRS and its six items.
fn meta_line(name: &str, skill: Skill, rng: &mut ChaCha8Rng) -> String {
    let grs = match skill {
        Skill::E => 22.0,
        Skill::I => 17.0,
        Skill::N => 12.0,
    } + rng.random_range(-3.0f64..3.0).round();
    let item = |rng: &mut ChaCha8Rng| {
        ((grs / 6.0) + rng.random_range(-1.0f64..1.0))
            .round()
            .clamp(1.0, 5.0)
    };
    let items: Vec<String> = (0..6).map(|_| format!("{}", item(rng))).collect();
    format!("{name}\t\t{skill:?}\t\t{grs}\t\t{}\n", items.join("\t\t"))
}

fn check(cfg: &SynthConfig, out: &Path) -> Result<PathBuf, DataError> {
    let task_dir = out.join("Suturing");
    for existing in [task_dir.clone(), out.join("Experimental_setup")] {
        if existing.exists() {
            return Err(DataError::Exists {
                path: existing.display().to_string(),
            });
        }
    }
    if !(cfg.fps.is_finite() && cfg.fps >= 2.0) {
        return Err(DataError::Layout {
            path: out.display().to_string(),
            detail: format!("fps {} must be a number >= 2", cfg.fps),
        });
    }
    if cfg.surgeons == 0
        || cfg.surgeons > 25
        || cfg.trials == 0
        || cfg.trials > 999
        || cfg.stitches == 0
        || cfg.stitches > 5
    {
        return Err(DataError::Layout {
            path: out.display().to_string(),
            detail: "need 1..25 surgeons, 1..999 trials, 1..5 stitches".into(),
        });
    }
    if let Some(d) = &cfg.drop_trial {
        let exists = (0..cfg.surgeons).any(|s| {
            let user = (b'B' + s as u8) as char;
            (1..=cfg.trials).any(|t| *d == format!("Suturing_{user}{t:03}"))
        });
        if !exists {
            return Err(DataError::Layout {
                path: out.display().to_string(),
                detail: format!(
                    "--drop-trial {d}: no such trial in {} surgeons x {} trials (Suturing_B001 .. Suturing_{}{:03})",
                    cfg.surgeons,
                    cfg.trials,
                    (b'B' + cfg.surgeons as u8 - 1) as char,
                    cfg.trials
                ),
            });
        }
    }
    Ok(task_dir)
}

/// Generates the set under `out` (`out/Suturing/...`, `out/Experimental_setup/...`);
/// `progress(done_frames, total_frames_estimate)` is called as it goes.
pub fn generate(
    cfg: &SynthConfig,
    out: &Path,
    mut progress: impl FnMut(u64, u64),
) -> Result<SynthReport, DataError> {
    let task_dir = check(cfg, out)?;
    let stage = Stage::new(cfg.width, cfg.height, cfg.fps)?;
    for d in ["video", "kinematics/AllGestures", "transcriptions"] {
        std::fs::create_dir_all(task_dir.join(d)).map_err(io_err(&task_dir))?;
    }
    // the optional gestures of every trial, planned together
    let mut plan_rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ 0x9a11_0f5e_7000_0000);
    let plans: Vec<TrialPlan> =
        grammar::plan_set(cfg.surgeons * cfg.trials, cfg.stitches, &mut plan_rng);
    let mut report = SynthReport::default();
    let mut meta = String::new();
    let mut all_segments: Vec<(String, char, usize, Vec<Interval>)> = Vec::new();
    let est_frames_per_trial = (cfg.stitches as f64 * 21.0 + 20.0) * cfg.fps * 1.1;
    let total = (est_frames_per_trial * (cfg.surgeons * cfg.trials) as f64) as u64;
    let mut done = 0u64;
    for s in 0..cfg.surgeons {
        let user = (b'B' + s as u8) as char;
        let skill = skill_of(user);
        let mut srng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (0x5eed_0000 + s as u64));
        let style = SurgeonStyle::new(user, skill, &mut srng);
        for t in 1..=cfg.trials {
            let name = format!("Suturing_{user}{t:03}");
            if cfg.drop_trial.as_deref() == Some(&name) {
                continue;
            }
            let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ hash2(s as u64, t as u64));
            let plan = &plans[s * cfg.trials + t - 1];
            let segments = grammar::sequence(&style, plan, cfg.stitches, cfg.fps, &mut rng);
            let frames = motion::simulate(&stage.dv, &style, &segments, cfg.fps, &mut rng);
            let intervals = annotated(&segments, &mut rng);
            let world_from_cam = stage.trial_camera(&mut rng);
            let rows = kinematics_rows(&frames, &world_from_cam, cfg.fps);
            write_new(
                &task_dir.join(format!("kinematics/AllGestures/{name}.txt")),
                &formats::write_kinematics(&rows),
            )?;
            write_new(
                &task_dir.join(format!("transcriptions/{name}.txt")),
                &formats::write_transcription(&intervals),
            )?;
            if cfg.video {
                render_videos(
                    &stage,
                    &world_from_cam,
                    &frames,
                    &task_dir,
                    &name,
                    &mut rng,
                    || {
                        done += 1;
                        if done.is_multiple_of(30) {
                            progress(done, total.max(done));
                        }
                    },
                )?;
            } else {
                done += frames.len() as u64;
                progress(done, total.max(done));
            }
            meta.push_str(&meta_line(&name, skill, &mut rng));
            report.trials.push(name.clone());
            report.frames.push(frames.len());
            all_segments.push((name, user, t, intervals));
        }
    }
    progress(total.max(done), total.max(done));
    write_new(&task_dir.join("meta_file_Suturing.txt"), &meta)?;
    write_splits(out, &all_segments, cfg)?;
    Ok(report)
}

fn hash2(a: u64, b: u64) -> u64 {
    let mut x = a.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ b.wrapping_mul(0xc2b2_ae3d_27d4_eb4f);
    x ^= x >> 31;
    x.wrapping_mul(0x94d0_49bb_1331_11eb)
}

/// Writes LOSO (SuperTrialOut: fold k leaves out trial k) and LOUO (UserOut: fold j
/// leaves out surgeon j) `Train.txt`/`Test.txt` under `Experimental_setup/Suturing/unBalanced`.
fn write_splits(
    out: &Path,
    trials: &[(String, char, usize, Vec<Interval>)],
    cfg: &SynthConfig,
) -> Result<(), DataError> {
    let base: PathBuf = out.join("Experimental_setup/Suturing/unBalanced/GestureClassification");
    let lines = |pick: &dyn Fn(char, usize) -> bool| -> String {
        let mut s = String::new();
        for (name, user, t, ivs) in trials {
            if pick(*user, *t) {
                for iv in ivs {
                    s.push_str(&formats::split_line(&SplitEntry {
                        trial: name.clone(),
                        from: iv.start,
                        to: iv.end,
                        gesture: iv.gesture,
                    }));
                }
            }
        }
        s
    };
    type HeldOut = Box<dyn Fn(char, usize) -> bool>;
    let mut folds: Vec<(String, HeldOut)> = Vec::new();
    for k in 1..=cfg.trials.min(5) {
        folds.push((
            format!("SuperTrialOut/{k}_Out"),
            Box::new(move |_, t| t == k),
        ));
    }
    for j in 0..cfg.surgeons {
        let u = (b'B' + j as u8) as char;
        folds.push((
            format!("UserOut/{}_Out", j + 1),
            Box::new(move |user, _| user == u),
        ));
    }
    for (dir, test) in folds {
        let d = base.join(dir).join("itr_1");
        std::fs::create_dir_all(&d).map_err(io_err(&d))?;
        write_new(&d.join("Test.txt"), &lines(&|u, t| test(u, t)))?;
        write_new(&d.join("Train.txt"), &lines(&|u, t| !test(u, t)))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use grammar::Segment;

    fn seg(gesture: Gesture, frames: usize) -> Segment {
        Segment {
            gesture,
            frames,
            stitch: 0,
            failed: false,
        }
    }

    #[test]
    fn annotations_move_touching_boundaries_a_few_frames_and_keep_every_gesture() {
        let segs = [
            seg(Gesture::Idle, 20),
            seg(Gesture::G1, 3),
            seg(Gesture::G5, 60),
            seg(Gesture::G8, 90),
            seg(Gesture::Idle, 15),
            seg(Gesture::G2, 50),
        ];
        let exact = transcription(&segs);
        let l = grammar::scatter::LABEL_FRAMES as usize;
        let mut moved = 0;
        for seed in 0..50 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let ivs = annotated(&segs, &mut rng);
            assert_eq!(ivs.len(), exact.len());
            for (a, e) in ivs.iter().zip(&exact) {
                assert_eq!(a.gesture, e.gesture);
                assert!(a.end > a.start, "{a:?}");
                assert!(a.start.abs_diff(e.start) <= l && a.end.abs_diff(e.end) <= l);
            }
            // touching gestures stay touching; the boundaries at IDLE do not move
            assert_eq!(ivs[0].end + 1, ivs[1].start);
            assert_eq!(ivs[1].end + 1, ivs[2].start);
            assert_eq!((ivs[0].start, ivs[2].end, ivs[3].start), (21, 173, 189));
            moved += usize::from(ivs[1].start != exact[1].start);
        }
        assert!(moved > 30, "{moved}");
    }

    #[test]
    fn a_failed_pass_backs_the_needle_out_and_a_slipping_grasp_reopens() {
        let dv = DaVinci::default_model().unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut style = SurgeonStyle::new('B', Skill::N, &mut rng);
        style.regrasp = 1.0;
        let mut segs = vec![
            seg(Gesture::Idle, 10),
            seg(Gesture::G2, 90),
            seg(Gesture::G3, 120),
            seg(Gesture::G2, 90),
            seg(Gesture::G3, 240),
        ];
        segs[2].failed = true;
        let frames = motion::simulate(&dv, &style, &segs, 30.0, &mut rng);
        assert_eq!(frames.len(), 550);
        // the needle has not passed after the failed push, and has after the second
        assert_eq!(frames[309].stitches_passed, 0);
        assert_eq!(frames[549].stitches_passed, 1);
        // the right tool's tip ends the failed push near where it began it
        let tip = |i: usize| frames[i].tip_in_world[1].translation.vector;
        assert!(
            (tip(219) - tip(100)).norm() < 0.012,
            "{}",
            (tip(219) - tip(100)).norm()
        );

        // reaching for the needle: the jaws close on it, and with a slip open and close again
        let reach = [seg(Gesture::Idle, 10), seg(Gesture::G1, 150)];
        let reopens = |regrasp: f64, seed: u64| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut style = SurgeonStyle::new('B', Skill::N, &mut rng);
            style.regrasp = regrasp;
            let frames = motion::simulate(&dv, &style, &reach, 30.0, &mut rng);
            let mut closed = false;
            let mut n = 0;
            for f in &frames {
                if f.grip[1] < -0.5 {
                    closed = true;
                } else if closed && f.grip[1] > 0.2 {
                    closed = false;
                    n += 1;
                }
            }
            n
        };
        assert_eq!(reopens(0.0, 4), 0);
        assert_eq!(reopens(1.0, 4), 1);
    }
}
