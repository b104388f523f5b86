//! Pose errors (paper Sec. III-D, Table II): position RMSE in cm per arm, the median
//! cosine quaternion loss `1 - |<q, q'>|`, and the median rotation angle in degrees.

use serde::{Deserialize, Serialize};

/// One arm's decoded pose: position (m), quaternion `x y z w`, jaw (rad).
pub type ArmPose = [f64; 8];

/// Pose errors on a set of frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseScores {
    /// Frames scored.
    pub frames: usize,
    /// Position RMSE per arm (PSM1, PSM2), cm.
    pub rmse_cm: [f64; 2],
    /// Median quaternion distance `1 - |<q, q'>|` per arm.
    pub median_quat_loss: [f64; 2],
    /// Median rotation angle error per arm, degrees.
    pub median_angle_deg: [f64; 2],
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// Scores decoded poses against targets, both arms.
pub fn score(pred: &[[ArmPose; 2]], truth: &[[ArmPose; 2]]) -> PoseScores {
    let mut rmse = [0.0; 2];
    let mut ql = [0.0; 2];
    let mut ang = [0.0; 2];
    for a in 0..2 {
        let se: f64 = pred
            .iter()
            .zip(truth)
            .map(|(p, t)| (0..3).map(|k| (p[a][k] - t[a][k]).powi(2)).sum::<f64>())
            .sum();
        rmse[a] = (se / pred.len().max(1) as f64).sqrt() * 100.0;
        let dots: Vec<f64> = pred
            .iter()
            .zip(truth)
            .map(|(p, t)| {
                (3..7)
                    .map(|k| p[a][k] * t[a][k])
                    .sum::<f64>()
                    .abs()
                    .min(1.0)
            })
            .collect();
        ql[a] = median(dots.iter().map(|d| 1.0 - d).collect());
        ang[a] = median(dots.iter().map(|d| 2.0 * d.acos().to_degrees()).collect());
    }
    PoseScores {
        frames: pred.len(),
        rmse_cm: rmse,
        median_quat_loss: ql,
        median_angle_deg: ang,
    }
}
