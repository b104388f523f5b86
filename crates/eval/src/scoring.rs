//! A directory of prediction CSVs (`<trial>.csv`, as `m2v predict` and
//! `m2v_experiment::seqmodel` write them) scored against a JIGSAWS root's
//! transcriptions at the frames they name (`m2v_eval::score`): accuracy pooled over frames,
//! MS-TCN's edit (0..100, averaged over trials) and F1@{10,25,50} (TP/FP/FN summed over
//! trials), per trial, per class, and pose errors — the evaluation of Motion2Vec's
//! Sec. IV (Tanwani et al., ICRA 2020, arXiv:2006.00545).

use crate::EvalError;
use crate::metrics::EvalPy;
use crate::score::{EvalReport, Predictions, evaluate_as, parse_predictions};
use m2v_data::classes::ClassMap;
use m2v_data::layout::Dataset;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The trials a selection names, or `None` for `present` (whatever CSVs are there):
/// `test` (the paper split's test trials), `validation` (its validation part:
/// `Dataset::validation_split`), `all`, or names separated by commas.
pub fn expected_trials(sel: &str, ds: &Dataset) -> Result<Option<Vec<String>>, EvalError> {
    Ok(match sel {
        "present" => None,
        "test" => Some(ds.paper_split().1),
        "validation" => Some(ds.validation_split(&ds.paper_split().0).1),
        "all" => Some(ds.trials.iter().map(|t| t.name.clone()).collect()),
        names => {
            let v: Vec<String> = names
                .split(',')
                .map(str::trim)
                .filter(|n| !n.is_empty())
                .map(String::from)
                .collect();
            if v.is_empty() {
                return Err(EvalError::File {
                    file: format!("--trials {names:?}"),
                    detail: "no trial named".into(),
                });
            }
            Some(v)
        }
    })
}

/// Scores the CSVs in `pred` of the trials `sel` names (see [`expected_trials`]) against
/// `ds`'s transcriptions. A named trial without a CSV is an error naming it; CSVs of
/// other trials are left out and named in a warning.
pub fn score_selected(pred: &Path, ds: &Dataset, sel: &str) -> Result<EvalReport, EvalError> {
    score_selected_as(pred, ds, sel, EvalPy::Current)
}

/// [`score_selected`] with the F1 segment ends of a given eval.py.
pub fn score_selected_as(
    pred: &Path,
    ds: &Dataset,
    sel: &str,
    ends: EvalPy,
) -> Result<EvalReport, EvalError> {
    let mut csvs: Vec<PathBuf> = std::fs::read_dir(pred)
        .map_err(|source| EvalError::Io {
            path: pred.display().to_string(),
            source,
        })?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .collect();
    csvs.sort();
    if csvs.is_empty() {
        return Err(EvalError::File {
            file: pred.display().to_string(),
            detail: "no .csv predictions".into(),
        });
    }
    if let Some(want) = expected_trials(sel, ds)? {
        let stem = |p: &PathBuf| {
            p.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let have: std::collections::BTreeSet<String> = csvs.iter().map(stem).collect();
        let missing: Vec<&String> = want.iter().filter(|n| !have.contains(*n)).collect();
        if !missing.is_empty() {
            return Err(EvalError::File {
                file: pred.display().to_string(),
                detail: format!(
                    "no predictions of {} of the {} trials --trials {sel} names: {} (nothing scored)",
                    missing.len(),
                    want.len(),
                    missing
                        .iter()
                        .map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
        let (kept, left): (Vec<PathBuf>, Vec<PathBuf>) =
            csvs.into_iter().partition(|p| want.contains(&stem(p)));
        if !left.is_empty() {
            log::warn!(
                "left out (not among --trials {sel}): {}",
                left.iter().map(stem).collect::<Vec<_>>().join(", ")
            );
        }
        csvs = kept;
    }
    let classes = ClassMap::suturing();
    let mut preds: Vec<(String, String, Predictions)> = Vec::new();
    let mut trials = BTreeMap::new();
    for p in &csvs {
        let file = p.display().to_string();
        let text = std::fs::read_to_string(p).map_err(|source| EvalError::Io {
            path: file.clone(),
            source,
        })?;
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let pred = parse_predictions(&text, &file, &classes)?;
        let t = ds.trial(&name).map_err(|e| EvalError::File {
            file: file.clone(),
            detail: format!("the trial it names: {e}"),
        })?;
        let data = ds.load(t)?;
        if data.intervals.is_empty() {
            return Err(EvalError::File {
                file: t.transcription.as_ref().map_or_else(
                    || format!("transcriptions/{name}.txt"),
                    |p| p.display().to_string(),
                ),
                detail: format!(
                    "{} of the trial {name}: it labels no gesture, so {file} cannot be scored",
                    if t.transcription.is_some() {
                        "empty transcription"
                    } else {
                        "no transcription"
                    }
                ),
            });
        }
        trials.insert(name.clone(), data);
        preds.push((name, file, pred));
    }
    evaluate_as(&preds, &trials, ends)
}

/// Scores a directory holding the paper split's test trials.
pub fn score_dir(pred: &Path, ds: &Dataset) -> Result<EvalReport, EvalError> {
    score_selected(pred, ds, "test")
}
