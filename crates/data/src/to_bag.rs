//! A JIGSAWS trial as a rosbag2 bag (what `m2v bag from-jigsaws` writes).
//!
//! Topics: the stereo pair as sensor_msgs/Image on `/stereo/left/image_raw`
//! (capture1) and `/stereo/right/image_raw` (capture2), one stamp shared by the
//! pair (with `--compress`: sensor_msgs/CompressedImage, JPEG or PNG, on
//! `/stereo/left/image_raw/compressed` and `/stereo/right/image_raw/compressed`, as
//! image_transport's `compressed` plugin publishes them); the ground-truth kinematics as `/PSM1/measured_cp`, `/PSM2/measured_cp`
//! (PoseStamped, in the endoscope frame `ECM_tip`), `/PSM1/jaw/measured_js`,
//! `/PSM2/jaw/measured_js`, the masters as `/MTML/measured_cp`, `/MTMR/measured_cp`,
//! `/MTML/gripper/measured_js`, `/MTMR/gripper/measured_js`; and the ground-truth
//! gesture on `/jigsaws/gesture` (motion2vec_msgs/Segment, confidence 1). Every
//! message of output frame k is stamped `source_frame(k) / 30 s` (see m2v_data::resample).

use crate::DataError;
use crate::classes::ClassMap;
use crate::codec::Compress;
use crate::formats::{Arm, ArmState};
use crate::layout::{Dataset, TrialFiles};
use crate::resample::aligned_len;
use crate::video::{ResampledReader, probe};
use m2v_bag::{BagWriter, ChannelId, Compression, FileOut, Qos, WriteConfig};
use motion2vec_msgs::RosMessage as _;
use motion2vec_msgs::{
    builtin_interfaces::Time, geometry_msgs, motion2vec::Segment, sensor_msgs, std_msgs::Header,
    topics,
};
use std::path::Path;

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

/// How [`convert`] writes a trial.
#[derive(Debug, Clone, Copy)]
pub struct BagOptions {
    /// Output frame rate.
    pub fps: f64,
    /// Image size (default: the video's).
    pub size: Option<(u32, u32)>,
    /// Chunk compression.
    pub compression: Compression,
    /// Camera images compressed (`<topic>/compressed`), or raw (`None`).
    pub images: Option<Compress>,
}

