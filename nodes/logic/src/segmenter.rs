//! The segmenter's logic, transport-free (paper Sec. III-B): embeddings in, surgeme
//! labels out, through the step-wise online biLSTM ([`m2v_model::policy::Online`], the
//! code `m2v predict --policy online` runs). A gap in the stamps or a stamp going
//! backwards ends the stream: the frames still waiting for their look-ahead are labelled
//! from the last window, then the state starts over.

use crate::CoreError;
use m2v_model::policy::{FrameLabel, Online};
use m2v_model::segmenter::Segmenter;
use motion2vec_msgs::builtin_interfaces::Time;
use motion2vec_msgs::motion2vec::{Embedding, Segment};
use motion2vec_msgs::std_msgs::Header;
use std::path::Path;

/// A loaded segmenter part and what it needs to know about the model.
#[derive(Debug)]
pub struct SegmenterModel {
    /// The network.
    pub seg: Segmenter,
    /// `(gesture code, surgeme)` per class index.
    pub classes: Vec<(String, String)>,
    /// The embedding model id the segmenter was trained on (what the embedder writes).
    pub embed_model_id: String,
}

impl SegmenterModel {
    /// Loads the segmenter part of `dir`; a model without one is refused.
    pub fn load(dir: &Path) -> Result<Self, CoreError> {
        let model_err = |detail: String| CoreError::Model {
            dir: dir.display().to_string(),
            detail,
        };
        let (model, seg) = m2v_model::checkpoint::load_segmenter(dir, m2v_model::device())
            .map_err(|e| model_err(e.to_string()))?;
        let classes = model
            .class_map(&dir.join(m2v_model::checkpoint::MODEL_TOML))
            .map_err(|e| model_err(e.to_string()))?;
        if seg.spec.input_dim != model.embed.net.embedding_dim {
            return Err(model_err(format!(
                "the segmenter takes {}-D input but the embedding is {}-D",
                seg.spec.input_dim, model.embed.net.embedding_dim
            )));
        }
        if seg.spec.classes as usize != classes.gestures.len() {
            return Err(model_err(format!(
                "the segmenter has {} classes, the class map {}",
                seg.spec.classes,
                classes.gestures.len()
            )));
        }
        Ok(Self {
            classes: classes
                .gestures
                .iter()
                .map(|g| (g.code().to_owned(), g.surgeme().to_owned()))
                .collect(),
            embed_model_id: crate::embedder::embed_model_id(&model),
            seg,
        })
    }
}

/// Why an embedding was dropped; [`EmbeddingFault::cause`] is the counter's key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EmbeddingFault {
    /// Wrong length or non-finite values.
    #[error("vector of {got} values (want {want} finite values)")]
    Vector {
        /// Expected length.
        want: usize,
        /// Got.
        got: usize,
    },
    /// Produced by another embedding model.
    #[error("model_id {got:?}, but the segmenter was trained on {want:?}")]
    Model {
        /// This model's id.
        want: String,
        /// The message's.
        got: String,
    },
}

impl EmbeddingFault {
    /// The counter key.
    pub fn cause(&self) -> &'static str {
        match self {
            Self::Vector { .. } => "malformed embedding vector",
            Self::Model { .. } => "embedding from another model",
        }
    }
}

/// What one push gave.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Pushed {
    /// Labels now due, oldest first.
    pub segments: Vec<Segment>,
    /// Whether the stream was restarted before this embedding (a gap or a stamp going backwards).
    pub reset: Option<String>,
}

/// The online segmenter over a message stream.
#[derive(Debug)]
pub struct SegmentCore<'a> {
    model: &'a SegmenterModel,
    online: Online<'a>,
    frames: Vec<(u64, u64, String)>,
    last_stamp_ns: Option<u64>,
    max_gap_ns: u64,
    check_model_id: bool,
    resets: u64,
}

impl<'a> SegmentCore<'a> {
    /// A segmenter with `look_ahead` frames (0 = causal) that restarts after a stamp gap
    /// over `max_gap_s`.
    pub fn new(
        model: &'a SegmenterModel,
        look_ahead: usize,
        max_gap_s: f64,
        check_model_id: bool,
    ) -> Result<Self, CoreError> {
        Ok(Self {
            online: Online::new(&model.seg, look_ahead)?,
            model,
            frames: Vec::new(),
            last_stamp_ns: None,
            max_gap_ns: (max_gap_s * 1e9) as u64,
            check_model_id,
            resets: 0,
        })
    }

