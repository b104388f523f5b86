//! Sans-io parsers of the JIGSAWS text files. Each takes the file's text and its
//! name; every malformed line is an error naming file and line.

use crate::classes::Gesture;
use crate::{DataError, line_error};
use serde::{Deserialize, Serialize};

/// Columns of a kinematics row.
pub const KINEMATICS_COLUMNS: usize = 76;

/// One of the four arms of a kinematics row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Arm {
    /// Master, left (columns 1-19).
    MtmL,
    /// Master, right (20-38).
    MtmR,
    /// Patient-side, left (39-57): PSM1.
    PsmL,
    /// Patient-side, right (58-76): PSM2.
    PsmR,
}

impl Arm {
    /// All four, in column order.
    pub const ALL: [Arm; 4] = [Arm::MtmL, Arm::MtmR, Arm::PsmL, Arm::PsmR];

    /// 0-based first column.
    pub fn first_column(self) -> usize {
        self as usize * 19
    }
}

/// One arm's state in one row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ArmState {
    /// Tool-tip position (m; the dataset does not state units, we follow common use).
    pub position_m: [f64; 3],
    /// Rotation matrix, row-major.
    pub rotation: [f64; 9],
    /// Linear velocity.
    pub linear_velocity: [f64; 3],
    /// Angular velocity.
    pub angular_velocity: [f64; 3],
    /// Gripper angle (rad).
    pub gripper_angle: f64,
}

impl ArmState {
    /// Reads the arm's 19 columns from a row.
    pub fn from_row(row: &[f64; KINEMATICS_COLUMNS], arm: Arm) -> Self {
        let c = &row[arm.first_column()..arm.first_column() + 19];
        let mut s = ArmState {
            position_m: [0.0; 3],
            rotation: [0.0; 9],
            linear_velocity: [0.0; 3],
            angular_velocity: [0.0; 3],
            gripper_angle: c[18],
        };
        s.position_m.copy_from_slice(&c[0..3]);
        s.rotation.copy_from_slice(&c[3..12]);
        s.linear_velocity.copy_from_slice(&c[12..15]);
        s.angular_velocity.copy_from_slice(&c[15..18]);
        s
    }

    /// Writes the arm's 19 columns into a row.
    pub fn write_row(&self, row: &mut [f64; KINEMATICS_COLUMNS], arm: Arm) {
        let c = &mut row[arm.first_column()..arm.first_column() + 19];
        c[0..3].copy_from_slice(&self.position_m);
        c[3..12].copy_from_slice(&self.rotation);
        c[12..15].copy_from_slice(&self.linear_velocity);
        c[15..18].copy_from_slice(&self.angular_velocity);
        c[18] = self.gripper_angle;
    }
}

/// Lines with their 1-based numbers, without line endings (CRLF too); trailing
/// blank lines are dropped, blank lines elsewhere are kept (and refused by callers).
fn lines(text: &str) -> Vec<(usize, &str)> {
    let mut v: Vec<(usize, &str)> = text
        .lines()
        .map(|l| l.trim_end_matches('\r'))
        .enumerate()
        .map(|(i, l)| (i + 1, l))
        .collect();
    while v.last().is_some_and(|(_, l)| l.trim().is_empty()) {
        v.pop();
    }
    v
}

/// Parses `kinematics/AllGestures/<trial>.txt`: 76 numbers per line, one line per video frame.
pub fn parse_kinematics(
    text: &str,
    file: &str,
) -> Result<Vec<[f64; KINEMATICS_COLUMNS]>, DataError> {
    let mut rows = Vec::new();
    for (n, line) in lines(text) {
        let err = line_error(file, n);
        let mut row = [0.0; KINEMATICS_COLUMNS];
        let mut count = 0;
        for tok in line.split_whitespace() {
            if count < KINEMATICS_COLUMNS {
                row[count] = tok
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        err(format!(
                            "column {}: {tok:?} is not a finite number",
                            count + 1
                        ))
                    })?;
            }
            count += 1;
        }
        if count != KINEMATICS_COLUMNS {
            return Err(err(format!(
                "{count} columns, expected {KINEMATICS_COLUMNS}"
            )));
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Writes kinematics rows in the JIGSAWS form (space separated, scientific notation).
pub fn write_kinematics(rows: &[[f64; KINEMATICS_COLUMNS]]) -> String {
    let mut s = String::with_capacity(rows.len() * KINEMATICS_COLUMNS * 14);
    for r in rows {
        for (i, v) in r.iter().enumerate() {
            if i > 0 {
                s.push_str("    ");
            }
            s.push_str(&format!("{v:.6e}"));
        }
        s.push('\n');
    }
    s
}

/// One transcribed interval: 1-based inclusive frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Interval {
    /// First frame (1-based).
    pub start: usize,
    /// Last frame (1-based, inclusive).
    pub end: usize,
    /// The gesture.
    pub gesture: Gesture,
}

