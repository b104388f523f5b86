//! Training and scoring pose imitation (paper Sec. III-D, Table II): the pose network
//! on the frozen embedding of every training frame (both cameras), one network for all
//! surgeons (M2V-all) or one per surgeon (M2V-per), Adam on [`m2v_model::pose::pose_loss`].

use crate::error::Result;
use crate::optim::AdamW;
use crate::sequences::TrialSeq;
use m2v_model::ModelError;
use m2v_model::config::PoseConfig;
use m2v_model::pose::{PoseNet, PoseScale, decode, pose_loss};
use rand::{Rng, SeedableRng};
use std::collections::BTreeMap;
use tch::Tensor;

pub use m2v_eval::pose::{PoseScores, score};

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
        return Err(
            ModelError::TrainingSet("no frames to train the pose network on".into()).into(),
        );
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
    let net = PoseNet::new(d, m2v_model::device());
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
