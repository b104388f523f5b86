//! The JIGSAWS directory layout: finding trials, loading one, the splits.
//!
//! ```text
//! ROOT/Suturing/video/Suturing_B001_capture{1,2}.avi
//! ROOT/Suturing/kinematics/AllGestures/Suturing_B001.txt
//! ROOT/Suturing/transcriptions/Suturing_B001.txt
//! ROOT/Suturing/meta_file_Suturing.txt
//! ROOT/Experimental_setup/Suturing/{Balanced,unBalanced}/GestureClassification/
//!      {SuperTrialOut,UserOut}/{k}_Out/itr_1/{Train,Test}.txt
//! ```

use crate::classes::Gesture;
use crate::formats::{self, Interval, KINEMATICS_COLUMNS, MetaEntry};
use crate::{DataError, io_err};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The files of one trial.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TrialFiles {
    /// e.g. `Suturing_B001`.
    pub name: String,
    /// Surgeon letter, `B`..`I`.
    pub user: char,
    /// Trial number, 1..5.
    pub number: u32,
    /// Kinematics file.
    pub kinematics: PathBuf,
    /// Transcription, when the trial has one.
    pub transcription: Option<PathBuf>,
    /// capture1 (left) and capture2 (right).
    pub video: [PathBuf; 2],
}

/// A loaded trial: kinematics rows and per-row labels.
#[derive(Debug, Clone)]
pub struct TrialData {
    /// The files.
    pub files: TrialFiles,
    /// Kinematics, one row per 30 Hz frame.
    pub kinematics: Vec<[f64; KINEMATICS_COLUMNS]>,
    /// Transcribed intervals.
    pub intervals: Vec<Interval>,
    /// Label of every kinematics row (IDLE outside the intervals).
    pub labels: Vec<Gesture>,
}

/// A JIGSAWS task directory.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// The dataset root (parent of the task directory).
    pub root: PathBuf,
    /// The task: `Suturing`, `Needle_Passing` or `Knot_Tying`.
    pub task: String,
    /// Trials with a kinematics file, sorted by name.
    pub trials: Vec<TrialFiles>,
    /// The meta file's entries (empty when it is absent).
    pub meta: Vec<MetaEntry>,
    /// Trials of the meta file that have no kinematics file.
    pub missing: Vec<String>,
}

/// The rate of JIGSAWS' kinematics rows and video frames (Hz): frame `n` of a trial is
/// kinematics row `n`, at `n / SOURCE_FPS` seconds.
pub const SOURCE_FPS: f64 = 30.0;

/// Trials known to be unusable: Suturing_H002 lacks a skill label and has corrupt raw labels.
pub const CORRUPT_TRIALS: &[&str] = &["Suturing_H002"];

/// Parses `Suturing_B001` into (user, number).
pub fn parse_trial_name(name: &str, task: &str) -> Option<(char, u32)> {
    let rest = name.strip_prefix(task)?.strip_prefix('_')?;
    let mut c = rest.chars();
    let user = c.next().filter(char::is_ascii_uppercase)?;
    let num: String = c.collect();
    if num.len() != 3 {
        return None;
    }
    Some((user, num.parse().ok()?))
}

fn read(path: &Path) -> Result<String, DataError> {
    let bytes = std::fs::read(path).map_err(io_err(path))?;
    String::from_utf8(bytes).map_err(|e| DataError::Layout {
        path: path.display().to_string(),
        detail: format!("not UTF-8 text: {e}"),
    })
}

/// Names the transcriptions whose trial has no kinematics file (so it is not a trial here).
fn warn_without_kinematics(dir: &Path, task: &str, trials: &[TrialFiles]) {
    let Ok(entries) = std::fs::read_dir(dir.join("transcriptions")) else {
        return;
    };
    for e in entries.filter_map(Result::ok) {
        let path = e.path();
        let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        if path.extension().is_some_and(|x| x == "txt")
            && parse_trial_name(stem, task).is_some()
            && !trials.iter().any(|t| t.name == stem)
        {
            log::warn!(
                "{}: no kinematics/AllGestures/{stem}.txt beside it: {stem} is not a trial here",
                path.display()
            );
        }
    }
}

