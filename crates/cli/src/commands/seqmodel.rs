//! `m2v seqmodel --kind hmm|crf|knn --embed EMB --root ROOT --out PRED`: a sequence
//! model of Table I's columns on any embedding in the `m2v embed` format
//! (`EMB/<trial>.npy` + `EMB/<trial>_frames.npy`), trained on the paper split's
//! training trials found in EMB (labels from ROOT's transcriptions at those frames),
//! writing prediction CSVs of its test trials that `m2v eval` scores.
//!
//! - `hmm`: Gaussian HMM, `--states` (30) states, EM in log space, the greedy state ->
//!   label map fitted on the training trials' Viterbi paths (`m2v_eval::hmm`);
//! - `crf`: linear-chain CRF, trained by maximum likelihood (`m2v_eval::crf`);
//! - `knn`: frame-wise k-NN (`--k`, 5) in the embedding space (`m2v_learn::knn`).
//!
//! The CSVs carry `frame,time_s,gesture,surgeme,confidence` (confidence 1: these
//! models give labels, not calibrated probabilities).

use anyhow::{Context as _, bail};
use m2v_data::classes::{ClassMap, Gesture};
use m2v_data::layout::Dataset;
use m2v_eval::crf::{Crf, CrfTrain};
use m2v_eval::hmm::{GaussianHmm, fit_state_map};
use nalgebra::DMatrix;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Which sequence model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// Gaussian HMM with the greedy state map.
    Hmm,
    /// Linear-chain CRF.
    Crf,
    /// Frame-wise k-nearest neighbours.
    Knn,
}

/// Arguments of `m2v seqmodel`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The model.
    #[arg(long, value_enum)]
    kind: Kind,
    /// Embeddings in the `m2v embed` format.
    #[arg(long)]
    embed: PathBuf,
    /// The JIGSAWS-layout root with the transcriptions.
    #[arg(long)]
    root: PathBuf,
    /// Output directory of the test trials' CSVs (must not exist).
    #[arg(long)]
    out: PathBuf,
    /// HMM states.
    #[arg(long, default_value_t = 30, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..=500))]
    states: usize,
    /// HMM EM iterations.
    #[arg(long, default_value_t = 50, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    iters: usize,
    /// CRF epochs.
    #[arg(long, default_value_t = 30, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    epochs: usize,
    /// k of k-NN.
    #[arg(long, default_value_t = 5, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    k: usize,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

struct Seq {
    name: String,
    frames: Vec<usize>,
    x: DMatrix<f64>,
    y: Vec<usize>,
}

fn load(dir: &Path, ds: &Dataset, name: &str, classes: &ClassMap) -> anyhow::Result<Seq> {
    let read = |p: PathBuf| std::fs::read(&p).with_context(|| format!("reading {}", p.display()));
    let emb_path = dir.join(format!("{name}.npy"));
    let (rows, cols, data) = m2v_learn::npy::decode_f32(&read(emb_path.clone())?)
        .map_err(|e| anyhow::anyhow!("{}: {e}", emb_path.display()))?;
    let fr_path = dir.join(format!("{name}_frames.npy"));
    let frames = m2v_learn::npy::decode_i64(&read(fr_path.clone())?)
        .map_err(|e| anyhow::anyhow!("{}: {e}", fr_path.display()))?;
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        bail!(
            "{}: row {}, column {}: {} is not a finite number",
            emb_path.display(),
            i / cols.max(1),
            i % cols.max(1),
            data[i]
        );
    }
    if frames.len() != rows {
        bail!(
            "{}: {} frames for {rows} embedding rows in {}",
            fr_path.display(),
            frames.len(),
            emb_path.display()
        );
    }
    let d = ds.load(ds.trial(name)?)?;
    let mut y = Vec::with_capacity(rows);
    let mut fs = Vec::with_capacity(rows);
    for (i, &f) in frames.iter().enumerate() {
        let f = usize::try_from(f)
            .ok()
            .filter(|f| *f < d.labels.len())
            .with_context(|| {
                format!(
                    "{}: row {i}: frame {f} is not in {name} ({} frames)",
                    fr_path.display(),
                    d.labels.len()
                )
            })?;
        let g = d.labels[f];
        y.push(
            classes.index(g).with_context(|| {
                format!("{name}: frame {f}: {} is not in the class set", g.code())
            })?,
        );
        fs.push(f);
    }
    Ok(Seq {
        name: name.to_owned(),
        frames: fs,
        x: DMatrix::from_fn(rows, cols, |i, j| f64::from(data[i * cols + j])),
        y,
    })
}