/// Converts one trial; returns the number of frames written.
pub fn convert(
    ds: &Dataset,
    t: &TrialFiles,
    opts: BagOptions,
    out: &Path,
) -> Result<usize, DataError> {
    let BagOptions {
        fps,
        size,
        compression,
        images,
    } = opts;
    if out.exists() {
        return Err(DataError::Layout {
            path: out.display().to_string(),
            detail: "already exists (refusing to overwrite; nothing was decoded)".into(),
        });
    }
    let data = ds.load(t)?;
    if data.kinematics.is_empty() {
        return Err(DataError::Layout {
            path: t.kinematics.display().to_string(),
            detail: "no kinematics rows: nothing to convert".into(),
        });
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
    let mut bag = BagWriter::create(out, cfg)?;
    let qos = Qos::default();
    let cams = add_cameras(&mut bag, images, &qos)?;
    let mut arm_ch = Vec::new();
    for (_, cp, js, _) in &ARMS {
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
                return Err(DataError::Video {
                    file: t.video[i].display().to_string(),
                    detail: format!("no frame {s} (expected {n})"),
                });
            }
        }
        let stamp = (s as f64 * 1e9 / info[0].fps).round() as u64;
        write_images(&mut bag, &cams, images, stamp, &bufs, (w, h))?;
        let row = &data.kinematics[s];
        for ((arm, _, _, jname), (cp, js)) in ARMS.iter().zip(&arm_ch) {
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

/// The arms of a JIGSAWS kinematics row: their pose topic, jaw or gripper topic, and
/// the joint name of the jaw or gripper.
const ARMS: [(Arm, &str, &str, &str); 4] = [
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

/// The two camera topics: raw images, or image_transport's compressed ones.
fn add_cameras(
    bag: &mut BagWriter<FileOut>,
    images: Option<Compress>,
    qos: &Qos,
) -> Result<[ChannelId; 2], DataError> {
    Ok(match images {
        None => [
            bag.add_topic::<sensor_msgs::Image>(topics::LEFT_IMAGE, qos)?,
            bag.add_topic::<sensor_msgs::Image>(topics::RIGHT_IMAGE, qos)?,
        ],
        Some(_) => [
            bag.add_topic::<sensor_msgs::CompressedImage>(
                &topics::compressed(topics::LEFT_IMAGE),
                qos,
            )?,
            bag.add_topic::<sensor_msgs::CompressedImage>(
                &topics::compressed(topics::RIGHT_IMAGE),
                qos,
            )?,
        ],
    })
}

/// Both cameras' images of one frame (`bufs`: RGB8 of `size`), raw or compressed.
fn write_images(
    bag: &mut BagWriter<FileOut>,
    cams: &[ChannelId; 2],
    images: Option<Compress>,
    stamp: u64,
    bufs: &[Vec<u8>; 2],
    (w, h): (u32, u32),
) -> Result<(), DataError> {
    for (i, ch) in cams.iter().enumerate() {
        let frame = if i == 0 {
            "camera_left_optical"
        } else {
            "camera_right_optical"
        };
        match images {
            None => {
                let img = sensor_msgs::Image::packed(
                    header(stamp, frame),
                    w,
                    h,
                    "rgb8",
                    bufs[i].clone(),
                )?;
                bag.write(*ch, stamp, &img)?;
            }
            Some(c) => {
                let img = sensor_msgs::CompressedImage {
                    header: header(stamp, frame),
                    format: c.format_string().to_owned(),
                    data: c.encode(&bufs[i], w, h)?,
                };
                bag.write(*ch, stamp, &img)?;
            }
        }
    }
    Ok(())
}

/// What [`compress_bag`] wrote.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CompressReport {
    /// Camera images compressed.
    pub images: u64,
    /// Other messages copied as they were.
    pub copied: u64,
    /// Raw image bytes in, compressed image bytes out.
    pub bytes: (u64, u64),
}

/// Copies the bag `input` to `out` (never overwritten) with its stereo camera images
/// (`/stereo/{left,right}/image_raw`, sensor_msgs/Image) as image_transport's
/// `compressed` topics (`.../compressed`, sensor_msgs/CompressedImage), every other
/// message as it is, stamps and log times kept (`m2v bag compress`).
pub fn compress_bag(
    input: &Path,
    out: &Path,
    images: Compress,
    compression: Compression,
) -> Result<CompressReport, DataError> {
    if out.exists() {
        return Err(DataError::Exists {
            path: out.display().to_string(),
        });
    }
    let r = compress_into(input, out, images, compression);
    if r.is_err() {
        // ours, and incomplete: a rerun must not find it in the way
        let _ = std::fs::remove_file(out).or_else(|_| std::fs::remove_dir_all(out));
    }
    r
}

fn compress_into(
    input: &Path,
    out: &Path,
    images: Compress,
    compression: Compression,
) -> Result<CompressReport, DataError> {
    let file = m2v_bag::BagFile::open(input)?;
    let bag = file.bag()?;
    let mut w = BagWriter::create(
        out,
        WriteConfig {
            compression,
            ..Default::default()
        },
    )?;
    let cams = [topics::LEFT_IMAGE, topics::RIGHT_IMAGE];
    let mut channels = std::collections::BTreeMap::new();
    let mut report = CompressReport::default();
    for m in bag.messages() {
        let m = m?;
        let ch = &m.channel;
        let is_cam = cams.contains(&ch.topic.as_str());
        if is_cam && ch.type_name != sensor_msgs::Image::TYPE_NAME {
            return Err(DataError::Layout {
                path: input.display().to_string(),
                detail: format!(
                    "{} has type {}, expected {}",
                    ch.topic,
                    ch.type_name,
                    sensor_msgs::Image::TYPE_NAME
                ),
            });
        }
        let id = match channels.get(&ch.topic) {
            Some(&id) => id,
            None => {
                let id = if is_cam {
                    w.add_topic_raw(
                        &topics::compressed(&ch.topic),
                        sensor_msgs::CompressedImage::TYPE_NAME,
                        &sensor_msgs::CompressedImage::schema_text(),
                        &ch.qos,
                    )?
                } else {
                    w.add_topic_raw(&ch.topic, &ch.type_name, &ch.schema_text, &ch.qos)?
                };
                channels.insert(ch.topic.clone(), id);
                id
            }
        };
        if !is_cam {
            w.write_raw(id, m.log_time_ns, m.publish_time_ns, m.data())?;
            report.copied += 1;
            continue;
        }
        let img: sensor_msgs::Image = m.decode()?;
        let rgb = img.to_rgb8()?;
        let c = sensor_msgs::CompressedImage {
            format: images.format_string().to_owned(),
            data: images.encode(&rgb, img.width, img.height)?,
            header: img.header,
        };
        report.images += 1;
        report.bytes.0 += img.data.len() as u64;
        report.bytes.1 += c.data.len() as u64;
        let cdr = c.encode_cdr()?;
        w.write_raw(id, m.log_time_ns, m.publish_time_ns, &cdr)?;
    }
    w.finish()?;
    Ok(report)
}