/// Parses `transcriptions/<trial>.txt`: `start end Gxx` per line, sorted, not overlapping.
pub fn parse_transcription(text: &str, file: &str) -> Result<Vec<Interval>, DataError> {
    let mut out: Vec<(usize, Interval)> = Vec::new();
    for (n, line) in lines(text) {
        let err = line_error(file, n);
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 3 {
            return Err(err(format!("{} fields, expected `start end Gxx`", f.len())));
        }
        let num = |s: &str, what: &str| -> Result<usize, DataError> {
            s.parse::<usize>()
                .ok()
                .filter(|v| *v >= 1)
                .ok_or_else(|| err(format!("{what} {s:?} is not a frame number (1-based)")))
        };
        let start = num(f[0], "start")?;
        let end = num(f[1], "end")?;
        if start > end {
            return Err(err(format!("start {start} is after end {end}")));
        }
        let gesture = Gesture::from_code(f[2])
            .filter(|g| *g != Gesture::Idle)
            .ok_or_else(|| err(format!("unknown gesture {:?}", f[2])))?;
        if let Some((pn, prev)) = out.last()
            && start <= prev.end
        {
            return Err(err(format!(
                "interval {start}-{end} overlaps or precedes {}-{} on line {pn}",
                prev.start, prev.end
            )));
        }
        out.push((
            n,
            Interval {
                start,
                end,
                gesture,
            },
        ));
    }
    Ok(out.into_iter().map(|(_, i)| i).collect())
}

/// Writes a transcription.
pub fn write_transcription(intervals: &[Interval]) -> String {
    intervals
        .iter()
        .map(|i| format!("{} {} {} \n", i.start, i.end, i.gesture.code()))
        .collect()
}

/// Per-frame labels (0-based frames) for `n_frames` frames: frames outside every interval are IDLE.
pub fn frame_labels(intervals: &[Interval], n_frames: usize) -> Vec<Gesture> {
    let mut labels = vec![Gesture::Idle; n_frames];
    for i in intervals {
        for l in labels
            .iter_mut()
            .take(i.end.min(n_frames))
            .skip(i.start - 1)
        {
            *l = i.gesture;
        }
    }
    labels
}

/// Skill level of the meta file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Skill {
    /// Novice (< 10 h).
    N,
    /// Intermediate (10-100 h).
    I,
    /// Expert (> 100 h).
    E,
}

/// One line of `meta_file_<Task>.txt`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetaEntry {
    /// Trial name, e.g. `Suturing_B001`.
    pub trial: String,
    /// Self-proclaimed skill; `None` when the field is empty.
    pub skill: Option<Skill>,
    /// Modified global rating score, total.
    pub grs_total: Option<f64>,
    /// The six GRS items (as many as present).
    pub grs_items: Vec<f64>,
}

/// Parses the meta file: tab separated, with empty fields.
pub fn parse_meta(text: &str, file: &str) -> Result<Vec<MetaEntry>, DataError> {
    let mut out = Vec::new();
    for (n, line) in lines(text) {
        let err = line_error(file, n);
        let fields: Vec<&str> = line
            .split('\t')
            .map(str::trim)
            .filter(|f| !f.is_empty())
            .collect();
        let Some((trial, rest)) = fields.split_first() else {
            return Err(err("empty line".into()));
        };
        let (skill, nums) = match rest.first() {
            Some(&"N") => (Some(Skill::N), &rest[1..]),
            Some(&"I") => (Some(Skill::I), &rest[1..]),
            Some(&"E") => (Some(Skill::E), &rest[1..]),
            _ => (None, rest),
        };
        let mut values = Vec::with_capacity(nums.len());
        for v in nums {
            values.push(
                v.parse::<f64>()
                    .map_err(|_| err(format!("{v:?} is neither a skill (N/I/E) nor a score")))?,
            );
        }
        if values.len() > 7 {
            return Err(err(format!(
                "{} scores, expected a GRS total and at most 6 items",
                values.len()
            )));
        }
        out.push(MetaEntry {
            trial: (*trial).to_owned(),
            skill,
            grs_total: values.first().copied(),
            grs_items: values.get(1..).map(<[f64]>::to_vec).unwrap_or_default(),
        });
    }
    Ok(out)
}

/// One line of an `Experimental_setup` Train.txt/Test.txt.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitEntry {
    /// Trial, e.g. `Suturing_B001`.
    pub trial: String,
    /// First frame (as written, 1-based).
    pub from: usize,
    /// Last frame.
    pub to: usize,
    /// The gesture.
    pub gesture: Gesture,
}

