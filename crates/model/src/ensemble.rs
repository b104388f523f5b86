//! Ensembles of model directories: `m2v train --crossfit K` writes one, `m2v predict`
//! reads it (RESULTS.md, "Cross-fitted embeddings", issue 24).
//!
//! An ensemble directory holds `ensemble.toml` and its members, each a whole model
//! directory of its own (embedding, segmenter, pose) that `m2v predict` and the nodes
//! also take alone. Cross-fitted members: member k's embedding trains on the training
//! trials outside fold k (`data.crossfit = "k/K"`), its biLSTM on every training trial,
//! so the biLSTM also sees embeddings of trials its embedding never saw, as noisy as
//! the test trials'. Predicting, each member embeds the frames and labels them by the
//! policy asked for; the ensemble's label of a frame is the arg max of the members' mean
//! class probabilities ([`average`]). A mean of causal posteriors is causal too, so the
//! online policies keep their look-ahead. Poses and the prediction CSV's `e0..e31` are
//! the first member's.
//!
//! ```
//! use m2v_model::{ensemble::average, policy::FrameLabel};
//!
//! let label = |probs: Vec<f32>| FrameLabel { index: 0, class: 0, confidence: 0.0, probs, future_frames: 32 };
//! // each member alone would say class 0 or class 2; together they say class 1
//! let mean = average(&[vec![label(vec![0.5, 0.4, 0.1])], vec![label(vec![0.1, 0.4, 0.5])]])?;
//! assert_eq!((mean[0].class, mean[0].confidence), (1, 0.4));
//! # Ok::<(), m2v_model::ModelError>(())
//! ```

use crate::error::{ModelError, Result, checkpoint_err as bad, create_new, io_err};
use crate::policy::FrameLabel;
use serde::{Deserialize, Serialize};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The file that makes a directory an ensemble.
pub const ENSEMBLE_TOML: &str = "ensemble.toml";

/// The `ensemble.toml` format this build reads and writes.
pub const FORMAT: u32 = 1;

/// `ensemble.toml`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleToml {
    /// [`FORMAT`].
    pub format: u32,
    /// How the members differ, e.g. `crossfit` (member k's embedding trained outside
    /// fold k).
    pub kind: String,
    /// The member directories, each a name inside the ensemble's directory.
    pub members: Vec<String>,
}

/// Whether `dir` is an ensemble (holds [`ENSEMBLE_TOML`]).
pub fn is_ensemble(dir: &Path) -> bool {
    dir.join(ENSEMBLE_TOML).is_file()
}

/// Reads and checks `dir/ensemble.toml`: its format, at least one member, each a plain
/// name (no separator, not `.` or `..`) of a directory that exists.
pub fn read_ensemble(dir: &Path) -> Result<EnsembleToml> {
    let path = dir.join(ENSEMBLE_TOML);
    let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
    let e: EnsembleToml = toml::from_str(&text).map_err(|err| bad(&path, err.to_string()))?;
    if e.format != FORMAT {
        return Err(bad(
            &path,
            format!("format {} (this build reads {FORMAT})", e.format),
        ));
    }
    if e.members.is_empty() {
        return Err(bad(&path, "members: none"));
    }
    for m in &e.members {
        if m.is_empty() || m == "." || m == ".." || m.contains(['/', '\\']) {
            return Err(bad(
                &path,
                format!(
                    "members: {m:?} is not a directory name inside {}",
                    dir.display()
                ),
            ));
        }
        if !dir.join(m).is_dir() {
            return Err(bad(
                &path,
                format!("members: {m:?}: no directory {}", dir.join(m).display()),
            ));
        }
    }
    Ok(e)
}

/// The member directories of the ensemble in `dir`, in `ensemble.toml`'s order.
pub fn member_dirs(dir: &Path) -> Result<Vec<PathBuf>> {
    Ok(read_ensemble(dir)?
        .members
        .iter()
        .map(|m| dir.join(m))
        .collect())
}

/// Writes `dir/ensemble.toml` (never over an existing one).
pub fn write_ensemble(dir: &Path, e: &EnsembleToml) -> Result<()> {
    let path = dir.join(ENSEMBLE_TOML);
    let text = format!(
        "# Motion2Vec ensemble (m2v model info DIR): m2v predict averages the members' class probabilities\n{}",
        toml::to_string(e).map_err(|err| bad(&path, err.to_string()))?
    );
    create_new(&path)?
        .write_all(text.as_bytes())
        .map_err(io_err(&path))
}

