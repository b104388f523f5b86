//! `m2v embed`: the embedding of every frame of some trials at the model's rate, as
//! `OUT/<trial>.npy` (`float32`, rows = frames, columns = dimensions) beside
//! `OUT/<trial>_frames.npy` (`int64`, the 0-based source frame at the video's rate of
//! each row) and `OUT/embed.json` (model id, camera policy, rate, trials). This is
//! the input of the evaluation's KNN, HMM and CRF columns.

pub use crate::camera::{CameraPolicy, fuse};
use crate::checkpoint;
use crate::config::BadValue;
use crate::data::FrameRef;
use crate::data::{FrameSet, FrameSpec, default_cache_dir};
use crate::device;
pub use crate::embed_dir::EmbedIndex;
use crate::error::{ModelError, Result};
use crate::nets::EmbeddingNet;
use m2v_data::layout::Dataset;
use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use tch::{Device, Tensor};

/// Which trials to embed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TrialSelection {
    /// The test trials of the model's training split.
    Test,
    /// The validation part of the model's training split (docs/contracts.md, "Splits").
    Validation,
    /// Every trial of the root.
    All,
    /// These trials.
    Names(Vec<String>),
}

impl std::str::FromStr for TrialSelection {
    type Err = BadValue;
    fn from_str(s: &str) -> std::result::Result<Self, BadValue> {
        Ok(match s {
            "test" => Self::Test,
            "validation" => Self::Validation,
            "all" => Self::All,
            _ => {
                let v: Vec<String> = s
                    .split(',')
                    .map(str::trim)
                    .filter(|x| !x.is_empty())
                    .map(str::to_owned)
                    .collect();
                if v.is_empty() {
                    return Err(BadValue::new(
                        s,
                        "expected test, validation, all or trial names separated by commas",
                    ));
                }
                Self::Names(v)
            }
        })
    }
}

/// What to embed.
#[derive(Debug, Clone)]
pub struct EmbedRequest {
    /// The model directory.
    pub model: PathBuf,
    /// The JIGSAWS-layout root.
    pub root: PathBuf,
    /// Which trials.
    pub trials: TrialSelection,
    /// The output directory.
    pub out: PathBuf,
    /// Camera policy.
    pub camera: CameraPolicy,
    /// Frame cache root (default: [`default_cache_dir`]).
    pub cache_dir: Option<PathBuf>,
    /// Show a progress bar.
    pub progress: bool,
}

/// Resolves the trial names of a selection for a model trained as `training` records.
pub fn resolve_trials(
    ds: &Dataset,
    sel: &TrialSelection,
    training: &crate::checkpoint::TrainingInfo,
) -> Result<Vec<String>> {
    // the model's own test trials or validation part (model.toml [training]), as documented
    let recorded = |names: &[String], key: &str| -> Result<Vec<String>> {
        if names.is_empty() {
            return Err(ModelError::Config {
                file: format!("model.toml [training] {key}"),
                detail: "empty: name the trials with --trials".into(),
            });
        }
        for n in names {
            ds.trial(n)?;
        }
        Ok(names.to_vec())
    };
    Ok(match sel {
        TrialSelection::All => ds.trials.iter().map(|t| t.name.clone()).collect(),
        TrialSelection::Test => recorded(&training.test_trials, "test_trials")?,
        TrialSelection::Validation => recorded(&training.validation_trials, "validation_trials")?,
        TrialSelection::Names(v) => {
            let mut seen = BTreeSet::new();
            if let Some(d) = v.iter().find(|n| !seen.insert(n.as_str())) {
                return Err(ModelError::Config {
                    file: "--trials".into(),
                    detail: format!("{d} is named twice (nothing was written)"),
                });
            }
            for n in v {
                ds.trial(n)?;
            }
            v.clone()
        }
    })
}

