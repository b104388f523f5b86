//! Training and evaluation frames, streamed from memory-mapped frame caches
//! (`m2v_data::cache`), so memory does not grow with the number of videos. Both
//! cameras of a trial are separate demonstrations, as in the paper's 78 videos.

use crate::error::{ModelError, Result};
use m2v_data::cache::{self, CacheFile};
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use tch::Tensor;

pub use crate::config::{Holdout, Split, parse_split};

/// The (train, test) trials of `split`; a split without training or test trials is refused.
pub fn split_trials(ds: &Dataset, split: Split) -> Result<(Vec<String>, Vec<String>)> {
    let (train, test) = match split {
        Split::Paper => ds.paper_split(),
        Split::Loso(k) => ds.experimental_split("SuperTrialOut", k, false)?,
        Split::Louo(k) => ds.experimental_split("UserOut", k, false)?,
    };
    let known =
        |v: Vec<String>| -> Vec<String> { v.into_iter().filter(|t| ds.trial(t).is_ok()).collect() };
    let (train, test) = (known(train), known(test));
    if test.is_empty() {
        return Err(ModelError::TrainingSet(format!(
            "the {split:?} split of {} leaves no test trials (a surgeon needs at least two trials for the paper split)",
            ds.root.display()
        )));
    }
    if train.is_empty() {
        return Err(ModelError::TrainingSet(format!(
            "the {split:?} split of {} leaves no training trials",
            ds.root.display()
        )));
    }
    Ok((train, test))
}

/// The trials of one training run of a split under a holdout (docs/contracts.md,
/// "Splits").
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunTrials {
    /// What the run fits on: every training trial (holdout `test`), or those outside the
    /// validation part (holdout `validation`).
    pub fit: Vec<String>,
    /// The split's validation part: each training surgeon's highest-numbered training
    /// trial (`Dataset::validation_split`); the per-epoch monitor's trials. Empty when no
    /// surgeon has two training trials.
    pub validation: Vec<String>,
    /// The split's test trials (opened only by a `test` run, at its end).
    pub test: Vec<String>,
    /// Which of the two the run scores.
    pub holdout: Holdout,
}

impl RunTrials {
    /// What the run scores at its end: the test trials or the validation part.
    pub fn scored(&self) -> &[String] {
        match self.holdout {
            Holdout::Test => &self.test,
            Holdout::Validation => &self.validation,
        }
    }
}

/// The trials one run of `split` fits on, monitors and scores under `holdout`; a
/// validation run of a split without a validation part is refused.
pub fn run_trials(ds: &Dataset, split: Split, holdout: Holdout) -> Result<RunTrials> {
    let (train, test) = split_trials(ds, split)?;
    let (fit, validation) = ds.validation_split(&train);
    if holdout == Holdout::Validation && validation.is_empty() {
        return Err(ModelError::TrainingSet(format!(
            "the {} split of {} has no validation part (each surgeon's highest training trial, for surgeons with at least two): data.holdout = \"validation\" needs one",
            split.name(),
            ds.root.display()
        )));
    }
    let fit = match holdout {
        Holdout::Test => train,
        Holdout::Validation => fit,
    };
    Ok(RunTrials {
        fit,
        validation,
        test,
        holdout,
    })
}

/// One video (a trial's camera) of a frame set.
#[derive(Debug)]
pub struct Video {
    /// Trial name.
    pub trial: String,
    /// Index of the trial in the set.
    pub trial_index: usize,
    /// 0 = capture1 (left), 1 = capture2 (right).
    pub camera: usize,
    /// The frames.
    pub cache: CacheFile,
    /// Ground-truth class of every frame.
    pub truth: Vec<usize>,
    /// Whether training may read its labels.
    pub labelled: bool,
    /// Pseudo-labels of an unlabelled video (semi-supervised rounds), per frame.
    pub pseudo: Option<Vec<Option<usize>>>,
}

impl Video {
    /// The class training may use for frame `i`: the truth when labelled, else its
    /// pseudo-label if it has one.
    pub fn class(&self, i: usize) -> Option<usize> {
        if self.labelled {
            Some(self.truth[i])
        } else {
            self.pseudo
                .as_ref()
                .and_then(|p| p.get(i).copied().flatten())
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.truth.len()
    }

    /// Whether it has no frames.
    pub fn is_empty(&self) -> bool {
        self.truth.is_empty()
    }
}

/// A frame of a set: (video index, frame index).
pub type FrameRef = (usize, usize);

/// The frames of some trials at one rate and size.
#[derive(Debug)]
pub struct FrameSet {
    /// Videos, two per trial (capture1, capture2), in trial order.
    pub videos: Vec<Video>,
    /// Frame width and height.
    pub size: (u32, u32),
    /// Frame rate.
    pub fps: f64,
}

/// The default cache root: `$M2V_CACHE/frames` or `~/.cache/motion2vec/frames`, one
/// folder per dataset root (named by a hash of its absolute path).
pub fn default_cache_dir(root: &Path) -> PathBuf {
    let base = std::env::var_os("M2V_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/motion2vec")))
        .unwrap_or_else(std::env::temp_dir);
    let abs = std::fs::canonicalize(root).unwrap_or_else(|_| root.to_owned());
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in abs.to_string_lossy().bytes() {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    let name = abs
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    base.join("frames").join(format!("{name}-{h:016x}"))
}

