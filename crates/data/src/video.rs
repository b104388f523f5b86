//! Streaming video through ffmpeg: frames are read one at a time from a pipe
//! (never the whole video in memory), and written the same way.

use crate::DataError;
use std::io::{Read, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// What ffprobe says about a video.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VideoInfo {
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Frames per second.
    pub fps: f64,
    /// Number of frames (counted packets).
    pub frames: usize,
}

fn vid_err(path: &Path, detail: impl Into<String>) -> DataError {
    DataError::Video {
        file: path.display().to_string(),
        detail: detail.into(),
    }
}

/// Probes a video with ffprobe (counting its frames).
pub fn probe(path: &Path) -> Result<VideoInfo, DataError> {
    if !path.is_file() {
        return Err(vid_err(path, "no such video file"));
    }
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-count_packets"])
        .args([
            "-show_entries",
            "stream=width,height,r_frame_rate,nb_read_packets",
            "-of",
            "json",
        ])
        .arg(path)
        .output()
        .map_err(|e| vid_err(path, format!("cannot run ffprobe: {e} (install ffmpeg)")))?;
    if !out.status.success() {
        return Err(vid_err(
            path,
            format!(
                "ffprobe cannot read it: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        ));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout)
        .map_err(|e| vid_err(path, format!("ffprobe output: {e}")))?;
    let s = v["streams"]
        .get(0)
        .ok_or_else(|| vid_err(path, "no video stream"))?;
    let num = |k: &str| {
        s[k].as_u64()
            .or_else(|| s[k].as_str().and_then(|x| x.parse().ok()))
    };
    let rate = s["r_frame_rate"].as_str().unwrap_or("0/1");
    let fps = match rate.split_once('/') {
        Some((a, b)) => a.parse::<f64>().unwrap_or(0.0) / b.parse::<f64>().unwrap_or(1.0),
        None => rate.parse().unwrap_or(0.0),
    };
    Ok(VideoInfo {
        width: num("width").ok_or_else(|| vid_err(path, "no width"))? as u32,
        height: num("height").ok_or_else(|| vid_err(path, "no height"))? as u32,
        fps,
        frames: num("nb_read_packets").unwrap_or(0) as usize,
    })
}

/// Waits for an ffmpeg child; a failure is an error naming the file, with ffmpeg's message.
fn wait_ffmpeg(child: &mut Child, path: &Path, what: &str) -> Result<(), DataError> {
    let mut err = String::new();
    if let Some(mut s) = child.stderr.take() {
        let _ = s.read_to_string(&mut err);
    }
    let status = child.wait().map_err(|e| vid_err(path, e.to_string()))?;
    if !status.success() {
        return Err(vid_err(
            path,
            format!("{what}ffmpeg {status}: {}", err.trim()),
        ));
    }
    Ok(())
}

/// Reads rgb24 frames from a video, optionally scaled, one at a time.
#[derive(Debug)]
pub struct FrameReader {
    child: Child,
    out: ChildStdout,
    path: std::path::PathBuf,
    /// Output width.
    pub width: u32,
    /// Output height.
    pub height: u32,
    /// Frames read so far.
    pub frames_read: usize,
}

impl FrameReader {
    /// Starts decoding `path`; frames come out at `size` (w, h) or the native size.
    pub fn open(path: &Path, size: Option<(u32, u32)>) -> Result<Self, DataError> {
        Self::open_every(path, size, 1)
    }

    /// Like [`open`](Self::open) but only every `step`-th frame (0, step, 2 step, ...)
    /// comes out: ffmpeg drops the others before converting and piping them, which is
    /// what resampling 30 to 3 fps needs (`step` 10).
    pub fn open_every(
        path: &Path,
        size: Option<(u32, u32)>,
        step: usize,
    ) -> Result<Self, DataError> {
        let info = probe(path)?;
        let (width, height) = size.unwrap_or((info.width, info.height));
        let mut cmd = Command::new("ffmpeg");
        cmd.args(["-v", "error", "-nostdin", "-i"]).arg(path);
        let mut filters = Vec::new();
        if step > 1 {
            filters.push(format!("select=not(mod(n\\,{step}))"));
        }
        if (width, height) != (info.width, info.height) {
            filters.push(format!("scale={width}:{height}:flags=area"));
        }
        if !filters.is_empty() {
            cmd.args(["-vf", &filters.join(",")]);
        }
        if step > 1 {
            cmd.args(["-fps_mode", "passthrough"]);
        }
        cmd.args(["-f", "rawvideo", "-pix_fmt", "rgb24", "-"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .stdin(Stdio::null());
        let mut child = cmd
            .spawn()
            .map_err(|e| vid_err(path, format!("cannot run ffmpeg: {e} (install ffmpeg)")))?;
        let out = child
            .stdout
            .take()
            .ok_or_else(|| vid_err(path, "no ffmpeg stdout"))?;
        Ok(Self {
            child,
            out,
            path: path.to_owned(),
            width,
            height,
            frames_read: 0,
        })
    }

    /// Bytes of one frame.
    pub fn frame_bytes(&self) -> usize {
        self.width as usize * self.height as usize * 3
    }

    /// Reads the next frame into `buf` (resized to fit); `Ok(false)` at the end.
    pub fn next_frame(&mut self, buf: &mut Vec<u8>) -> Result<bool, DataError> {
        buf.resize(self.frame_bytes(), 0);
        let mut got = 0;
        while got < buf.len() {
            match self.out.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(vid_err(&self.path, format!("reading from ffmpeg: {e}"))),
            }
        }
        if got == 0 {
            wait_ffmpeg(&mut self.child, &self.path, "undecodable: ")?;
            return Ok(false);
        }
        if got < buf.len() {
            return Err(vid_err(
                &self.path,
                format!(
                    "frame {} is cut short ({got} of {} bytes)",
                    self.frames_read,
                    buf.len()
                ),
            ));
        }
        self.frames_read += 1;
        Ok(true)
    }
}

/// The frames of a video kept by the resampling map of [`crate::resample`], in order:
/// source frames `s_k = floor(k * source_fps / target_fps)` below `n_source` (the trial
/// length under the length policy). The one stepping loop that the cache, `bag
/// from-jigsaws`, `data calibrate` and `data bench` share. For a whole step (30 -> 3
/// fps) ffmpeg can drop the other frames itself before converting them.
#[derive(Debug)]
pub struct ResampledReader {
    reader: FrameReader,
    keep: Vec<usize>,
    next: usize,
    src: usize,
    step: usize,
}

impl ResampledReader {
    /// Opens `path` scaled to `size` (or native); `ffmpeg_drops` lets ffmpeg skip the
    /// unkept frames when the step is a whole number.
    pub fn open(
        path: &Path,
        size: Option<(u32, u32)>,
        n_source: usize,
        source_fps: f64,
        target_fps: f64,
        ffmpeg_drops: bool,
    ) -> Result<Self, DataError> {
        let keep = crate::resample::source_indices(n_source, source_fps, target_fps);
        let step = if ffmpeg_drops {
            crate::resample::integer_step(source_fps, target_fps)
        } else {
            1
        };
        Ok(Self {
            reader: FrameReader::open_every(path, size, step)?,
            keep,
            next: 0,
            src: 0,
            step,
        })
    }

    /// The source frame of every output frame.
    pub fn keep(&self) -> &[usize] {
        &self.keep
    }

    /// Output width and height.
    pub fn size(&self) -> (u32, u32) {
        (self.reader.width, self.reader.height)
    }

    /// The next kept frame into `buf`; its source frame index, or `None` after the last.
    /// A video that ends before a kept frame is an error naming the file and the frame.
    pub fn next_frame(&mut self, buf: &mut Vec<u8>) -> Result<Option<usize>, DataError> {
        let Some(&want) = self.keep.get(self.next) else {
            return Ok(None);
        };
        loop {
            if !self.reader.next_frame(buf)? {
                return Err(vid_err(
                    &self.reader.path,
                    format!(
                        "ended at frame {}, expected at least {}",
                        self.src,
                        want + 1
                    ),
                ));
            }
            let s = self.src;
            self.src += self.step;
            if s == want {
                self.next += 1;
                return Ok(Some(s));
            }
        }
    }
}

impl Drop for FrameReader {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Writes rgb24 frames to a video with an MPEG-4 Part 2 codec (as JIGSAWS' .avi files).
#[derive(Debug)]
pub struct FrameWriter {
    child: Child,
    stdin: Option<ChildStdin>,
    path: std::path::PathBuf,
    frame_bytes: usize,
}

impl FrameWriter {
    /// Starts `ffmpeg` writing `path` (which must not exist) at `width` x `height`, `fps`.
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self, DataError> {
        if path.exists() {
            return Err(DataError::Exists {
                path: path.display().to_string(),
            });
        }
        let mut child = Command::new("ffmpeg")
            .args([
                "-v", "error", "-nostdin", "-n", "-f", "rawvideo", "-pix_fmt", "rgb24",
            ])
            .args([
                "-s",
                &format!("{width}x{height}"),
                "-r",
                &format!("{fps}"),
                "-i",
                "-",
            ])
            .args([
                "-c:v", "mpeg4", "-q:v", "3", "-pix_fmt", "yuv420p", "-threads", "1",
            ])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| vid_err(path, format!("cannot run ffmpeg: {e} (install ffmpeg)")))?;
        let stdin = child.stdin.take();
        Ok(Self {
            child,
            stdin,
            path: path.to_owned(),
            frame_bytes: width as usize * height as usize * 3,
        })
    }

    /// Appends one rgb24 frame.
    pub fn write_frame(&mut self, rgb: &[u8]) -> Result<(), DataError> {
        if rgb.len() != self.frame_bytes {
            return Err(vid_err(
                &self.path,
                format!(
                    "frame of {} bytes, expected {}",
                    rgb.len(),
                    self.frame_bytes
                ),
            ));
        }
        let stdin = self
            .stdin
            .as_mut()
            .ok_or_else(|| vid_err(&self.path, "writer already finished"))?;
        stdin
            .write_all(rgb)
            .map_err(|e| vid_err(&self.path, format!("writing to ffmpeg: {e}")))
    }

    /// Closes the stream and waits for ffmpeg.
    pub fn finish(mut self) -> Result<(), DataError> {
        drop(self.stdin.take());
        wait_ffmpeg(&mut self.child, &self.path, "")?;
        Ok(())
    }
}
