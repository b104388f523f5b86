//! Training on a tiny generated set: checkpoints load and give the same embeddings,
//! runs are reproducible and resume exactly, bad sets, checkpoints and NaN losses are
//! refused with messages that say why.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_model::checkpoint::{self, load_embedding, read_model};
use m2v_model::config::{EmbedConfig, Holdout, LossKind};
use m2v_train::train::{TrainRequest, train_embedding};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// libtorch's random generator is one per process, and `tch::manual_seed` seeds it for
/// everyone: a test that trains in another thread at the same time draws from it too,
/// so a seeded run would not repeat. Every test here that seeds or trains holds this.
fn torch_rng() -> std::sync::MutexGuard<'static, ()> {
    static RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());
    RNG.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A tiny synthetic set (2 surgeons x 2 trials, 1 stitch, 64x48: [`synth`]), written once.
fn tiny_root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap().keep();
        let root = dir.join("syn");
        synth(&root, 2);
        root
    })
}

/// Writes a synthetic set of 2 surgeons x `trials` one-stitch trials at 64x48 to `root`.
fn synth(root: &Path, trials: usize) {
    let cfg = m2v_synth::SynthConfig {
        surgeons: 2,
        trials,
        stitches: 1,
        width: 64,
        height: 48,
        ..Default::default()
    };
    m2v_synth::generate(&cfg, root, |_, _| {}).unwrap();
}

/// A tiny network and schedule: 2 epochs of 3 batches of 16 frames at 32x24.
fn tiny_config(cache: &Path) -> EmbedConfig {
    let mut c = EmbedConfig::default();
    c.model.size = "32x24".parse().unwrap();
    (
        c.model.small_channels,
        c.model.head_channels,
        c.model.head_fc,
    ) = ([4, 8, 8, 8, 8], 8, 16);
    (c.train.epochs, c.train.steps_per_epoch, c.train.batch) = (2, 3, 16);
    c.loss.classes_per_batch = 4;
    c.loss.tcc_frames = 8;
    c.data.cache_dir = Some(cache.to_owned());
    (c.data.eval_frames, c.data.eval_reference_frames) = (64, 128);
    c.train.threads = 1;
    c
}

fn request(out: &Path, config: EmbedConfig) -> TrainRequest {
    TrainRequest::new(
        tiny_root().to_owned(),
        out.to_owned(),
        config,
        "test".into(),
    )
}

#[test]
fn every_loss_trains_and_writes_a_checkpoint_that_loads_identically() {
    let _rng = torch_rng();
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    for kind in [
        LossKind::Triplet,
        LossKind::Npairs,
        LossKind::Svtcn,
        LossKind::Tcc,
        LossKind::M2vT,
    ] {
        let out = tmp.path().join(kind.name());
        let mut cfg = tiny_config(&cache);
        cfg.loss.kind = kind;
        let r = train_embedding(&request(&out, cfg)).unwrap();
        assert_eq!(r.epochs, 2);
        assert!((0.0..=1.0).contains(&r.knn1_accuracy), "{r:?}");
        let metrics = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
        let lines: Vec<serde_json::Value> = metrics
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(lines.len(), 2, "{metrics}");
        for (i, l) in lines.iter().enumerate() {
            assert_eq!(l["epoch"], i + 1);
            assert!(l["loss"].as_f64().unwrap().is_finite(), "{kind:?}: {l}");
            assert!(l["images_per_s"].as_f64().unwrap() > 0.0);
            assert!(l["knn1_accuracy"].as_f64().is_some());
        }
        let m = read_model(&out).unwrap();
        assert_eq!(
            (m.training.loss.as_str(), m.classes.len()),
            (kind.name(), 11)
        );
        assert_eq!(m.id, m2v_model::checkpoint::model_id(&m));
        // loaded twice: the same embeddings, bit for bit
        let (_, a) = load_embedding(&out, tch::Device::Cpu).unwrap();
        let (_, b) = load_embedding(&out, tch::Device::Cpu).unwrap();
        let imgs = tch::Tensor::randint(256, [3, 24, 32, 3], (tch::Kind::Uint8, tch::Device::Cpu));
        let (ea, eb) = (
            a.embed_images(&imgs).unwrap(),
            b.embed_images(&imgs).unwrap(),
        );
        assert!(ea.equal(&eb), "{kind:?}");
    }
}