    /// The look-ahead.
    pub fn look_ahead(&self) -> usize {
        self.online.look_ahead()
    }

    /// Streams restarted so far.
    pub fn resets(&self) -> u64 {
        self.resets
    }

    /// Frames waiting for their label.
    pub fn waiting(&self) -> usize {
        self.frames.len().saturating_sub(self.emitted())
    }

    fn emitted(&self) -> usize {
        self.online.emitted().min(self.frames.len())
    }

    fn segment(&self, l: &FrameLabel) -> Segment {
        let (stamp_ns, frame_index, frame_id) =
            self.frames
                .get(l.index)
                .cloned()
                .unwrap_or((0, l.index as u64, String::new()));
        let (code, surgeme) = self
            .model
            .classes
            .get(l.class)
            .cloned()
            .unwrap_or_else(|| (format!("class{}", l.class), String::new()));
        Segment {
            header: Header {
                stamp: Time::from_nanos(stamp_ns),
                frame_id,
            },
            frame_index,
            label_index: l.class as i32,
            surgeme,
            gesture: code,
            confidence: l.confidence,
            probabilities: l.probs.clone(),
            future_frames: l.future_frames as u32,
        }
    }

    /// Checks an embedding without changing the state.
    pub fn check(&self, e: &Embedding) -> Result<(), EmbeddingFault> {
        let want = self.model.seg.spec.input_dim as usize;
        if e.vector.len() != want || e.vector.iter().any(|x| !x.is_finite()) {
            return Err(EmbeddingFault::Vector {
                want,
                got: e.vector.len(),
            });
        }
        if self.check_model_id && e.model_id != self.model.embed_model_id {
            return Err(EmbeddingFault::Model {
                want: self.model.embed_model_id.clone(),
                got: e.model_id.clone(),
            });
        }
        Ok(())
    }

    /// Adds the next embedding; returns the labels now due. A malformed embedding is an
    /// error and leaves the state as it was.
    pub fn push(&mut self, e: &Embedding) -> Result<Pushed, CoreError> {
        self.check(e).map_err(|f| CoreError::Input {
            what: "embedding".into(),
            detail: f.to_string(),
        })?;
        let stamp = e.header.stamp.to_nanos();
        let mut out = Pushed::default();
        if let Some(last) = self.last_stamp_ns {
            let why = if stamp <= last {
                Some(format!("stamp went backwards ({stamp} ns after {last} ns)"))
            } else if stamp - last > self.max_gap_ns {
                Some(format!(
                    "gap of {:.3} s in the stamps",
                    (stamp - last) as f64 / 1e9
                ))
            } else {
                None
            };
            if let Some(why) = why {
                out.segments = self.flush()?;
                out.reset = Some(why);
            }
        }
        self.frames
            .push((stamp, e.frame_index, e.header.frame_id.clone()));
        self.last_stamp_ns = Some(stamp);
        if let Some(l) = self.online.push(&e.vector)? {
            out.segments.push(self.segment(&l));
        }
        Ok(out)
    }

    /// Ends the stream: labels the frames still waiting (from the last window) and starts over.
    pub fn flush(&mut self) -> Result<Vec<Segment>, CoreError> {
        let out = self.flush_pending()?;
        if !self.frames.is_empty() {
            self.resets += 1;
        }
        self.online.reset();
        self.frames.clear();
        self.last_stamp_ns = None;
        Ok(out)
    }

    /// Labels the frames still waiting for their look-ahead from the last window, without
    /// ending the stream (the node's idle flush: if the stream goes on, the next frames are
    /// labelled as usual and none twice).
    pub fn flush_pending(&mut self) -> Result<Vec<Segment>, CoreError> {
        let rest = self.online.finish()?;
        Ok(rest.iter().map(|l| self.segment(l)).collect())
    }

    /// Changes the look-ahead: the stream is flushed first (its labels returned). A
    /// look-ahead the model cannot take is refused before anything changes.
    pub fn set_look_ahead(&mut self, look_ahead: usize) -> Result<Vec<Segment>, CoreError> {
        let next = Online::new(&self.model.seg, look_ahead)?;
        let out = self.flush()?;
        self.online = next;
        Ok(out)
    }
}
