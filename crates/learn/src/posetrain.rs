//! Training and scoring pose imitation (paper Sec. III-D, Table II): the pose network
//! on the frozen embedding of every training frame (both cameras), one network for all
//! surgeons (M2V-all) or one per surgeon (M2V-per), Adam on [`crate::pose::pose_loss`].

use crate::config::PoseConfig;
use crate::error::{LearnError, Result};
use crate::optim::AdamW;
use crate::pose::{PoseNet, PoseScale, pose_loss};
use crate::sequences::TrialSeq;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use tch::{Kind, Tensor};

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

/// Scores decoded poses against targets.
pub fn score(pred: &[[[f64; 8]; 2]], truth: &[[[f64; 8]; 2]]) -> PoseScores {
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            f64::NAN
        } else {
            v[v.len() / 2]
        }
    };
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

/// Training rows: embeddings of both cameras of every frame, with their pose targets.
fn rows<'a>(seqs: impl Iterator<Item = &'a TrialSeq>) -> Result<(Tensor, Vec<[[f64; 8]; 2]>)> {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for s in seqs {
        for v in &s.views[..2] {
            xs.push(v.shallow_clone());
            ys.extend_from_slice(&s.poses);
        }
    }
    if xs.is_empty() {
        return Err(LearnError::TrainingSet(
            "no frames to train the pose network on".into(),
        ));
    }
    Ok((Tensor::f_cat(&xs, 0)?, ys))
}

fn fit(
    x: &Tensor,
    y: &[[[f64; 8]; 2]],
    scale: &PoseScale,
    cfg: &PoseConfig,
    seed: u64,
    progress: &indicatif::ProgressBar,
) -> Result<PoseNet> {
    tch::manual_seed(seed as i64);
    let d = x.size2()?.1;
    let net = PoseNet::new(d, crate::train::device());
    let targets: Vec<f32> = y.iter().flat_map(|t| scale.encode(t)).collect();
    let t = Tensor::f_from_slice(&targets)?.f_view([y.len() as i64, 16])?;
    let mut opt = AdamW::new(&net.vs, 0.0)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0x504f_5345);
    let n = y.len();
    for step in 0..cfg.steps {
        let idx: Vec<i64> = (0..cfg.batch)
            .map(|_| rng.random_range(0..n) as i64)
            .collect();
        let i = Tensor::f_from_slice(&idx)?;
        let pred = net.forward(&x.f_index_select(0, &i)?)?;
        let loss = pose_loss(
            &pred,
            &t.f_index_select(0, &i)?.f_to_device(net.vs.device())?,
        )?;
        opt.minimise(&loss, cfg.lr, step, cfg.steps, "pose")?;
        progress.inc(1);
    }
    Ok(net)
}

/// Trains the pose networks: key `all`, or one per surgeon letter.
pub fn train_pose(
    train: &[TrialSeq],
    cfg: &PoseConfig,
    seed: u64,
    progress: &indicatif::ProgressBar,
) -> Result<(PoseScale, BTreeMap<String, PoseNet>)> {
    let (x, y) = rows(train.iter())?;
    let scale = PoseScale::fit(&y);
    let mut nets = BTreeMap::new();
    if cfg.per_surgeon {
        let users: std::collections::BTreeSet<char> = train.iter().map(|s| s.user).collect();
        progress.set_length((cfg.steps * users.len()) as u64);
        for u in users {
            let (xu, yu) = rows(train.iter().filter(|s| s.user == u))?;
            nets.insert(u.to_string(), fit(&xu, &yu, &scale, cfg, seed, progress)?);
        }
    } else {
        progress.set_length(cfg.steps as u64);
        nets.insert("all".to_owned(), fit(&x, &y, &scale, cfg, seed, progress)?);
    }
    Ok((scale, nets))
}

/// The key of the network for a surgeon: their own when there is one, else `all`.
pub fn key_for(nets: &BTreeMap<String, PoseNet>, user: char) -> Option<&PoseNet> {
    nets.get(&user.to_string()).or_else(|| nets.get("all"))
}

/// Decodes poses of embeddings `(N, D)` with a network.
pub fn decode(net: &PoseNet, scale: &PoseScale, x: &Tensor) -> Result<Vec<[[f64; 8]; 2]>> {
    let out = tch::no_grad(|| net.forward(x))?
        .f_to_device(tch::Device::Cpu)?
        .f_to_kind(Kind::Float)?;
    let flat = Vec::<f32>::try_from(out.f_flatten(0, -1)?)?;
    Ok(flat.chunks(16).map(|r| scale.decode(r)).collect())
}

/// Scores the networks on the fused view of test sequences.
pub fn evaluate(
    nets: &BTreeMap<String, PoseNet>,
    scale: &PoseScale,
    test: &[TrialSeq],
) -> Result<PoseScores> {
    let (mut pred, mut truth) = (Vec::new(), Vec::new());
    for s in test {
        let Some(net) = key_for(nets, s.user) else {
            continue;
        };
        pred.extend(decode(net, scale, &s.views[2])?);
        truth.extend_from_slice(&s.poses);
    }
    Ok(score(&pred, &truth))
}