#[test]
fn training_is_reproducible_and_resumes_exactly() {
    let _rng = torch_rng();
    let tmp = tempfile::tempdir().unwrap();
    let cache = tmp.path().join("cache");
    let a = train_embedding(&request(&tmp.path().join("a"), tiny_config(&cache))).unwrap();
    let b = train_embedding(&request(&tmp.path().join("b"), tiny_config(&cache))).unwrap();
    assert_eq!(a.model_id, b.model_id, "same seed, same weights");
    // interrupted after one epoch, then resumed
    let c_dir = tmp.path().join("c");
    let mut req = request(&c_dir, tiny_config(&cache));
    req.stop_after = Some(1);
    let c1 = train_embedding(&req).unwrap();
    assert_eq!(c1.epochs, 1);
    assert_ne!(c1.model_id, a.model_id);
    // a second run into the same directory is refused without --resume
    req.stop_after = None;
    let e = train_embedding(&req).unwrap_err().to_string();
    assert!(
        e.contains("already exists") && e.contains("--resume"),
        "{e}"
    );
    req.resume = true;
    let c = train_embedding(&req).unwrap();
    assert_eq!(
        c.model_id, a.model_id,
        "resumed run equals the uninterrupted one"
    );
    // resuming with another configuration is refused
    let mut other = tiny_config(&cache);
    other.train.lr = 0.5;
    let mut req = request(&c_dir, other);
    req.resume = true;
    let e = train_embedding(&req).unwrap_err().to_string();
    assert!(e.contains("configuration differs"), "{e}");
    // a state edited past the configuration's epochs is refused, naming the field
    let state = c_dir.join("train_state.json");
    let text = std::fs::read_to_string(&state).unwrap();
    let edited = text.replace("\"epochs_done\": 2", "\"epochs_done\": 99");
    assert_ne!(text, edited, "{text}");
    std::fs::write(&state, edited).unwrap();
    let mut req = request(&c_dir, tiny_config(&cache));
    req.resume = true;
    let e = train_embedding(&req).unwrap_err().to_string();
    assert!(
        e.contains("train_state.json") && e.contains("epochs_done = 99") && e.contains("2 epochs"),
        "{e}"
    );
}

#[test]
fn a_nan_loss_stops_training_naming_epoch_and_batch() {
    let _rng = torch_rng();
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = tiny_config(&tmp.path().join("cache"));
    cfg.train.lr = 1e30;
    cfg.train.steps_per_epoch = 20;
    let e = train_embedding(&request(&tmp.path().join("m"), cfg)).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.starts_with("loss is NaN at epoch 1, batch ") || msg.contains("loss is inf at epoch 1"),
        "{msg}"
    );
    assert!(msg.contains("last good checkpoint"), "{msg}");
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dst = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), dst).unwrap();
        }
    }
}

