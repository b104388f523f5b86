//! Frame caches for training: the resampled frames of one trial and camera at a
//! model input size, with labels and pose targets, in one memory-mapped file
//! that gives random access by frame (`m2v data cache`).
//!
//! File layout: `M2VCACHE`, `u32` version (4), `u32` header length, the JSON
//! [`CacheHeader`], zero padding to a multiple of 64, then `frames` rgb24 frames
//! of `width * height * 3` bytes each, then one little-endian `u32` CRC-32 per frame
//! ([`CacheFile::verify`] checks them: training does on open, `m2v data cache --verify`
//! on request). Frames are decoded at the video's own size and resized with
//! [`crate::image::resize_rgb8`] (version 1 let ffmpeg scale them, which a ROS image
//! stream cannot reproduce; version 2 had no checksums; version 3 resized with the
//! hand-written area average, version 4 with its SIMD box filter).

use crate::classes::Gesture;
use crate::formats::{Arm, ArmState, KINEMATICS_COLUMNS};
use crate::layout::{Dataset, TrialFiles};
use crate::resample::{aligned_len, source_indices};
use crate::video::{ResampledReader, probe};
use crate::{DataError, io_err};
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"M2VCACHE";
/// The cache format version.
pub const VERSION: u32 = 4;

/// A pose target per arm as the paper uses it: position (3), quaternion x y z w (4), jaw (1).
pub type PoseTarget = [f64; 8];

/// The header of a cache file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CacheHeader {
    /// Trial name.
    pub trial: String,
    /// `capture1` (left) or `capture2` (right).
    pub camera: String,
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Rate of the cached frames.
    pub fps: f64,
    /// Rate of the source video.
    pub source_fps: f64,
    /// Source frame (0-based) of every cached frame.
    pub source_indices: Vec<usize>,
    /// Label of every cached frame.
    pub labels: Vec<Gesture>,
    /// PSM1 and PSM2 pose targets of every cached frame.
    pub poses: Vec<[PoseTarget; 2]>,
}

/// PSM1's and PSM2's pose targets of one kinematics row ([`pose_target`] of each).
pub fn psm_pose_targets(row: &[f64; KINEMATICS_COLUMNS]) -> [PoseTarget; 2] {
    [Arm::PsmL, Arm::PsmR].map(|a| pose_target(&ArmState::from_row(row, a)))
}

/// A pose target from an arm's kinematics (rotation matrix -> nearest unit quaternion).
pub fn pose_target(s: &ArmState) -> PoseTarget {
    let q = m2v_kinematics::quaternion_from_matrix(&s.rotation);
    let c = q.coords;
    [
        s.position_m[0],
        s.position_m[1],
        s.position_m[2],
        c[0],
        c[1],
        c[2],
        c[3],
        s.gripper_angle,
    ]
}

/// An open cache file.
#[derive(Debug)]
pub struct CacheFile {
    /// The header.
    pub header: CacheHeader,
    map: memmap2::Mmap,
    data_start: usize,
    path: PathBuf,
}

#[allow(unsafe_code)]
fn map(path: &Path) -> Result<memmap2::Mmap, DataError> {
    let f = std::fs::File::open(path).map_err(io_err(path))?;
    // SAFETY: read-only private map of a finished cache file, which is written to a
    // temporary name and renamed into place, so it is never truncated while mapped.
    unsafe { memmap2::Mmap::map(&f) }.map_err(io_err(path))
}

impl CacheFile {
    /// Opens and checks a cache file.
    pub fn open(path: &Path) -> Result<Self, DataError> {
        let map = map(path)?;
        let bad = |detail: String| DataError::Layout {
            path: path.display().to_string(),
            detail,
        };
        if map.len() < 16 || &map[..8] != MAGIC {
            return Err(bad("not a frame cache (bad magic)".into()));
        }
        let version = u32::from_le_bytes([map[8], map[9], map[10], map[11]]);
        if version != VERSION {
            return Err(bad(format!(
                "cache version {version}, expected {VERSION}: written by an older m2v, rebuild it"
            )));
        }
        let hlen = u32::from_le_bytes([map[12], map[13], map[14], map[15]]) as usize;
        let hjson = map
            .get(16..16 + hlen)
            .ok_or_else(|| bad("header cut short".into()))?;
        let header: CacheHeader =
            serde_json::from_slice(hjson).map_err(|e| bad(format!("header: {e}")))?;
        let data_start = (16 + hlen).div_ceil(64) * 64;
        let n = header.source_indices.len();
        let need = data_start + n * (header.width as usize * header.height as usize * 3 + 4);
        if map.len() != need || header.labels.len() != n || header.poses.len() != n {
            return Err(bad(format!(
                "file is {} bytes, header describes {need}",
                map.len()
            )));
        }
        Ok(Self {
            header,
            map,
            data_start,
            path: path.to_owned(),
        })
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.header.source_indices.len()
    }

