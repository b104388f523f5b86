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

/// The image stages of one size (ms per image, means over `reps`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ImageBench {
    /// Source (width, height).
    pub size: (u32, u32),
    /// Resized to.
    pub to: (u32, u32),
    /// The hand-written area average (cache formats 1-3).
    pub resize_reference_ms: f64,
    /// `fast_image_resize`'s box filter (the pipeline's resize).
    pub resize_ms: f64,
    /// Mean absolute difference of the two resized images (0-255).
    pub resize_mean_abs_diff: f64,
    /// JPEG q90 encode (jpeg-encoder).
    pub jpeg_encode_ms: f64,
    /// JPEG decode (zune-jpeg).
    pub jpeg_decode_ms: f64,
    /// JPEG bytes.
    pub jpeg_bytes: usize,
    /// PNG decode (png).
    pub png_decode_ms: f64,
    /// PNG bytes.
    pub png_bytes: usize,
}

/// A frame like an endoscope's: smooth shading, two instrument-like discs that move
/// with `k` (the right camera's view shifted by 3 % of the width), a little sensor noise
/// (xorshift: JPEG compresses it as it would a real scene). The benchmarks' input.
pub fn endoscope_frame(w: u32, h: u32, k: u64, right: bool) -> Vec<u8> {
    let (wf, hf) = (f64::from(w), f64::from(h));
    let shift = if right { 0.03 * wf } else { 0.0 };
    let t = k as f64 * 0.2;
    let discs = [
        (0.35 + 0.1 * t.sin(), 0.5 + 0.1 * t.cos(), 0.08),
        (0.65 - 0.1 * t.cos(), 0.45 + 0.1 * t.sin(), 0.06),
    ];
    let mut out = Vec::with_capacity((w * h * 3) as usize);
    let mut noise = 0x9E37_79B9_u32 ^ (k as u32);
    for y in 0..h {
        for x in 0..w {
            let (fx, fy) = ((f64::from(x) + shift) / wf, f64::from(y) / hf);
            let mut px = [150.0 + 60.0 * fx, 60.0 + 40.0 * fy, 50.0 + 30.0 * (fx * fy)];
            for (cx, cy, r) in discs {
                let d = ((fx - cx).powi(2) + ((fy - cy) * hf / wf).powi(2)).sqrt();
                if d < r {
                    px = [190.0, 190.0, 200.0];
                }
            }
            for c in px {
                noise ^= noise << 13;
                noise ^= noise >> 17;
                noise ^= noise << 5;
                out.push((c + f64::from(noise % 7) - 3.0).clamp(0.0, 255.0) as u8);
            }
        }
    }
    out
}

fn mean_ms<T>(reps: usize, mut f: impl FnMut() -> Result<T, DataError>) -> Result<f64, DataError> {
    f()?;
    let t0 = Instant::now();
    for _ in 0..reps {
        f()?;
    }
    Ok(t0.elapsed().as_secs_f64() * 1e3 / reps.max(1) as f64)
}

/// Times, side by side on the same frame, the old and the new resize to `to` and the
/// codecs of the compressed transport, at each size (`m2v data image-bench`).
pub fn image_stages(
    sizes: &[(u32, u32)],
    to: (u32, u32),
    reps: usize,
) -> Result<Vec<ImageBench>, DataError> {
    use crate::codec::{Codec, Compress, decode_rgb8};
    use crate::image::{resize_rgb8, resize_rgb8_reference};
    let layout = |detail: String| DataError::Layout {
        path: "image-bench".into(),
        detail,
    };
    let mut rows = Vec::new();
    for &(w, h) in sizes {
        let src = endoscope_frame(w, h, 0, false);
        let a = resize_rgb8_reference(&src, w, h, to.0, to.1).map_err(layout)?;
        let b = resize_rgb8(&src, w, h, to.0, to.1).map_err(layout)?;
        let diff = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (f64::from(*x) - f64::from(*y)).abs())
            .sum::<f64>()
            / a.len() as f64;
        let jpeg = Compress::Jpeg { quality: 90 };
        let j = jpeg.encode(&src, w, h)?;
        let p = Compress::Png.encode(&src, w, h)?;
        let side = w.max(h);
        rows.push(ImageBench {
            size: (w, h),
            to,
            resize_reference_ms: mean_ms(reps, || {
                resize_rgb8_reference(&src, w, h, to.0, to.1).map_err(layout)
            })?,
            resize_ms: mean_ms(reps, || resize_rgb8(&src, w, h, to.0, to.1).map_err(layout))?,
            resize_mean_abs_diff: diff,
            jpeg_encode_ms: mean_ms(reps, || jpeg.encode(&src, w, h))?,
            jpeg_decode_ms: mean_ms(reps, || decode_rgb8(Codec::Jpeg, &j, side))?,
            jpeg_bytes: j.len(),
            png_decode_ms: mean_ms(reps, || decode_rgb8(Codec::Png, &p, side))?,
            png_bytes: p.len(),
        });
    }
    Ok(rows)
}