/// Parses a split file: `Suturing_B001_000050_000190.txt  G1` per line.
pub fn parse_split(text: &str, file: &str) -> Result<Vec<SplitEntry>, DataError> {
    let mut out = Vec::new();
    for (n, line) in lines(text) {
        let err = line_error(file, n);
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() != 2 {
            return Err(err(format!(
                "{} fields, expected `<trial>_<from>_<to>.txt Gxx`",
                f.len()
            )));
        }
        let stem = f[0]
            .strip_suffix(".txt")
            .ok_or_else(|| err(format!("{:?} does not end in .txt", f[0])))?;
        let mut parts = stem.rsplitn(3, '_');
        let (to, from, trial) = (parts.next(), parts.next(), parts.next());
        let (Some(to), Some(from), Some(trial)) = (to, from, trial) else {
            return Err(err(format!("{:?} is not <trial>_<from>_<to>.txt", f[0])));
        };
        let num = |s: &str| {
            s.parse::<usize>()
                .map_err(|_| err(format!("{s:?} in {:?} is not a frame number", f[0])))
        };
        let (from, to) = (num(from)?, num(to)?);
        if from > to {
            return Err(err(format!("from {from} is after to {to}")));
        }
        let gesture =
            Gesture::from_code(f[1]).ok_or_else(|| err(format!("unknown gesture {:?}", f[1])))?;
        out.push(SplitEntry {
            trial: trial.to_owned(),
            from,
            to,
            gesture,
        });
    }
    Ok(out)
}

/// Writes one split entry line.
pub fn split_line(e: &SplitEntry) -> String {
    format!(
        "{}_{:06}_{:06}.txt           {}\n",
        e.trial,
        e.from,
        e.to,
        e.gesture.code()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn malformed_lines_name_file_and_line() {
        let row = vec!["0.1"; 76].join(" ");
        let ok = format!("{row}\r\n{row}  \n\n");
        assert_eq!(parse_kinematics(&ok, "k.txt").unwrap().len(), 2);
        let short = format!("{row}\n0.1 0.2\n");
        assert_eq!(
            parse_kinematics(&short, "k.txt").unwrap_err().to_string(),
            "k.txt:2: 2 columns, expected 76"
        );
        let nan = format!("{}\n", row.replacen("0.1", "abc", 1));
        assert_eq!(
            parse_kinematics(&nan, "k.txt").unwrap_err().to_string(),
            "k.txt:1: column 1: \"abc\" is not a finite number"
        );
        let blank_inside = format!("{row}\n\n{row}\n");
        assert!(
            parse_kinematics(&blank_inside, "k.txt")
                .unwrap_err()
                .to_string()
                .starts_with("k.txt:2: 0 columns")
        );
        assert_eq!(
            parse_transcription("1 5 G1\n3 9 G2\n", "t.txt")
                .unwrap_err()
                .to_string(),
            "t.txt:2: interval 3-9 overlaps or precedes 1-5 on line 1"
        );
        assert_eq!(
            parse_transcription("1 5 G99\n", "t.txt")
                .unwrap_err()
                .to_string(),
            "t.txt:1: unknown gesture \"G99\""
        );
        assert_eq!(
            parse_transcription("0 5 G1\n", "t.txt")
                .unwrap_err()
                .to_string(),
            "t.txt:1: start \"0\" is not a frame number (1-based)"
        );
        assert!(
            parse_split("Suturing_B001_000050_000010.txt G1\n", "s.txt")
                .unwrap_err()
                .to_string()
                .contains("after")
        );
        assert!(
            parse_meta("Suturing_B001\t\tN\t\tx\n", "m.txt")
                .unwrap_err()
                .to_string()
                .starts_with("m.txt:1:")
        );
    }

    #[test]
    fn meta_with_empty_fields_and_split_lines() {
        let m = parse_meta(
            "Suturing_B001\t\tN\t\t13\t\t2\t\t2\t\t3\t\t2\t\t2\t\t2\r\nSuturing_H002\t\t\t\t\n",
            "m.txt",
        )
        .unwrap();
        assert_eq!(m[0].skill, Some(Skill::N));
        assert_eq!(m[0].grs_total, Some(13.0));
        assert_eq!(m[0].grs_items.len(), 6);
        assert_eq!(
            (m[1].trial.as_str(), m[1].skill, m[1].grs_total),
            ("Suturing_H002", None, None)
        );
        let s = parse_split("Suturing_B001_000050_000190.txt           G1\n", "s.txt").unwrap();
        assert_eq!(
            s[0],
            SplitEntry {
                trial: "Suturing_B001".into(),
                from: 50,
                to: 190,
                gesture: Gesture::G1
            }
        );
        assert_eq!(parse_split(&split_line(&s[0]), "s.txt").unwrap(), s);
    }
}