    /// Checks every frame against its CRC-32; the first damaged frame is an error
    /// naming the file and the frame.
    pub fn verify(&self) -> Result<(), DataError> {
        let size = self.header.width as usize * self.header.height as usize * 3;
        let crcs = self.data_start + self.len() * size;
        for i in 0..self.len() {
            let start = self.data_start + i * size;
            let got = crc32fast::hash(&self.map[start..start + size]);
            let at = crcs + 4 * i;
            let want = u32::from_le_bytes([
                self.map[at],
                self.map[at + 1],
                self.map[at + 2],
                self.map[at + 3],
            ]);
            if got != want {
                return Err(DataError::Layout {
                    path: self.path.display().to_string(),
                    detail: format!(
                        "frame {i} of {}: checksum {got:08x}, written {want:08x}: the cache is damaged",
                        self.len()
                    ),
                });
            }
        }
        Ok(())
    }

    /// Whether it holds no frame.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `i` as rgb24 bytes.
    pub fn frame(&self, i: usize) -> Result<&[u8], DataError> {
        let size = self.header.width as usize * self.header.height as usize * 3;
        if i >= self.len() {
            return Err(DataError::Layout {
                path: self.path.display().to_string(),
                detail: format!("frame {i} out of range (0..{})", self.len()),
            });
        }
        let start = self.data_start + i * size;
        Ok(&self.map[start..start + size])
    }
}

/// Whether `header` (an existing cache's) is what a cache of `t`'s `camera` at `fps` and
/// `size` built now would hold: the same trial, camera, size and rate, and the same source
/// frames, labels and pose targets, so that a set regenerated or edited at the same path
/// does not leave stale caches in use. Reads the trial's kinematics and transcription and
/// probes its video.
pub fn is_current(
    header: &CacheHeader,
    ds: &Dataset,
    t: &TrialFiles,
    camera: usize,
    fps: f64,
    size: (u32, u32),
) -> Result<bool, DataError> {
    Ok(*header == header_of(ds, t, camera, fps, size)?.0)
}

/// The header of a trial's camera at `fps` and `size` and the number of source frames.
fn header_of(
    ds: &Dataset,
    t: &TrialFiles,
    camera: usize,
    fps: f64,
    size: (u32, u32),
) -> Result<(CacheHeader, usize), DataError> {
    let data = ds.load(t)?;
    let info = probe(&t.video[camera])?;
    let n = aligned_len(&t.name, info.frames, data.kinematics.len());
    let keep = source_indices(n, info.fps, fps);
    let header = CacheHeader {
        trial: t.name.clone(),
        camera: format!("capture{}", camera + 1),
        width: size.0,
        height: size.1,
        fps,
        source_fps: info.fps,
        labels: keep.iter().map(|&s| data.labels[s]).collect(),
        poses: keep
            .iter()
            .map(|&s| psm_pose_targets(&data.kinematics[s]))
            .collect(),
        source_indices: keep,
    };
    Ok((header, n))
}

/// A video's kept frames decoded at its own size and resized to `size` with
/// [`crate::image::resize_rgb8`].
struct KeptFrames {
    reader: ResampledReader,
    size: (u32, u32),
    buf: Vec<u8>,
    path: PathBuf,
}

impl KeptFrames {
    fn open(
        video: &Path,
        n: usize,
        source_fps: f64,
        fps: f64,
        size: (u32, u32),
    ) -> Result<Self, DataError> {
        Ok(Self {
            reader: ResampledReader::open(video, None, n, source_fps, fps, true)?,
            size,
            buf: Vec::new(),
            path: video.to_owned(),
        })
    }

    fn next(&mut self) -> Result<Option<Vec<u8>>, DataError> {
        if self.reader.next_frame(&mut self.buf)?.is_none() {
            return Ok(None);
        }
        let (w, h) = self.reader.size();
        crate::image::resize_rgb8(&self.buf, w, h, self.size.0, self.size.1)
            .map(Some)
            .map_err(|detail| DataError::Video {
                file: self.path.display().to_string(),
                detail,
            })
    }
}