#[test]
fn sets_that_cannot_train_are_refused_with_the_reason() {
    let _rng = torch_rng();
    let tmp = tempfile::tempdir().unwrap();
    // every frame one surgeme
    let root = tmp.path().join("one-gesture");
    copy_dir(tiny_root(), &root);
    for e in std::fs::read_dir(root.join("Suturing/transcriptions")).unwrap() {
        std::fs::write(e.unwrap().path(), "1 100000 G3\n").unwrap();
    }
    let mut req = request(&tmp.path().join("m1"), tiny_config(&tmp.path().join("c1")));
    req.root = root;
    let e = train_embedding(&req).unwrap_err().to_string();
    assert!(e.contains("1 surgeme") && e.contains("at least two"), "{e}");
    // one trial per surgeon: the paper split holds every trial out
    let root = tmp.path().join("one-trial");
    synth(&root, 1);
    let mut req = request(&tmp.path().join("m2"), tiny_config(&tmp.path().join("c2")));
    req.root = root;
    let e = train_embedding(&req).unwrap_err().to_string();
    assert!(e.contains("leaves no training trials"), "{e}");
    // a LOSO fold whose Test.txt is empty
    let root = tmp.path().join("empty-fold");
    copy_dir(tiny_root(), &root);
    let fold = root.join("Experimental_setup/Suturing/unBalanced/GestureClassification/SuperTrialOut/1_Out/itr_1/Test.txt");
    std::fs::write(&fold, "").unwrap();
    let mut cfg = tiny_config(&tmp.path().join("c3"));
    cfg.data.split = "loso:1".into();
    let mut req = request(&tmp.path().join("m3"), cfg);
    req.root = root;
    let e = train_embedding(&req).unwrap_err().to_string();
    assert!(e.contains("leaves no test trials"), "{e}");
}

#[test]
fn checkpoints_that_disagree_with_their_weights_fail_naming_the_tensor() {
    let _rng = torch_rng();
    let tmp = tempfile::tempdir().unwrap();
    let good = tmp.path().join("good");
    let mut cfg = tiny_config(&tmp.path().join("cache"));
    (cfg.train.epochs, cfg.train.steps_per_epoch) = (1, 1);
    train_embedding(&request(&good, cfg)).unwrap();
    let toml_of = |d: &Path| std::fs::read_to_string(d.join(checkpoint::MODEL_TOML)).unwrap();
    let variant = |name: &str, edit: &dyn Fn(&Path)| -> String {
        let d = tmp.path().join(name);
        copy_dir(&good, &d);
        edit(&d);
        load_embedding(&d, tch::Device::Cpu)
            .unwrap_err()
            .to_string()
    };
    // a shape in model.toml that the weights do not have
    let e = variant("shape", &|d| {
        let t = toml_of(d).replace("head_fc = 16", "head_fc = 24");
        std::fs::write(d.join(checkpoint::MODEL_TOML), t).unwrap();
    });
    assert!(
        e.contains("head.embedding.weight") && e.contains("[32, 16]") && e.contains("[32, 24]"),
        "{e}"
    );
    // a class map of one class
    let e = variant("classes", &|d| {
        let t = toml_of(d);
        let start = t.find("classes = [").unwrap();
        let end = start + t[start..].find(']').unwrap() + 1;
        let t = format!("{}classes = [\"IDLE\"]{}", &t[..start], &t[end..]);
        std::fs::write(d.join(checkpoint::MODEL_TOML), t).unwrap();
    });
    assert!(e.contains("fewer than two"), "{e}");
    // weights changed after the model was written
    let e = variant("changed", &|d| {
        let mut b = std::fs::read(d.join(checkpoint::EMBED_FILE)).unwrap();
        let n = b.len();
        b[n - 1] ^= 0xff;
        std::fs::write(d.join(checkpoint::EMBED_FILE), b).unwrap();
    });
    assert!(e.contains("weights changed"), "{e}");
    // a tensor missing from the weights (the hash updated to match)
    let e = variant("missing", &|d| {
        let w = d.join(checkpoint::EMBED_FILE);
        let mut t: Vec<(String, tch::Tensor)> = tch::Tensor::read_safetensors(&w).unwrap();
        t.retain(|(k, _)| k != "head.fc.bias");
        tch::Tensor::write_safetensors(&t, &w).unwrap();
        let sha = checkpoint::sha256_file(&w).unwrap();
        let m = read_model(d).unwrap();
        let text = toml_of(d).replace(&m.embed.sha256, &sha);
        std::fs::write(d.join(checkpoint::MODEL_TOML), text).unwrap();
    });
    assert!(e.contains("tensor head.fc.bias is missing"), "{e}");
    // no weights at all, and no model.toml
    let e = variant("noweights", &|d| {
        std::fs::remove_file(d.join(checkpoint::EMBED_FILE)).unwrap()
    });
    assert!(e.contains("embed part is missing"), "{e}");
    let e = variant("notamodel", &|d| {
        std::fs::remove_file(d.join(checkpoint::MODEL_TOML)).unwrap()
    });
    assert!(e.contains("not a model directory"), "{e}");
}

