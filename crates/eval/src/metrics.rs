//! Segmentation metrics as the field computes them, matching MS-TCN's `eval.py`
//! (yabufarha/ms-tcn) with no background class: IDLE is a class like every other.
//!
//! - segments are runs of equal labels;
//! - the edit score is `(1 - Levenshtein(pred segments, true segments) / max length)
//!   x 100`, per video (averaged over videos by the caller);
//! - F1@k: a predicted segment is a true positive when its IoU with the best-matching
//!   true segment of the same label is at least `k` and that true segment is not yet
//!   matched; TP/FP/FN are summed over videos before the F1 is taken;
//! - accuracy is pooled over frames.
//!
//! Segment ends for F1 follow today's eval.py ([`EvalPy::Current`]: yabufarha/ms-tcn
//! since PR #28 of 2020-07-29, `ends.append(i + 1)`): the last segment of a video ends
//! at the video's end. The eval.py first published in 2019 closed it one frame early
//! (`ends.append(i)`), so a one-frame last segment never matched; older papers' F1 was
//! computed that way, and [`EvalPy::Published2019`] (`m2v eval --f1-2019`) reproduces it.
//!
//! ```
//! use m2v_eval::metrics::{edit_score, f1_counts, F1Counts};
//! let truth = [0, 0, 1, 1, 1, 2, 2];
//! let pred = [0, 1, 1, 1, 1, 2, 2];
//! assert_eq!(edit_score(&pred, &truth), 100.0);
//! let c = f1_counts(&pred, &truth, 0.5);
//! assert_eq!(c, F1Counts { tp: 3, fp: 0, fn_: 0 });
//! ```

use std::collections::BTreeMap;

/// A run of one label: `(label, start, end)`, `end` exclusive.
pub type Run<L> = (L, usize, usize);

/// The runs of equal labels of a sequence.
pub fn segments<L: PartialEq + Copy>(labels: &[L]) -> Vec<Run<L>> {
    let mut out: Vec<Run<L>> = Vec::new();
    for (i, &l) in labels.iter().enumerate() {
        match out.last_mut() {
            Some((g, _, end)) if *g == l => *end = i + 1,
            _ => out.push((l, i, i + 1)),
        }
    }
    out
}

/// Levenshtein distance between two sequences.
pub fn levenshtein<L: PartialEq>(a: &[L], b: &[L]) -> usize {
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, x) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, y) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(x != y);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// MS-TCN's segmental edit score of one video (0..100).
pub fn edit_score<L: PartialEq + Copy>(pred: &[L], truth: &[L]) -> f64 {
    let p: Vec<L> = segments(pred).into_iter().map(|s| s.0).collect();
    let t: Vec<L> = segments(truth).into_iter().map(|s| s.0).collect();
    let m = p.len().max(t.len());
    if m == 0 {
        return 100.0;
    }
    (1.0 - levenshtein(&p, &t) as f64 / m as f64) * 100.0
}

/// True positives, false positives and false negatives of F1@k.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct F1Counts {
    /// Matched predicted segments.
    pub tp: usize,
    /// Unmatched predicted segments.
    pub fp: usize,
    /// Unmatched true segments.
    pub fn_: usize,
}

impl F1Counts {
    /// Adds another video's counts.
    pub fn add(&mut self, o: F1Counts) {
        self.tp += o.tp;
        self.fp += o.fp;
        self.fn_ += o.fn_;
    }

    /// The F1 score (0..1) of these counts; 0 when there is nothing to match.
    pub fn f1(&self) -> f64 {
        let p = self.tp as f64 / (self.tp + self.fp).max(1) as f64;
        let r = self.tp as f64 / (self.tp + self.fn_).max(1) as f64;
        if p + r == 0.0 {
            0.0
        } else {
            2.0 * p * r / (p + r)
        }
    }
}

/// Which MS-TCN eval.py the F1 segment ends follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum EvalPy {
    /// Today's eval.py (yabufarha/ms-tcn since PR #28, 2020-07-29, e.g. commit
    /// 5b046e96736616d2560b8fd9f7d67ad9a778c1ea): the last segment ends at the video's end.
    #[default]
    Current,
    /// The eval.py of 2019: the last segment ends one frame early (`ends.append(i)`).
    Published2019,
}

/// Segments as MS-TCN's `get_labels_start_end_time` gives them: as [`segments`], except
/// that the 2019 eval.py closes the last one a frame early (at `len - 1`, its loop index).
fn ms_tcn_segments<L: PartialEq + Copy>(labels: &[L], ends: EvalPy) -> Vec<Run<L>> {
    let mut s = segments(labels);
    if ends == EvalPy::Published2019
        && let Some(last) = s.last_mut()
    {
        last.2 = labels.len() - 1;
    }
    s
}

/// MS-TCN's `f_score` of one video at IoU threshold `overlap` (0.1, 0.25, 0.5), as
/// today's eval.py computes it ([`EvalPy::Current`]).
pub fn f1_counts<L: PartialEq + Copy>(pred: &[L], truth: &[L], overlap: f64) -> F1Counts {
    f1_counts_as(pred, truth, overlap, EvalPy::Current)
}