/// The members' labels of the same frames merged: per frame the mean of their class
/// probabilities, its arg max (the first of equal ones) and that mean as the
/// confidence; the look-ahead is the smallest any member used. One member's labels
/// come back as they are.
pub fn average(members: &[Vec<FrameLabel>]) -> Result<Vec<FrameLabel>> {
    let Some((first, rest)) = members.split_first() else {
        return Err(ModelError::Input {
            what: "ensemble".into(),
            expected: "at least one member's labels".into(),
            got: "none".into(),
        });
    };
    if rest.is_empty() {
        return Ok(first.clone());
    }
    for (i, m) in rest.iter().enumerate() {
        if m.len() != first.len() {
            return Err(ModelError::Input {
                what: format!("frames labelled by ensemble member {}", i + 2),
                expected: format!("{} (member 1's)", first.len()),
                got: m.len().to_string(),
            });
        }
    }
    let n = members.len() as f32;
    let mut out = Vec::with_capacity(first.len());
    for (t, l) in first.iter().enumerate() {
        let mut probs = l.probs.clone();
        let mut future_frames = l.future_frames;
        for (i, m) in rest.iter().enumerate() {
            let o = &m[t];
            if o.probs.len() != probs.len() {
                return Err(ModelError::Input {
                    what: format!("classes of ensemble member {} at frame {t}", i + 2),
                    expected: format!("{} (member 1's)", probs.len()),
                    got: o.probs.len().to_string(),
                });
            }
            for (p, q) in probs.iter_mut().zip(&o.probs) {
                *p += q;
            }
            future_frames = future_frames.min(o.future_frames);
        }
        for p in &mut probs {
            *p /= n;
        }
        let (class, confidence) =
            probs
                .iter()
                .copied()
                .enumerate()
                .fold((0, f32::NEG_INFINITY), |best, (c, p)| {
                    if p > best.1 { (c, p) } else { best }
                });
        out.push(FrameLabel {
            index: l.index,
            class,
            confidence,
            probs,
            future_frames,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(probs: &[f32], future_frames: usize) -> FrameLabel {
        FrameLabel {
            index: 0,
            class: 0,
            confidence: 0.0,
            probs: probs.to_vec(),
            future_frames,
        }
    }

    #[test]
    fn the_mean_decides_ties_go_to_the_first_class_and_sizes_must_agree() {
        let a = vec![label(&[0.6, 0.4], 0), label(&[0.2, 0.8], 3)];
        let b = vec![label(&[0.4, 0.6], 0), label(&[0.2, 0.8], 1)];
        let m = average(&[a.clone(), b.clone()]).unwrap();
        assert_eq!((m[0].class, m[0].confidence), (0, 0.5), "a tie: the first");
        assert_eq!((m[1].class, m[1].future_frames), (1, 1));
        assert!((m[1].confidence - 0.8).abs() < 1e-6);
        assert_eq!(average(std::slice::from_ref(&a)).unwrap(), a);
        let e = average(&[a.clone(), b[..1].to_vec()]).unwrap_err();
        assert!(e.to_string().contains("member 2"), "{e}");
        let e = average(&[a, vec![label(&[1.0], 0), label(&[1.0], 0)]]).unwrap_err();
        assert!(
            e.to_string()
                .contains("classes of ensemble member 2 at frame 0"),
            "{e}"
        );
        assert!(average(&[]).is_err());
    }

    #[test]
    fn ensemble_toml_round_trips_and_member_names_stay_inside() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        std::fs::create_dir(d.join("fold-1")).unwrap();
        let e = EnsembleToml {
            format: FORMAT,
            kind: "crossfit".into(),
            members: vec!["fold-1".into()],
        };
        write_ensemble(d, &e).unwrap();
        assert!(is_ensemble(d));
        assert_eq!(read_ensemble(d).unwrap(), e);
        assert!(matches!(
            write_ensemble(d, &e),
            Err(ModelError::Exists { .. })
        ));
        for (members, want) in [
            ("[\"../x\"]", "not a directory name"),
            ("[\"fold-2\"]", "no directory"),
            ("[]", "none"),
        ] {
            std::fs::write(
                d.join(ENSEMBLE_TOML),
                format!("format = 1\nkind = \"crossfit\"\nmembers = {members}\n"),
            )
            .unwrap();
            let err = read_ensemble(d).unwrap_err().to_string();
            assert!(err.contains(want) && err.contains(ENSEMBLE_TOML), "{err}");
        }
    }
}