impl Dataset {
    /// Opens `root/<task>` (or `root` itself if it is the task directory).
    pub fn open(root: &Path, task: &str) -> Result<Self, DataError> {
        let (root, dir) = if root.join(task).is_dir() {
            (root.to_owned(), root.join(task))
        } else if root.file_name().is_some_and(|n| n == task) {
            (
                root.parent().map(Path::to_owned).unwrap_or_default(),
                root.to_owned(),
            )
        } else {
            return Err(DataError::Layout {
                path: root.display().to_string(),
                detail: format!("no {task}/ directory here"),
            });
        };
        let kin_dir = dir.join("kinematics/AllGestures");
        let entries = std::fs::read_dir(&kin_dir).map_err(io_err(&kin_dir))?;
        let mut trials = Vec::new();
        for e in entries {
            let path = e.map_err(io_err(&kin_dir))?.path();
            let Some(stem) = path.file_stem().and_then(|s| s.to_str()).map(str::to_owned) else {
                continue;
            };
            if path.extension().is_none_or(|x| x != "txt") {
                continue;
            }
            let Some((user, number)) = parse_trial_name(&stem, task) else {
                log::warn!("{}: not a {task} trial name, ignored", path.display());
                continue;
            };
            if !path.is_file() {
                return Err(DataError::Layout {
                    path: path.display().to_string(),
                    detail: "not a file: the kinematics of a trial is a text file".into(),
                });
            }
            let tr = dir.join("transcriptions").join(format!("{stem}.txt"));
            if tr.exists() && !tr.is_file() {
                return Err(DataError::Layout {
                    path: tr.display().to_string(),
                    detail: "not a file: the transcription of a trial is a text file".into(),
                });
            }
            trials.push(TrialFiles {
                name: stem.clone(),
                user,
                number,
                kinematics: path,
                transcription: tr.is_file().then_some(tr),
                video: [1, 2].map(|c| dir.join("video").join(format!("{stem}_capture{c}.avi"))),
            });
        }
        trials.sort_by(|a, b| a.name.cmp(&b.name));
        warn_without_kinematics(&dir, task, &trials);
        let meta_path = dir.join(format!("meta_file_{task}.txt"));
        let meta = if meta_path.is_file() {
            formats::parse_meta(&read(&meta_path)?, &meta_path.display().to_string())?
        } else {
            Vec::new()
        };
        let missing = meta
            .iter()
            .filter(|m| !trials.iter().any(|t| t.name == m.trial))
            .map(|m| m.trial.clone())
            .collect();
        Ok(Self {
            root,
            task: task.to_owned(),
            trials,
            meta,
            missing,
        })
    }

    /// The task directory.
    pub fn task_dir(&self) -> PathBuf {
        self.root.join(&self.task)
    }

    /// The trial of this name.
    pub fn trial(&self, name: &str) -> Result<&TrialFiles, DataError> {
        self.trials
            .iter()
            .find(|t| t.name == name)
            .ok_or_else(|| DataError::Layout {
                path: self.task_dir().display().to_string(),
                detail: format!("no trial {name} (kinematics/AllGestures/{name}.txt is missing)"),
            })
    }

    /// Loads a trial's kinematics and labels. A trial without transcription is all IDLE (warned).
    pub fn load(&self, t: &TrialFiles) -> Result<TrialData, DataError> {
        let kinematics =
            formats::parse_kinematics(&read(&t.kinematics)?, &t.kinematics.display().to_string())?;
        let intervals = match &t.transcription {
            Some(p) => {
                let iv = formats::parse_transcription(&read(p)?, &p.display().to_string())?;
                if iv.is_empty() {
                    log::warn!(
                        "{}: an empty transcription: every frame is IDLE",
                        p.display()
                    );
                }
                iv
            }
            None => {
                log::warn!("{}: no transcription: every frame is IDLE", t.name);
                Vec::new()
            }
        };
        if let Some(last) = intervals.last()
            && last.end > kinematics.len()
        {
            log::warn!(
                "{}: transcription runs to frame {} but kinematics has {} rows: labels beyond are dropped",
                t.name,
                last.end,
                kinematics.len()
            );
        }
        let labels = formats::frame_labels(&intervals, kinematics.len());
        Ok(TrialData {
            files: t.clone(),
            kinematics,
            intervals,
            labels,
        })
    }

