//! `m2v predict`: per-frame surgeme labels, class probabilities, decoded poses and
//! embeddings of a trial or a stereo stream, as one CSV per trial
//! (`PRED/<trial>.csv`). The columns, in order:
//! `frame` (0-based source frame at the video's rate), `time_s`, `gesture` (G1..G11 or
//! IDLE), `surgeme`, `confidence`, `p_<class>` in the class map's order,
//! `psm{1,2}_{x,y,z,qx,qy,qz,qw,jaw}` (metres, the kinematics files' frame), `e0..e31`.
//! Labels come from [`crate::policy`], the same code the segmenter node runs; an
//! ensemble's ([`crate::ensemble`]) from the mean of its members' probabilities.

use crate::checkpoint::{self, ModelToml, PoseModels};
use crate::embed::{CameraPolicy, fuse};
use crate::error::{ModelError, Result};
use crate::nets::EmbeddingNet;
use crate::policy::{FrameLabel, label_offline, label_online};
use crate::segmenter::Segmenter;
use m2v_data::classes::ClassMap;
use std::path::Path;
use tch::Tensor;

/// How labels are chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// The paper's: the window centred on each frame.
    Offline,
    /// Online with a look-ahead of `L` frames (0 = causal).
    Online(usize),
}

/// A stereo pair of packed rgb8 frames (left, right) and their size (width, height).
pub type StereoFrame<'a> = ([&'a [u8]; 2], (u32, u32));

/// One model's networks: an embedding and the segmenter trained on it.
#[derive(Debug)]
pub struct Member {
    /// The embedding network.
    pub net: EmbeddingNet,
    /// The segmenter.
    pub seg: Segmenter,
}

/// A loaded model for prediction: one model directory, or the members of an ensemble
/// ([`crate::ensemble`]), whose class probabilities are averaged.
#[derive(Debug)]
pub struct Predictor {
    /// `model.toml` (the first member's, for an ensemble).
    pub model: ModelToml,
    /// The class map.
    pub classes: ClassMap,
    /// The networks: one, or each member's.
    pub members: Vec<Member>,
    /// The pose networks (the first member's), unless left out.
    pub pose: Option<PoseModels>,
}

impl Predictor {
    /// Loads embedding, segmenter and (unless `with_pose` is false) pose parts of the
    /// model directory `dir`, or of each member of the ensemble in `dir`. Members must
    /// agree on what a frame is: classes, frame rate, input size and test trials.
    pub fn load(dir: &Path, with_pose: bool) -> Result<Self> {
        let device = crate::device();
        let dirs = if crate::ensemble::is_ensemble(dir) {
            crate::ensemble::member_dirs(dir)?
        } else {
            vec![dir.to_path_buf()]
        };
        let load = |d: &Path| -> Result<(ModelToml, ClassMap, Member)> {
            let (model, net) = checkpoint::load_embedding(d, device)?;
            let (_, seg) = checkpoint::load_segmenter(d, device)?;
            let classes = model.class_map(&d.join(checkpoint::MODEL_TOML))?;
            Ok((model, classes, Member { net, seg }))
        };
        // read_ensemble refuses an ensemble without members
        let (first_dir, rest) = dirs
            .split_first()
            .ok_or_else(|| crate::error::checkpoint_err(dir, "no members"))?;
        let (model, classes, first) = load(first_dir)?;
        let pose = if with_pose {
            Some(checkpoint::load_pose(first_dir, device)?.1)
        } else {
            None
        };
        let input = (first.net.spec.input_width, first.net.spec.input_height);
        let mut members = Vec::with_capacity(dirs.len());
        members.push(first);
        for d in rest {
            let (m, c, member) = load(d)?;
            let differs = if c.gestures != classes.gestures {
                Some("classes")
            } else if m.fps != model.fps {
                Some("fps")
            } else if (member.net.spec.input_width, member.net.spec.input_height) != input {
                Some("input size")
            } else if m.training.test_trials != model.training.test_trials {
                Some("test trials")
            } else {
                None
            };
            if let Some(what) = differs {
                return Err(crate::error::checkpoint_err(
                    d,
                    format!(
                        "its {what} differ from the first member's ({}): the members of an ensemble must label the same frames",
                        first_dir.display()
                    ),
                ));
            }
            members.push(member);
        }
        Ok(Self {
            model,
            classes,
            members,
            pose,
        })
    }

    /// The input size (width, height) every member's embedding takes.
    pub fn input_size(&self) -> (u32, u32) {
        let spec = &self.members[0].net.spec;
        (spec.input_width, spec.input_height)
    }