#[test]
fn images_of_the_wrong_shape_or_dtype_are_errors_not_panics() {
    let _rng = torch_rng();
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(&tmp.path().join("cache"));
    let net = m2v_model::nets::EmbeddingNet::new(
        &m2v_model::nets::NetSpec::from_config(&cfg.model),
        tch::Device::Cpu,
    )
    .unwrap();
    let opts = |k| (k, tch::Device::Cpu);
    for (t, what) in [
        (
            tch::Tensor::zeros([1, 24, 32, 4], opts(tch::Kind::Uint8)),
            "4 channels",
        ),
        (
            tch::Tensor::zeros([1, 24, 32, 3], opts(tch::Kind::Float)),
            "float dtype",
        ),
        (
            tch::Tensor::zeros([24, 32, 3], opts(tch::Kind::Uint8)),
            "no batch dimension",
        ),
        (
            tch::Tensor::zeros([0, 24, 32, 3], opts(tch::Kind::Uint8)),
            "empty batch",
        ),
        (
            tch::Tensor::zeros([2, 48, 64, 3], opts(tch::Kind::Uint8)),
            "wrong size",
        ),
    ] {
        let e = net.embed_images(&t).unwrap_err().to_string();
        assert!(
            e.starts_with("images: expected (N, 24, 32, 3) u8"),
            "{what}: {e}"
        );
    }
    let e = net.forward_t(
        &tch::Tensor::zeros([1, 3, 24, 31], opts(tch::Kind::Float)),
        false,
    );
    assert!(e.unwrap_err().to_string().contains("(N, 3, 24, 32) f32"));
    assert!(m2v_model::nets::images_from_rgb8(&[0; 10], 1, 4, 4).is_err());
}