/// Writes the cache of one trial and camera (0 = capture1, 1 = capture2) to `out`.
pub fn build(
    ds: &Dataset,
    t: &TrialFiles,
    camera: usize,
    fps: f64,
    size: (u32, u32),
    out: &Path,
) -> Result<CacheHeader, DataError> {
    if out.exists() {
        return Err(DataError::Exists {
            path: out.display().to_string(),
        });
    }
    let (header, n) = header_of(ds, t, camera, fps, size)?;
    let frame_bytes = size.0 as u64 * size.1 as u64 * 3;
    check_free_space(
        out,
        header.source_indices.len() as u64 * (frame_bytes + 4) + 4096,
    )?;
    let tmp = out.with_extension("partial");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp).map_err(io_err(&tmp))?);
    let hjson = serde_json::to_vec(&header).map_err(|e| DataError::Layout {
        path: out.display().to_string(),
        detail: e.to_string(),
    })?;
    let mut head = Vec::with_capacity(16 + hjson.len() + 64);
    head.extend_from_slice(MAGIC);
    head.extend_from_slice(&VERSION.to_le_bytes());
    head.extend_from_slice(&(hjson.len() as u32).to_le_bytes());
    head.extend_from_slice(&hjson);
    head.resize(head.len().div_ceil(64) * 64, 0);
    f.write_all(&head).map_err(io_err(&tmp))?;
    let mut frames = KeptFrames::open(&t.video[camera], n, header.source_fps, fps, size)?;
    let mut crcs = Vec::with_capacity(4 * header.source_indices.len());
    while let Some(frame) = frames.next()? {
        f.write_all(&frame).map_err(io_err(&tmp))?;
        crcs.extend_from_slice(&crc32fast::hash(&frame).to_le_bytes());
    }
    f.write_all(&crcs).map_err(io_err(&tmp))?;
    f.flush().map_err(io_err(&tmp))?;
    drop(f);
    std::fs::rename(&tmp, out).map_err(io_err(out))?;
    Ok(header)
}

/// What [`check_free_space`] keeps free beside a write of `bytes`: as much again
/// as the write, at least 64 MiB and at most 1 GiB, so a big cache never fills the
/// disk and a small one is not refused on a nearly full disk that holds it easily.
pub fn spare_for(bytes: u64) -> u64 {
    bytes.clamp(64 << 20, 1 << 30)
}

/// Refuses to write `bytes` next to `out` when its file system has less free space
/// than that plus [`spare_for`], naming both figures.
pub fn check_free_space(out: &Path, bytes: u64) -> Result<(), DataError> {
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let Ok(st) = rustix::fs::statvfs(dir) else {
        return Ok(()); // not knowable here: the write itself will tell
    };
    let free = st.f_bavail.saturating_mul(st.f_frsize);
    let spare = spare_for(bytes);
    if bytes.saturating_add(spare) > free {
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        return Err(DataError::Layout {
            path: out.display().to_string(),
            detail: format!(
                "this frame cache needs {:.2} GiB, but {} has {:.2} GiB free ({:.2} GiB is kept spare): free space, or choose a smaller --size or another cache directory",
                gib(bytes),
                dir.display(),
                gib(free),
                gib(spare)
            ),
        });
    }
    Ok(())
}

/// The resampled frames of a trial and camera, from its cache file when one matches
/// (same rate and size), otherwise decoded from the video now (only the kept frames
/// are held in memory). What training code uses, so a cache is transparent.
#[derive(Debug)]
pub enum Frames {
    /// From a cache file.
    Cached(CacheFile),
    /// Decoded now.
    Decoded {
        /// What a cache file's header would say.
        header: CacheHeader,
        /// The frames, rgb24.
        frames: Vec<Vec<u8>>,
    },
}

impl Frames {
    /// Opens the frames of `t`'s `camera` at `fps` and `size`, preferring
    /// `cache_dir/<trial>_capture<camera+1>.m2vc`.
    pub fn open(
        ds: &Dataset,
        t: &TrialFiles,
        camera: usize,
        fps: f64,
        size: (u32, u32),
        cache_dir: Option<&Path>,
    ) -> Result<Self, DataError> {
        if let Some(dir) = cache_dir {
            let p = dir.join(format!("{}_capture{}.m2vc", t.name, camera + 1));
            if p.is_file() {
                let c = CacheFile::open(&p)?;
                if (c.header.width, c.header.height) == size && (c.header.fps - fps).abs() < 1e-9 {
                    c.verify()?;
                    return Ok(Frames::Cached(c));
                }
                log::warn!(
                    "{}: cached at {} fps {}x{}, wanted {fps} fps {}x{}: decoding instead",
                    p.display(),
                    c.header.fps,
                    c.header.width,
                    c.header.height,
                    size.0,
                    size.1
                );
            }
        }
        // decoded straight into memory: only the kept frames, no temporary file
        let (header, n) = header_of(ds, t, camera, fps, size)?;
        let mut reader = KeptFrames::open(&t.video[camera], n, header.source_fps, fps, size)?;
        let mut frames = Vec::with_capacity(header.source_indices.len());
        while let Some(frame) = reader.next()? {
            frames.push(frame);
        }
        Ok(Frames::Decoded { header, frames })
    }

