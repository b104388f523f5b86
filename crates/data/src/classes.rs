//! Gestures G1..G15, IDLE, and the paper's 11 suturing classes.

use serde::{Deserialize, Serialize};

/// A JIGSAWS gesture, or IDLE for frames outside every transcribed interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Gesture {
    /// Not in any gesture interval.
    Idle,
    /// Reaching for needle with right hand.
    G1,
    /// Positioning needle.
    G2,
    /// Pushing needle through tissue.
    G3,
    /// Transferring needle from left to right.
    G4,
    /// Moving to center with needle in grip.
    G5,
    /// Pulling suture with left hand.
    G6,
    /// Pulling suture with right hand.
    G7,
    /// Orienting needle.
    G8,
    /// Using right hand to help tighten suture.
    G9,
    /// Loosening more suture.
    G10,
    /// Dropping suture at end and moving to end points.
    G11,
    /// Reaching for needle with left hand.
    G12,
    /// Making C loop around right hand.
    G13,
    /// Reaching for suture with right hand.
    G14,
    /// Pulling suture with both hands.
    G15,
}

impl Gesture {
    /// Every gesture, IDLE first.
    pub const ALL: [Gesture; 16] = [
        Gesture::Idle,
        Gesture::G1,
        Gesture::G2,
        Gesture::G3,
        Gesture::G4,
        Gesture::G5,
        Gesture::G6,
        Gesture::G7,
        Gesture::G8,
        Gesture::G9,
        Gesture::G10,
        Gesture::G11,
        Gesture::G12,
        Gesture::G13,
        Gesture::G14,
        Gesture::G15,
    ];

    /// `G3`, or `IDLE`.
    pub fn code(self) -> &'static str {
        [
            "IDLE", "G1", "G2", "G3", "G4", "G5", "G6", "G7", "G8", "G9", "G10", "G11", "G12",
            "G13", "G14", "G15",
        ][self as usize]
    }

    /// Parses `G3` (or `IDLE`).
    pub fn from_code(s: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|g| g.code() == s)
    }

    /// The surgeme name the suite uses (DESIGN.md), e.g. `PUSH-N-T` for G3.
    pub fn surgeme(self) -> &'static str {
        [
            "IDLE",
            "REACH-N-R",
            "POS-N",
            "PUSH-N-T",
            "TRANS-L-R",
            "MOVE-C",
            "PULL-L",
            "PULL-R",
            "ORIENT-N",
            "TIGHT-R",
            "LOOSE-S",
            "DROP-S",
            "REACH-N-L",
            "C-LOOP-R",
            "REACH-S-R",
            "PULL-B",
        ][self as usize]
    }

    /// The JIGSAWS description.
    pub fn description(self) -> &'static str {
        [
            "no gesture (outside every transcribed interval)",
            "reaching for needle with right hand",
            "positioning needle",
            "pushing needle through tissue",
            "transferring needle from left to right",
            "moving to center with needle in grip",
            "pulling suture with left hand",
            "pulling suture with right hand",
            "orienting needle",
            "using right hand to help tighten suture",
            "loosening more suture",
            "dropping suture at end and moving to end points",
            "reaching for needle with left hand",
            "making C loop around right hand",
            "reaching for suture with right hand",
            "pulling suture with both hands",
        ][self as usize]
    }
}

/// A class list: which gestures a model predicts, in index order.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassMap {
    /// Gestures by class index.
    pub gestures: Vec<Gesture>,
}

impl ClassMap {
    /// The paper's 11 suturing classes: IDLE, G1..G6, G8..G11.
    pub fn suturing() -> Self {
        use Gesture::*;
        Self {
            gestures: vec![Idle, G1, G2, G3, G4, G5, G6, G8, G9, G10, G11],
        }
    }

    /// All 16 (for Needle_Passing and Knot_Tying).
    pub fn all() -> Self {
        Self {
            gestures: Gesture::ALL.to_vec(),
        }
    }

    /// Class index of a gesture, if the map has it.
    pub fn index(&self, g: Gesture) -> Option<usize> {
        self.gestures.iter().position(|x| *x == g)
    }

    /// Number of classes.
    pub fn len(&self) -> usize {
        self.gestures.len()
    }

    /// Whether it is empty.
    pub fn is_empty(&self) -> bool {
        self.gestures.is_empty()
    }

    /// `mapping.txt` in the MS-TCN form: `index code surgeme` per line.
    pub fn to_mapping_txt(&self) -> String {
        self.gestures
            .iter()
            .enumerate()
            .map(|(i, g)| format!("{i} {} {}\n", g.code(), g.surgeme()))
            .collect()
    }

    /// Parses a `mapping.txt` (`index code [surgeme]` per line).
    pub fn from_mapping_txt(text: &str, file: &str) -> Result<Self, crate::DataError> {
        let mut gestures = Vec::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() {
                continue;
            }
            let err = crate::line_error(file, i + 1);
            let mut f = line.split_whitespace();
            let idx: usize = f
                .next()
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| err("expected a class index".into()))?;
            let code = f
                .next()
                .ok_or_else(|| err("expected a gesture code".into()))?;
            let g =
                Gesture::from_code(code).ok_or_else(|| err(format!("unknown gesture {code:?}")))?;
            if idx != gestures.len() {
                return Err(err(format!(
                    "class index {idx}, expected {}",
                    gestures.len()
                )));
            }
            gestures.push(g);
        }
        Ok(Self { gestures })
    }
}