/// The cache file of a trial's camera under `cache_root` at this rate and size.
pub fn cache_path(
    cache_root: &Path,
    trial: &str,
    camera: usize,
    fps: f64,
    size: (u32, u32),
) -> PathBuf {
    cache_root
        .join(format!("{}x{}_{}fps", size.0, size.1, fps))
        .join(format!("{trial}_capture{}.m2vc", camera + 1))
}

/// Opens the cache of one trial's camera, building it when missing. A cache there that
/// is not this trial's camera at this rate, size and format version (derived data, not
/// something a user wrote) is rebuilt, with a warning.
pub fn open_cache(
    ds: &Dataset,
    trial: &str,
    camera: usize,
    fps: f64,
    size: (u32, u32),
    cache_root: &Path,
) -> Result<CacheFile> {
    let t = ds.trial(trial)?;
    let path = cache_path(cache_root, trial, camera, fps, size);
    let camera_name = format!("capture{}", camera + 1);
    if path.is_file() {
        let why = match CacheFile::open(&path) {
            Ok(c) => {
                let h = &c.header;
                if h.trial == trial
                    && h.camera == camera_name
                    && (h.width, h.height) == size
                    && (h.fps - fps).abs() <= 1e-9
                {
                    match c.verify() {
                        Err(e) => e.to_string(),
                        Ok(()) if cache::is_current(h, ds, t, camera, fps, size)? => return Ok(c),
                        Ok(()) => "is stale: the trial's frames, labels or poses changed since it was built"
                            .to_owned(),
                    }
                } else {
                    format!(
                        "holds {} {} at {} fps {}x{}",
                        h.trial, h.camera, h.fps, h.width, h.height
                    )
                }
            }
            Err(e) => e.to_string(),
        };
        log::warn!("{}: {why}; rebuilding it", path.display());
        std::fs::remove_file(&path).map_err(crate::error::io_err(&path))?;
    }
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(crate::error::io_err(dir))?;
    }
    let _ = std::fs::remove_file(path.with_extension("partial"));
    cache::build(ds, t, camera, fps, size, &path)?;
    Ok(CacheFile::open(&path)?)
}

/// How frames are read: rate, size, cache, classes.
#[derive(Debug, Clone, Copy)]
pub struct FrameSpec<'a> {
    /// Frame rate.
    pub fps: f64,
    /// (width, height).
    pub size: (u32, u32),
    /// Root of the frame caches.
    pub cache_root: &'a Path,
    /// The class map labels are indexed by.
    pub classes: &'a ClassMap,
}

impl FrameSet {
    /// The frames of `trials` (both cameras), labels readable for those in `labelled`.
    pub fn open(
        ds: &Dataset,
        trials: &[String],
        labelled: &BTreeSet<String>,
        spec: &FrameSpec<'_>,
        progress: &indicatif::ProgressBar,
    ) -> Result<Self> {
        let FrameSpec {
            fps,
            size,
            cache_root,
            classes,
        } = *spec;
        let mut videos = Vec::new();
        for (ti, trial) in trials.iter().enumerate() {
            for camera in 0..2 {
                progress.set_message(format!("{trial} capture{}", camera + 1));
                let cache = open_cache(ds, trial, camera, fps, size, cache_root)?;
                let truth = cache
                    .header
                    .labels
                    .iter()
                    .enumerate()
                    .map(|(i, g)| {
                        classes.index(*g).ok_or_else(|| {
                            ModelError::TrainingSet(format!(
                                "{trial}: frame {} is {}, which is not one of the model's {} classes",
                                cache.header.source_indices[i],
                                g.code(),
                                classes.len()
                            ))
                        })
                    })
                    .collect::<Result<Vec<_>>>()?;
                videos.push(Video {
                    trial: trial.clone(),
                    trial_index: ti,
                    camera,
                    cache,
                    truth,
                    labelled: labelled.contains(trial),
                    pseudo: None,
                });
                progress.inc(1);
            }
        }
        Ok(Self { videos, size, fps })
    }

    /// Gives unlabelled videos pseudo-labels by trial (both cameras share them).
    pub fn set_pseudo(&mut self, pseudo: &std::collections::BTreeMap<String, Vec<Option<usize>>>) {
        for v in &mut self.videos {
            if !v.labelled {
                v.pseudo = pseudo.get(&v.trial).cloned();
            }
        }
    }

    /// Every frame of every video.
    pub fn all_frames(&self) -> Vec<FrameRef> {
        self.videos
            .iter()
            .enumerate()
            .flat_map(|(v, video)| (0..video.len()).map(move |i| (v, i)))
            .collect()
    }

    /// Number of frames.
    pub fn frame_count(&self) -> usize {
        self.videos.iter().map(Video::len).sum()
    }

    /// The frames `refs` as one `(N, H, W, 3)` u8 tensor.
    pub fn gather(&self, refs: &[FrameRef]) -> Result<Tensor> {
        let (w, h) = self.size;
        let frame = w as usize * h as usize * 3;
        let mut buf = Vec::with_capacity(refs.len() * frame);
        for &(v, i) in refs {
            let video = self.videos.get(v).ok_or_else(|| {
                ModelError::TrainingSet(format!(
                    "video {v} out of range (0..{})",
                    self.videos.len()
                ))
            })?;
            buf.extend_from_slice(video.cache.frame(i)?);
        }
        crate::nets::images_from_rgb8(&buf, refs.len(), w, h)
    }

    /// Time of a frame in its trial, seconds.
    pub fn time_s(&self, r: FrameRef) -> f64 {
        let h = &self.videos[r.0].cache.header;
        h.source_indices[r.1] as f64 / h.source_fps
    }
}