    /// The header (labels, poses, source frames).
    pub fn header(&self) -> &CacheHeader {
        match self {
            Frames::Cached(c) => &c.header,
            Frames::Decoded { header, .. } => header,
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.header().labels.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `i`, rgb24.
    pub fn frame(&self, i: usize) -> Result<&[u8], DataError> {
        match self {
            Frames::Cached(c) => c.frame(i),
            Frames::Decoded { frames, header } => {
                frames
                    .get(i)
                    .map(Vec::as_slice)
                    .ok_or_else(|| DataError::Layout {
                        path: header.trial.clone(),
                        detail: format!("frame {i} out of range (0..{})", frames.len()),
                    })
            }
        }
    }
}

/// What [`build_dir`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DirReport {
    /// Cache files written.
    pub written: usize,
    /// Of those, how many replaced a damaged or stale one.
    pub rebuilt: usize,
    /// Current ones kept.
    pub kept: usize,
}

/// Builds the frame caches of both cameras of `names` into `out` (what `m2v data cache`
/// does): a current cache is kept, a damaged or stale one of ours rebuilt, and one built
/// for another trial, camera, size or rate refused (nothing is overwritten); `mapping.txt`
/// is written once. `progress` is called once per cache file.
pub fn build_dir(
    ds: &Dataset,
    names: &[String],
    fps: f64,
    size: (u32, u32),
    out: &Path,
    progress: &mut dyn FnMut(),
) -> Result<DirReport, DataError> {
    let refuse = |path: &Path, detail: String| DataError::Layout {
        path: path.display().to_string(),
        detail,
    };
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let mut r = DirReport::default();
    for n in names {
        let t = ds.trial(n)?;
        for cam in 0..2 {
            let path = out.join(format!("{n}_capture{}.m2vc", cam + 1));
            progress();
            if path.exists() {
                // an existing cache is kept only if it is what was asked for
                match CacheFile::open(&path) {
                    Ok(c) => {
                        let h = &c.header;
                        let camera = format!("capture{}", cam + 1);
                        if h.trial != *n || h.camera != camera {
                            return Err(refuse(
                                &path,
                                format!(
                                    "holds {} {}, not {n} {camera}: remove it or choose another --out",
                                    h.trial, h.camera
                                ),
                            ));
                        }
                        if (h.width, h.height) != size || (h.fps - fps).abs() > 1e-9 {
                            return Err(refuse(
                                &path,
                                format!(
                                    "built at {}x{} and {} fps, but --size {}x{} --fps {fps} was asked: remove it or choose another --out (nothing was overwritten)",
                                    h.width, h.height, h.fps, size.0, size.1
                                ),
                            ));
                        }
                        let why = match c.verify() {
                            Err(e) => format!("{e}: rebuilding it"),
                            Ok(()) if is_current(h, ds, t, cam, fps, size)? => {
                                r.kept += 1;
                                log::info!("{} is current: kept", path.display());
                                continue;
                            }
                            // derived data of an older version of this trial: ours to rebuild
                            Ok(()) => format!(
                                "{}: stale (the trial's frames, labels or poses changed since it was built): rebuilding it",
                                path.display()
                            ),
                        };
                        log::warn!("{why}");
                        drop(c);
                        std::fs::remove_file(&path).map_err(io_err(&path))?;
                        r.rebuilt += 1;
                    }
                    Err(e) => {
                        // damaged (cut short, not a cache of this version): ours to rebuild
                        log::warn!("{e}: rebuilding it");
                        std::fs::remove_file(&path).map_err(io_err(&path))?;
                        r.rebuilt += 1;
                    }
                }
            }
            let h = build(ds, t, cam, fps, size, &path)?;
            r.written += 1;
            log::debug!("{}: {} frames", path.display(), h.labels.len());
        }
    }
    // mapping.txt: written once; a different one already there is left alone
    let mapping = out.join("mapping.txt");
    let text = crate::classes::ClassMap::suturing().to_mapping_txt();
    match std::fs::read_to_string(&mapping) {
        Ok(existing) if existing != text => {
            log::warn!(
                "{} differs from the suturing class map: left as it is",
                mapping.display()
            )
        }
        Ok(_) => {}
        Err(_) => std::fs::write(&mapping, text).map_err(io_err(&mapping))?,
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_spare_grows_with_the_write_between_64_mib_and_1_gib() {
        assert_eq!(spare_for(0), 64 << 20);
        assert_eq!(spare_for(100 << 20), 100 << 20);
        assert_eq!(spare_for(40 << 30), 1 << 30);
    }

    #[test]
    fn a_small_write_passes_and_one_beyond_the_disk_is_refused_with_both_figures() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("t.m2vc");
        check_free_space(&out, 4096).unwrap();
        let err = check_free_space(&out, u64::MAX / 2)
            .unwrap_err()
            .to_string();
        assert!(err.contains("t.m2vc") && err.contains("GiB free"), "{err}");
    }
}
