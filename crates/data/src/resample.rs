//! The exact mapping between video frames, kinematics rows and labels at any rate.
//!
//! JIGSAWS records video and kinematics at 30 Hz, one kinematics row per video
//! frame, label intervals in the same 1-based frame numbers. Resampling to
//! `target_fps` keeps source frame `s_k = floor(k * source_fps / target_fps)` for
//! output frame `k = 0, 1, ...` while `s_k < n` (at 3 fps: frames 0, 10, 20, ...,
//! i.e. 1-based 1, 11, 21, ...): output frame `k` shows video frame `s_k`, and its
//! kinematics and label are row `s_k` and the label of frame `s_k + 1` (1-based).
//!
//! Real JIGSAWS has small length mismatches between a trial's video and its
//! kinematics. Policy: a trial has `n = min(video frames, kinematics rows)`
//! frames; the longer stream's tail is dropped with a warning naming the trial.

/// Source indices kept when resampling `n_source` frames from `source_fps` to `target_fps`.
pub fn source_indices(n_source: usize, source_fps: f64, target_fps: f64) -> Vec<usize> {
    if target_fps.is_nan() || source_fps.is_nan() || target_fps <= 0.0 || source_fps <= 0.0 {
        return Vec::new();
    }
    let step = source_fps / target_fps;
    (0..)
        .map(|k: usize| (k as f64 * step + 1e-9).floor() as usize)
        .take_while(|&s| s < n_source)
        .collect()
}

/// The step `source_fps / target_fps` when it is a whole number (30 -> 3 fps: 10), else 1.
/// For a whole step, [`source_indices`] is `0, step, 2 step, ...`, which is what
/// `FrameReader::open_every` yields, so ffmpeg can drop the other frames itself.
pub fn integer_step(source_fps: f64, target_fps: f64) -> usize {
    let ratio = source_fps / target_fps;
    if (ratio - ratio.round()).abs() < 1e-9 && ratio >= 1.0 {
        ratio.round() as usize
    } else {
        1
    }
}

/// Frames a trial has under the length policy; warns when video and kinematics differ.
pub fn aligned_len(trial: &str, video_frames: usize, kinematics_rows: usize) -> usize {
    if video_frames != kinematics_rows {
        log::warn!(
            "{trial}: video has {video_frames} frames, kinematics {kinematics_rows} rows: using the first {}",
            video_frames.min(kinematics_rows)
        );
    }
    video_frames.min(kinematics_rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_fps_keeps_every_tenth_frame() {
        assert_eq!(source_indices(35, 30.0, 3.0), vec![0, 10, 20, 30]);
        assert_eq!(source_indices(5, 30.0, 30.0), vec![0, 1, 2, 3, 4]);
        assert_eq!(source_indices(10, 30.0, 7.0), vec![0, 4, 8]);
        assert!(source_indices(10, 30.0, 0.0).is_empty());
        assert_eq!(
            (
                integer_step(30.0, 3.0),
                integer_step(30.0, 7.0),
                integer_step(30.0, 60.0)
            ),
            (10, 1, 1)
        );
    }
}