#[test]
fn the_pipeline_adds_segmenter_semi_and_pose_parts() {
    let _rng = torch_rng();
    use m2v_train::pipeline::{StageRequest, stage_pose, stage_segmenter, stage_semi};
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("m");
    let mut cfg = tiny_config(&tmp.path().join("cache"));
    cfg.data.labelled = "1".parse().unwrap();
    (
        cfg.segmenter.hidden,
        cfg.segmenter.window,
        cfg.segmenter.batch,
        cfg.segmenter.steps,
    ) = (8, 16, 4, 10);
    (cfg.semi.max_rounds, cfg.semi.epochs, cfg.semi.top_k) = (2, 1, 20);
    (cfg.pose.steps, cfg.pose.batch) = (10, 32);
    train_embedding(&request(&dir, cfg.clone())).unwrap();
    let req = StageRequest {
        dir: dir.clone(),
        root: tiny_root().to_owned(),
        config: cfg.clone(),
        commit: "test".into(),
        progress: false,
    };
    // a model without a segmenter says how to get one, and only when it is asked for
    let e = checkpoint::load_segmenter(&dir, tch::Device::Cpu)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--stage segmenter"), "{e}");
    let e = checkpoint::load_pose(&dir, tch::Device::Cpu)
        .unwrap_err()
        .to_string();
    assert!(e.contains("--stage pose"), "{e}");
    let s = stage_segmenter(&req).unwrap();
    assert!(
        (0.0..=1.0).contains(&s.test_accuracy) && s.labelled_trials == 1,
        "{s:?}"
    );
    let before = read_model(&dir).unwrap();
    let semi = stage_semi(&req).unwrap();
    assert!(
        !semi.rounds.is_empty() && semi.rounds.len() <= 2,
        "{semi:?}"
    );
    assert_eq!(semi.rounds[0].changed, 1.0);
    assert!(
        semi.rounds
            .iter()
            .all(|r| r.kept_frames > 0 && (0.0..=1.0).contains(&r.pseudo_agreement))
    );
    let after = read_model(&dir).unwrap();
    assert_ne!(
        before.id, after.id,
        "the rounds replaced the embedding and the segmenter"
    );
    assert!(dir.join("semi/supervised/embed.safetensors").is_file());
    let p = stage_pose(&req).unwrap();
    assert!(
        p.test.rmse_cm.iter().all(|x| x.is_finite()) && p.test.frames > 0,
        "{p:?}"
    );
    let (m, seg) = checkpoint::load_segmenter(&dir, tch::Device::Cpu).unwrap();
    let (_, pose) = checkpoint::load_pose(&dir, tch::Device::Cpu).unwrap();
    assert_eq!((seg.spec.window, pose.nets.len()), (16, 1));
    assert_eq!(m.id, checkpoint::model_id(&m));
    assert!(m.segmenter.is_some() && m.pose.is_some());
    // semi-supervision without unlabelled trials is refused
    let all = tmp.path().join("all");
    let mut c2 = cfg;
    c2.data.labelled = "all".parse().unwrap();
    train_embedding(&request(&all, c2.clone())).unwrap();
    let r2 = StageRequest {
        dir: all,
        config: c2,
        ..req
    };
    stage_segmenter(&r2).unwrap();
    let e = stage_semi(&r2).unwrap_err().to_string();
    assert!(e.contains("needs unlabelled trials"), "{e}");
}

/// A validation run (`data.holdout = "validation"`) fits on the training trials outside
/// the validation part, watches and scores that part, records the split's three parts,
/// and never opens a test trial (no frame cache of one is built); a split without a
/// validation part is refused for it.
#[test]
fn a_validation_run_holds_out_the_validation_part_and_never_opens_test() {
    let _rng = torch_rng();
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn3");
    synth(&root, 3);
    let cache = tmp.path().join("cache");
    let mut c = tiny_config(&cache);
    c.data.holdout = Holdout::Validation;
    c.train.epochs = 1;
    let out = tmp.path().join("val");
    let r = train_embedding(&TrainRequest::new(
        root,
        out.clone(),
        c.clone(),
        "test".into(),
    ))
    .unwrap();
    let m = read_model(&out).unwrap();
    let t = &m.training;
    assert_eq!(t.train_trials, ["Suturing_B001", "Suturing_C001"]);
    assert_eq!(t.validation_trials, ["Suturing_B002", "Suturing_C002"]);
    assert_eq!(t.test_trials, ["Suturing_B003", "Suturing_C003"]);
    assert_eq!(t.config.data.holdout, Holdout::Validation);
    // the final 1-NN scored the validation frames: two trials, both cameras
    let eval: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("embed_eval.json")).unwrap())
            .unwrap();
    assert_eq!(
        eval["test_frames"].as_u64().unwrap() as usize,
        r.test_frames
    );
    let cached: Vec<String> = walk(&cache);
    assert!(
        cached.iter().any(|f| f.contains("B002")),
        "the validation trials were read: {cached:?}"
    );
    assert!(
        !cached.iter().any(|f| f.contains("003")),
        "a test trial was opened: {cached:?}"
    );
    // a split whose surgeons have one training trial each has no validation part
    let e = train_embedding(&request(&tmp.path().join("none"), c)).unwrap_err();
    assert!(e.to_string().contains("has no validation part"), "{e}");
}

fn walk(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        } else {
            out.push(p.display().to_string());
        }
    }
    out
}