/// Embeds one trial with a loaded network: (rows `(N, D)` on the CPU, source frames).
pub fn embed_trial(
    net: &EmbeddingNet,
    set: &FrameSet,
    trial_index: usize,
    camera: CameraPolicy,
) -> Result<(Tensor, Vec<i64>)> {
    let vids: Vec<usize> = (0..set.videos.len())
        .filter(|&v| set.videos[v].trial_index == trial_index)
        .collect();
    let [l, r] = vids[..] else {
        return Err(ModelError::TrainingSet(format!(
            "trial {trial_index}: expected two cameras"
        )));
    };
    let n = set.videos[l].len().min(set.videos[r].len());
    let frames = |v: usize| -> Vec<(usize, usize)> { (0..n).map(|i| (v, i)).collect() };
    let left = match camera {
        CameraPolicy::Right => None,
        _ => Some(embed_frames(net, set, &frames(l), 64)?),
    };
    let right = match camera {
        CameraPolicy::Left => None,
        _ => Some(embed_frames(net, set, &frames(r), 64)?),
    };
    let e = match (left, right) {
        (Some(a), Some(b)) => fuse(&a, &b, camera)?,
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => unreachable_none()?,
    };
    let src = set.videos[l].cache.header.source_indices[..n]
        .iter()
        .map(|&s| s as i64)
        .collect();
    Ok((e, src))
}

fn unreachable_none() -> Result<Tensor> {
    Err(ModelError::TrainingSet("no camera selected".into()))
}

/// Embeds the selected trials into `req.out`; never overwrites a file there.
pub fn embed_trials(req: &EmbedRequest) -> Result<EmbedIndex> {
    let (m, net) = checkpoint::load_embedding(&req.model, device())?;
    let ds = Dataset::open(&req.root, "Suturing")?;
    let names = resolve_trials(&ds, &req.trials, &m.training)?;
    let dir = crate::embed_dir::EmbedDir::new(&req.out);
    dir.create_for(&names)?;
    let classes = m.class_map(&req.model.join(checkpoint::MODEL_TOML))?;
    let size = (m.embed.net.input_width, m.embed.net.input_height);
    let cache_root = req
        .cache_dir
        .clone()
        .unwrap_or_else(|| default_cache_dir(&req.root));
    let pb = if req.progress {
        indicatif::ProgressBar::new(names.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut index = EmbedIndex {
        model_id: m.id.clone(),
        camera: req.camera,
        fps: m.fps,
        dim: m.embed.net.embedding_dim,
        trials: BTreeMap::new(),
    };
    for name in &names {
        pb.set_message(name.clone());
        let one = [name.clone()];
        let hidden = indicatif::ProgressBar::hidden();
        let spec = FrameSpec {
            fps: m.fps,
            size,
            cache_root: &cache_root,
            classes: &classes,
        };
        let set = FrameSet::open(&ds, &one, &BTreeSet::new(), &spec, &hidden)?;
        let (e, src) = embed_trial(&net, &set, 0, req.camera)?;
        let (rows, cols) = e.size2()?;
        let data = Vec::<f32>::try_from(e.f_flatten(0, -1)?)?;
        dir.write_trial(name, rows as usize, cols as usize, &data, &src)?;
        index.trials.insert(name.clone(), rows as usize);
        pb.inc(1);
    }
    pb.finish_and_clear();
    dir.write_index(&index)?;
    Ok(index)
}

/// Embeds frames of a set in evaluation mode, `chunk` at a time: `(N, D)` on the CPU.
pub fn embed_frames(
    net: &EmbeddingNet,
    set: &FrameSet,
    refs: &[FrameRef],
    chunk: usize,
) -> Result<Tensor> {
    let mut parts = Vec::new();
    for c in refs.chunks(chunk.max(1)) {
        let imgs = set.gather(c)?;
        parts.push(net.embed_images(&imgs)?.f_to_device(Device::Cpu)?);
    }
    if parts.is_empty() {
        return Ok(Tensor::f_zeros(
            [0, net.spec.embedding_dim],
            (tch::Kind::Float, Device::Cpu),
        )?);
    }
    Ok(Tensor::f_cat(&parts, 0)?)
}