fn write_csv(path: &Path, s: &Seq, labels: &[usize], classes: &ClassMap) -> anyhow::Result<()> {
    let mut f =
        std::fs::File::create_new(path).with_context(|| format!("creating {}", path.display()))?;
    let mut text = String::from("frame,time_s,gesture,surgeme,confidence\n");
    for (fr, &c) in s.frames.iter().zip(labels) {
        let g: Gesture = classes.gestures[c];
        text.push_str(&format!(
            "{fr},{:.6},{},{},1\n",
            *fr as f64 / 30.0,
            g.code(),
            g.surgeme()
        ));
    }
    f.write_all(text.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Runs `m2v seqmodel`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let ds = Dataset::open(&args.root, "Suturing")?;
    let classes = ClassMap::suturing();
    let (train_names, test_names) = ds.paper_split();
    let present = |n: &String| args.embed.join(format!("{n}.npy")).is_file();
    let train: Vec<Seq> = train_names
        .iter()
        .filter(|n| present(n))
        .map(|n| load(&args.embed, &ds, n, &classes))
        .collect::<anyhow::Result<_>>()?;
    let test: Vec<Seq> = test_names
        .iter()
        .filter(|n| present(n))
        .map(|n| load(&args.embed, &ds, n, &classes))
        .collect::<anyhow::Result<_>>()?;
    if let Some(s) = train
        .iter()
        .chain(&test)
        .find(|s| s.x.ncols() != train.first().map_or(0, |t| t.x.ncols()))
    {
        bail!(
            "{}: {} columns, but {} has {}: embeddings of different models?",
            args.embed.join(format!("{}.npy", s.name)).display(),
            s.x.ncols(),
            train[0].name,
            train[0].x.ncols()
        );
    }
    if train.is_empty() || test.is_empty() {
        bail!(
            "{}: needs embeddings of the paper split's training and test trials (found {} and {}); `m2v embed --trials all` writes them",
            args.embed.display(),
            train.len(),
            test.len()
        );
    }
    if args.out.exists() {
        bail!(
            "{}: already exists (refusing to overwrite)",
            args.out.display()
        );
    }
    let t0 = std::time::Instant::now();
    let predictions: Vec<Vec<usize>> = match args.kind {
        Kind::Hmm => {
            let xs: Vec<DMatrix<f64>> = train.iter().map(|s| s.x.clone()).collect();
            let mut h = GaussianHmm::init(&xs, args.states, args.seed);
            let hist = h.fit(&xs, args.iters, 1e-3);
            log::info!(
                "HMM: {} EM steps, log-likelihood {:?}",
                hist.len(),
                hist.last()
            );
            let paths: Vec<Vec<usize>> = xs.iter().map(|x| h.viterbi(x).1).collect();
            let labels: Vec<Vec<usize>> = train.iter().map(|s| s.y.clone()).collect();
            let map = fit_state_map(&paths, &labels, args.states, classes.len());
            test.iter()
                .map(|s| h.viterbi(&s.x).1.into_iter().map(|st| map[st]).collect())
                .collect()
        }
        Kind::Crf => {
            let data: Vec<(DMatrix<f64>, Vec<usize>)> =
                train.iter().map(|s| (s.x.clone(), s.y.clone())).collect();
            let mut crf = Crf::zeros(classes.len(), train[0].x.ncols());
            let cfg = CrfTrain {
                epochs: args.epochs,
                seed: args.seed,
                ..CrfTrain::default()
            };
            let hist = crf.fit(&data, &cfg);
            log::info!("CRF: NLL per frame {:?}", hist.last());
            test.iter().map(|s| crf.viterbi(&s.x)).collect()
        }
        Kind::Knn => {
            let to_tensor = |m: &DMatrix<f64>| {
                let v: Vec<f32> = (0..m.nrows())
                    .flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)] as f32))
                    .collect();
                tch::Tensor::from_slice(&v).reshape([m.nrows() as i64, m.ncols() as i64])
            };
            let refs: Vec<tch::Tensor> = train.iter().map(|s| to_tensor(&s.x)).collect();
            let reference = tch::Tensor::cat(&refs, 0);
            let labels: Vec<usize> = train.iter().flat_map(|s| s.y.iter().copied()).collect();
            test.iter()
                .map(|s| m2v_learn::knn::knn_predict(&reference, &labels, &to_tensor(&s.x), args.k))
                .collect::<Result<_, _>>()?
        }
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    for (s, p) in test.iter().zip(&predictions) {
        write_csv(&args.out.join(format!("{}.csv", s.name)), s, p, &classes)?;
    }
    let right: usize = test
        .iter()
        .zip(&predictions)
        .map(|(s, p)| s.y.iter().zip(p).filter(|(a, b)| a == b).count())
        .sum();
    let total: usize = test.iter().map(|s| s.y.len()).sum();
    println!(
        "{:?} on {} training trials -> {} test trials in {}: frame accuracy {:.3} ({total} frames, {:.1} s); score with m2v eval --pred {} --root {}",
        args.kind,
        train.len(),
        test.len(),
        args.out.display(),
        right as f64 / total.max(1) as f64,
        t0.elapsed().as_secs_f64(),
        args.out.display(),
        args.root.display()
    );
    Ok(())
}