    /// The paper's split: one trial per surgeon held out for testing (the highest-numbered
    /// one), corrupt trials excluded. Returns (train, test) trial names.
    pub fn paper_split(&self) -> (Vec<String>, Vec<String>) {
        let usable: Vec<&TrialFiles> = self
            .trials
            .iter()
            .filter(|t| !CORRUPT_TRIALS.contains(&t.name.as_str()))
            .collect();
        let mut last: BTreeMap<char, u32> = BTreeMap::new();
        for t in &usable {
            let e = last.entry(t.user).or_insert(t.number);
            *e = (*e).max(t.number);
        }
        let (mut train, mut test) = (Vec::new(), Vec::new());
        for t in usable {
            if last.get(&t.user) == Some(&t.number) {
                test.push(t.name.clone())
            } else {
                train.push(t.name.clone())
            }
        }
        (train, test)
    }

    /// The validation part of a split's training trials, for every recipe choice
    /// (docs/contracts.md, "Splits"): of `train`, each surgeon's highest-numbered trial,
    /// for every surgeon with at least two training trials (so that each keeps one to fit
    /// on). Returns (fit, validation) trial names, each in `train`'s order; names this
    /// dataset does not hold stay in fit.
    pub fn validation_split(&self, train: &[String]) -> (Vec<String>, Vec<String>) {
        let keyed: Vec<(&str, Option<(char, u32)>)> = train
            .iter()
            .map(|n| (n.as_str(), self.trial(n).ok().map(|t| (t.user, t.number))))
            .collect();
        let validation = validation_trials(&keyed);
        train
            .iter()
            .cloned()
            .partition(|n| !validation.contains(n.as_str()))
    }

    /// Trials of an `Experimental_setup` fold: `scheme` is `SuperTrialOut` (LOSO, 5 folds)
    /// or `UserOut` (LOUO, 8 folds); returns (train, test) trial names.
    pub fn experimental_split(
        &self,
        scheme: &str,
        fold: usize,
        balanced: bool,
    ) -> Result<(Vec<String>, Vec<String>), DataError> {
        let dir = self
            .root
            .join("Experimental_setup")
            .join(&self.task)
            .join(if balanced { "Balanced" } else { "unBalanced" })
            .join("GestureClassification")
            .join(scheme)
            .join(format!("{fold}_Out"))
            .join("itr_1");
        let names = |file: &str| -> Result<Vec<String>, DataError> {
            let p = dir.join(file);
            let entries = formats::parse_split(&read(&p)?, &p.display().to_string())?;
            let mut v: Vec<String> = entries.into_iter().map(|e| e.trial).collect();
            v.sort();
            v.dedup();
            Ok(v)
        };
        Ok((names("Train.txt")?, names("Test.txt")?))
    }
}

/// Of `(name, Some((surgeon, number)))` training trials, each surgeon's highest-numbered
/// one, for every surgeon with at least two (see [`Dataset::validation_split`]).
pub fn validation_trials<'a>(
    train: &[(&'a str, Option<(char, u32)>)],
) -> std::collections::BTreeSet<&'a str> {
    let mut by_user: BTreeMap<char, Vec<(u32, &'a str)>> = BTreeMap::new();
    for &(name, key) in train {
        if let Some((user, number)) = key {
            by_user.entry(user).or_default().push((number, name));
        }
    }
    by_user
        .into_values()
        .filter(|v| v.len() >= 2)
        .filter_map(|v| v.into_iter().max().map(|(_, name)| name))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_takes_each_surgeons_highest_remaining_trial() {
        // the paper split's training trials of three surgeons: B has 1-4, C has 1, 2 and 4
        // (3 missing), D only 1
        let t = [
            ("Suturing_B001", Some(('B', 1))),
            ("Suturing_B002", Some(('B', 2))),
            ("Suturing_B003", Some(('B', 3))),
            ("Suturing_B004", Some(('B', 4))),
            ("Suturing_C001", Some(('C', 1))),
            ("Suturing_C002", Some(('C', 2))),
            ("Suturing_C004", Some(('C', 4))),
            ("Suturing_D001", Some(('D', 1))),
            ("Suturing_X009", None),
        ];
        let v: Vec<&str> = validation_trials(&t).into_iter().collect();
        assert_eq!(v, ["Suturing_B004", "Suturing_C004"]);
    }
}
