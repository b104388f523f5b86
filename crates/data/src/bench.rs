//! What `m2v data bench` measures: our video readers against ffmpeg alone, on one video.

use crate::DataError;
use crate::video::{FrameReader, ResampledReader, VideoInfo, probe};
use std::path::Path;
use std::time::Instant;

/// Seconds each reader took over the whole video.
#[derive(Debug, Clone)]
pub struct ReaderBench {
    /// The video.
    pub info: VideoInfo,
    /// Frames decoded at the native size.
    pub frames: usize,
    /// Frames kept at `fps`.
    pub kept: usize,
    /// ffmpeg alone, decoding to null.
    pub ffmpeg_s: f64,
    /// `FrameReader`, native rgb24.
    pub native_s: f64,
    /// `ResampledReader`, scaled and resampled, every frame decoded.
    pub resampled_s: f64,
    /// The same with ffmpeg dropping the frames not kept.
    pub select_s: f64,
}

/// Times ffmpeg alone, our reader at the native size, and our reader scaled to `size`
/// and resampled to `fps` (what `data cache` and `bag from-jigsaws` do), on `video`.
pub fn reader_throughput(
    video: &Path,
    fps: f64,
    size: (u32, u32),
) -> Result<ReaderBench, DataError> {
    let ffmpeg_err = |detail: String| DataError::Video {
        file: video.display().to_string(),
        detail,
    };
    let info = probe(video)?;
    let t0 = Instant::now();
    let st = std::process::Command::new("ffmpeg")
        .args(["-v", "error", "-nostdin", "-threads", "1", "-i"])
        .arg(video)
        .args(["-f", "null", "-"])
        .status()
        .map_err(|e| ffmpeg_err(format!("running ffmpeg: {e}")))?;
    if !st.success() {
        return Err(ffmpeg_err("ffmpeg failed".into()));
    }
    let ffmpeg_s = t0.elapsed().as_secs_f64();
    let mut buf = Vec::new();
    let t0 = Instant::now();
    let mut r = FrameReader::open(video, None)?;
    let mut n = 0usize;
    while r.next_frame(&mut buf)? {
        n += 1;
    }
    let native_s = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    let mut r = ResampledReader::open(video, Some(size), info.frames, info.fps, fps, false)?;
    let mut kept = 0usize;
    while r.next_frame(&mut buf)?.is_some() {
        kept += 1;
    }
    let resampled_s = t0.elapsed().as_secs_f64();
    // the same with ffmpeg dropping the frames not kept (integer steps: 30 -> 3 fps)
    let t0 = Instant::now();
    let mut r = ResampledReader::open(video, Some(size), info.frames, info.fps, fps, true)?;
    let mut got = 0usize;
    while r.next_frame(&mut buf)?.is_some() {
        got += 1;
    }
    let every_s = t0.elapsed().as_secs_f64();
    if got != kept {
        return Err(ffmpeg_err(format!(
            "select kept {got} frames, the mapping {kept}"
        )));
    }
    Ok(ReaderBench {
        info,
        frames: n,
        kept,
        ffmpeg_s,
        native_s,
        resampled_s,
        select_s: every_s,
    })
}