/// [`f1_counts`] with the segment ends of a given eval.py.
pub fn f1_counts_as<L: PartialEq + Copy>(
    pred: &[L],
    truth: &[L],
    overlap: f64,
    ends: EvalPy,
) -> F1Counts {
    let p = ms_tcn_segments(pred, ends);
    let t = ms_tcn_segments(truth, ends);
    let mut hit = vec![false; t.len()];
    let mut c = F1Counts::default();
    for (pl, ps, pe) in &p {
        // IoU with every true segment of the same label; the best one
        let mut best: Option<(f64, usize)> = None;
        for (j, (tl, ts, te)) in t.iter().enumerate() {
            if tl != pl {
                continue;
            }
            let inter = (*pe).min(*te) as f64 - (*ps).max(*ts) as f64;
            let union = (*pe).max(*te) as f64 - (*ps).min(*ts) as f64;
            let iou = if union > 0.0 { inter / union } else { 0.0 };
            if best.is_none_or(|(b, _)| iou > b) {
                best = Some((iou, j));
            }
        }
        match best {
            Some((iou, j)) if iou >= overlap && !hit[j] => {
                c.tp += 1;
                hit[j] = true;
            }
            _ => c.fp += 1,
        }
    }
    c.fn_ = t.len() - hit.iter().filter(|h| **h).count();
    c
}

/// Counts of (true, predicted) label pairs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Confusion<L: Ord> {
    /// `counts[(truth, pred)]`.
    pub counts: BTreeMap<(L, L), usize>,
}

impl<L: Ord> Default for Confusion<L> {
    fn default() -> Self {
        Self {
            counts: BTreeMap::new(),
        }
    }
}

impl<L: Ord + Copy> Confusion<L> {
    /// Adds a video.
    pub fn add(&mut self, pred: &[L], truth: &[L]) {
        for (p, t) in pred.iter().zip(truth) {
            *self.counts.entry((*t, *p)).or_default() += 1;
        }
    }

    /// Every label that occurs, as truth or prediction, in order.
    pub fn labels(&self) -> Vec<L> {
        let mut v: Vec<L> = self.counts.keys().flat_map(|(t, p)| [*t, *p]).collect();
        v.sort();
        v.dedup();
        v
    }

    /// Frames of this truth and this prediction.
    pub fn get(&self, truth: L, pred: L) -> usize {
        self.counts.get(&(truth, pred)).copied().unwrap_or(0)
    }

    /// Precision and recall of `label` (0 where undefined).
    pub fn precision_recall(&self, label: L) -> (f64, f64) {
        let tp = self.get(label, label) as f64;
        let predicted: usize = self
            .counts
            .iter()
            .filter(|((_, p), _)| *p == label)
            .map(|(_, n)| n)
            .sum();
        let actual: usize = self
            .counts
            .iter()
            .filter(|((t, _), _)| *t == label)
            .map(|(_, n)| n)
            .sum();
        (
            if predicted == 0 {
                0.0
            } else {
                tp / predicted as f64
            },
            if actual == 0 { 0.0 } else { tp / actual as f64 },
        )
    }

    /// Rows normalised to sum to 1 (each truth's distribution of predictions), in
    /// [`labels`](Self::labels) order.
    pub fn normalised(&self) -> Vec<Vec<f64>> {
        let labels = self.labels();
        labels
            .iter()
            .map(|t| {
                let row: Vec<f64> = labels.iter().map(|p| self.get(*t, *p) as f64).collect();
                let sum: f64 = row.iter().sum();
                row.into_iter()
                    .map(|v| if sum > 0.0 { v / sum } else { 0.0 })
                    .collect()
            })
            .collect()
    }

    /// Frames counted.
    pub fn total(&self) -> usize {
        self.counts.values().sum()
    }

    /// Correct frames.
    pub fn correct(&self) -> usize {
        self.counts
            .iter()
            .filter(|((t, p), _)| t == p)
            .map(|(_, n)| n)
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levenshtein_of_known_pairs() {
        assert_eq!(levenshtein(b"kitten", b"sitting"), 3);
        assert_eq!(levenshtein::<u8>(b"", b"abc"), 3);
        assert_eq!(levenshtein(b"abc", b"abc"), 0);
    }

    #[test]
    fn f1_matches_each_true_segment_once() {
        // two predicted segments of label 1 overlap the same true one: one TP, one FP
        let truth = [1, 1, 1, 1, 0, 0];
        let pred = [1, 1, 0, 1, 0, 0];
        let c = f1_counts(&pred, &truth, 0.1);
        assert_eq!(
            c,
            F1Counts {
                tp: 2,
                fp: 2,
                fn_: 0
            }
        );
        // (1: IoU 0.5 -> TP; 0 at 2: IoU with [4,6) = 0 -> FP; 1 at 3: true 1 already hit -> FP;
        //  0 at [4,6): TP)
    }

    #[test]
    fn a_one_frame_last_segment_matches_today_and_not_in_2019() {
        let truth = [0, 0, 0, 1];
        let pred = [0, 0, 0, 1];
        let today = f1_counts(&pred, &truth, 0.5);
        assert_eq!(
            today,
            F1Counts {
                tp: 2,
                fp: 0,
                fn_: 0
            }
        );
        // 2019: the last segment [3, 3) is empty, its IoU 0 (0/0 as eval.py's nan)
        let old = f1_counts_as(&pred, &truth, 0.5, EvalPy::Published2019);
        assert_eq!(
            old,
            F1Counts {
                tp: 1,
                fp: 1,
                fn_: 1
            }
        );
    }

    #[test]
    fn confusion_precision_recall() {
        let mut c = Confusion::default();
        c.add(&[1, 1, 2, 2], &[1, 2, 2, 2]);
        assert_eq!(c.precision_recall(2), (1.0, 2.0 / 3.0));
        assert_eq!(c.precision_recall(1), (0.5, 1.0));
        assert_eq!(c.correct(), 3);
        assert_eq!(c.normalised()[1], vec![1.0 / 3.0, 2.0 / 3.0]);
    }
}