    /// Each member's embeddings of stereo pairs of rgb8 frames of any size:
    /// [`embed_stereo`] with its net.
    pub fn embed_pairs(
        &self,
        pairs: &[StereoFrame<'_>],
        camera: CameraPolicy,
    ) -> Result<Vec<Tensor>> {
        self.members
            .iter()
            .map(|m| embed_stereo(&m.net, pairs, camera))
            .collect()
    }

    /// Labels a sequence by `policy`: each member its own embeddings (`embs`, in the
    /// members' order), the ensemble by the mean of their probabilities
    /// ([`crate::ensemble::average`]; one member's labels as they are).
    pub fn label(&self, embs: &[Tensor], policy: Policy) -> Result<Vec<FrameLabel>> {
        if embs.len() != self.members.len() {
            return Err(ModelError::Input {
                what: "embeddings to label".into(),
                expected: format!("one sequence per member ({})", self.members.len()),
                got: embs.len().to_string(),
            });
        }
        let per: Vec<Vec<FrameLabel>> = self
            .members
            .iter()
            .zip(embs)
            .map(|(m, emb)| match policy {
                Policy::Offline => label_offline(&m.seg, emb),
                Policy::Online(l) => label_online(&m.seg, emb, l),
            })
            .collect::<Result<_>>()?;
        crate::ensemble::average(&per)
    }

    /// Decoded poses `[arm][x y z qx qy qz qw jaw]` of embeddings (the first member's),
    /// by the network of `surgeon` (or the all-surgeon one).
    pub fn poses(&self, emb: &Tensor, surgeon: Option<char>) -> Result<Option<Vec<[[f64; 8]; 2]>>> {
        let Some(p) = &self.pose else { return Ok(None) };
        let net = surgeon
            .and_then(|u| p.nets.get(&u.to_string()))
            .or_else(|| p.nets.get("all"))
            .or_else(|| p.nets.values().next())
            .ok_or_else(|| ModelError::Checkpoint {
                path: "pose".into(),
                detail: "no pose network".into(),
            })?;
        Ok(Some(crate::pose::decode(net, &p.scale, emb)?))
    }
}

/// Embeds stereo pairs of rgb8 frames of any size (resized with
/// `m2v_data::image::resize_rgb8` to the net's input, as the frame caches are) and
/// fuses the cameras by `camera`: `(N, D)` on the CPU.
///
/// Each pair is one forward pass of its two views, whatever the number of pairs: a
/// convolution's last bits depend on the batch size, so a pair embeds to the same bits
/// whether it comes alone (the embedder node keeping up), in a backlog batch (the node
/// behind) or in a whole bag (`m2v predict --bag`), and the labels agree exactly.
pub fn embed_stereo(
    net: &EmbeddingNet,
    pairs: &[StereoFrame<'_>],
    camera: CameraPolicy,
) -> Result<Tensor> {
    let (w, h) = (net.spec.input_width, net.spec.input_height);
    if pairs.is_empty() {
        return Err(ModelError::Input {
            what: "stereo stream".into(),
            expected: "at least one stereo pair".into(),
            got: "none".into(),
        });
    }
    let mut views: [Vec<Tensor>; 2] = [Vec::new(), Vec::new()];
    let mut buf = Vec::with_capacity(2 * (w * h * 3) as usize);
    for (frames, (sw, sh)) in pairs {
        buf.clear();
        for frame in frames {
            let r = m2v_data::image::resize_rgb8(frame, *sw, *sh, w, h).map_err(|detail| {
                ModelError::Input {
                    what: "image".into(),
                    expected: "rgb8".into(),
                    got: detail,
                }
            })?;
            buf.extend_from_slice(&r);
        }
        let imgs = crate::nets::images_from_rgb8(&buf, 2, w, h)?;
        let e = net.embed_images(&imgs)?.f_to_device(tch::Device::Cpu)?;
        views[0].push(e.f_narrow(0, 0, 1)?);
        views[1].push(e.f_narrow(0, 1, 1)?);
    }
    let [l, r] = views;
    fuse(&Tensor::f_cat(&l, 0)?, &Tensor::f_cat(&r, 0)?, camera)
}

/// The header of the prediction CSV (`m2v_eval::csv` owns the layout).
pub fn csv_header(classes: &ClassMap, dim: i64) -> String {
    m2v_eval::csv::header(classes, usize::try_from(dim).unwrap_or(0))
}

/// Writes `PRED/<name>.csv` (never overwriting).
pub fn write_csv(
    path: &Path,
    classes: &ClassMap,
    frames: &[usize],
    source_fps: f64,
    labels: &[FrameLabel],
    poses: Option<&[[[f64; 8]; 2]]>,
    emb: &Tensor,
) -> Result<()> {
    let (n, d) = emb.size2()?;
    if labels.len() != n as usize || frames.len() != n as usize {
        return Err(ModelError::Input {
            what: "prediction rows".into(),
            expected: format!("{n}"),
            got: format!("{} labels, {} frames", labels.len(), frames.len()),
        });
    }
    let e = Vec::<f32>::try_from(emb.f_flatten(0, -1)?)?;
    let d = d as usize;
    let mut csv = m2v_eval::csv::PredictionCsv::create_full(path, classes, source_fps, d)?;
    for (i, l) in labels.iter().enumerate() {
        csv.write(&m2v_eval::csv::Row {
            frame: frames[i],
            gesture: classes.gestures[l.class],
            confidence: f64::from(l.confidence),
            probabilities: &l.probs,
            pose: poses.map(|ps| &ps[i]),
            embedding: &e[i * d..(i + 1) * d],
        })?;
    }
    csv.finish()?;
    Ok(())
}

impl Predictor {
    /// Predicts one trial of `ds` from its frame caches (built under `cache_root` on first
    /// use) into a new CSV at `csv` (`m2v predict --root`); returns the rows written.
    pub fn predict_trial(
        &self,
        ds: &m2v_data::layout::Dataset,
        name: &str,
        cache_root: &Path,
        policy: Policy,
        camera: CameraPolicy,
        csv: &Path,
    ) -> Result<usize> {
        let spec = crate::data::FrameSpec {
            fps: self.model.fps,
            size: self.input_size(),
            cache_root,
            classes: &self.classes,
        };
        let set = crate::data::FrameSet::open(
            ds,
            &[name.to_owned()],
            &std::collections::BTreeSet::new(),
            &spec,
            &indicatif::ProgressBar::hidden(),
        )?;
        let mut embs = Vec::with_capacity(self.members.len());
        let mut src = Vec::new();
        for m in &self.members {
            let (emb, s) = crate::embed::embed_trial(&m.net, &set, 0, camera)?;
            embs.push(emb);
            src = s;
        }
        let labels = self.label(&embs, policy)?;
        let emb = &embs[0];
        let poses = self.poses(emb, Some(ds.trial(name)?.user))?;
        let frames: Vec<usize> = src.iter().map(|&s| s as usize).collect();
        let fps = set.videos[0].cache.header.source_fps;
        write_csv(
            csv,
            &self.classes,
            &frames,
            fps,
            &labels,
            poses.as_deref(),
            emb,
        )?;
        Ok(frames.len())
    }

    /// Refuses a surgeon without a pose network of its own in this model.
    pub fn check_surgeon(&self, surgeon: char) -> Result<()> {
        let Some(p) = &self.pose else {
            return Err(ModelError::Input {
                what: format!("--surgeon {surgeon}"),
                expected: "a model with a pose part".into(),
                got: "none (m2v train --stage pose)".into(),
            });
        };
        if p.nets.contains_key(&surgeon.to_string()) {
            return Ok(());
        }
        Err(ModelError::Input {
            what: format!("--surgeon {surgeon}"),
            expected: "a surgeon with a pose network of its own".into(),
            got: format!(
                "networks for {}",
                p.nets.keys().cloned().collect::<Vec<_>>().join(" ")
            ),
        })
    }

    /// Predicts stereo pairs stamped `stamps_ns` (`m2v predict --bag`) into a new CSV at
    /// `csv`, the `frame` column the stamp times `source_fps`; returns the rows written.
    #[allow(clippy::too_many_arguments)]
    pub fn predict_pairs(
        &self,
        pairs: &[StereoFrame<'_>],
        stamps_ns: &[u64],
        source_fps: f64,
        camera: CameraPolicy,
        policy: Policy,
        surgeon: Option<char>,
        csv: &Path,
    ) -> Result<usize> {
        let frames: Vec<usize> = stamps_ns
            .iter()
            .map(|&s| (s as f64 * source_fps / 1e9).round() as usize)
            .collect();
        if let Some(i) = (1..frames.len()).find(|&i| frames[i] <= frames[i - 1]) {
            return Err(ModelError::Input {
                what: format!("--source-fps {source_fps}"),
                expected: "one source frame per stereo pair (stamps x fps increasing)".into(),
                got: format!(
                    "pairs {} and {} (stamps {} and {} ns) both at frame {}: the bag's stamps are finer than 1/{source_fps} s",
                    i - 1,
                    i,
                    stamps_ns[i - 1],
                    stamps_ns[i],
                    frames[i]
                ),
            });
        }
        let embs = self.embed_pairs(pairs, camera)?;
        let labels = self.label(&embs, policy)?;
        let emb = &embs[0];
        let poses = self.poses(emb, surgeon)?;
        write_csv(
            csv,
            &self.classes,
            &frames,
            source_fps,
            &labels,
            poses.as_deref(),
            emb,
        )?;
        Ok(frames.len())
    }
}
