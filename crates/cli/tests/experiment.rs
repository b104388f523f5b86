//! `m2v experiment table1 | pose | labeled-fraction` at the process boundary, on a tiny
//! synthetic set at the smallest sizes: every cell computed, JSON + markdown + PNG
//! written, a rerun recomputes nothing, an interrupted cell is redone, other settings
//! are refused.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{m2v, m2v_ok};
use std::path::Path;

fn is_png(p: &Path) {
    let b = std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert!(
        b.len() > 2000 && b.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{}: not a drawn PNG ({} bytes)",
        p.display(),
        b.len()
    );
}

/// `args` with the column list of the first Table I run replaced by `columns`.
fn with_columns<'a>(args: &[&'a str], columns: &'a str) -> Vec<&'a str> {
    let mut v = args.to_vec();
    let i = v.iter().position(|s| *s == "knn,hmm,hsmm,crf,rnn").unwrap();
    v[i] = columns;
    v
}

/// Every trained embedding of these tests at the smallest size that still trains (32x24
/// frames, a narrow backbone and head): the tests check what the experiments write and
/// resume, not what they score, and at the `--quick` size the convolutions took minutes.
const TINY: [&str; 8] = [
    "--embed-set",
    "model.size=32x24",
    "--embed-set",
    "model.head_channels=16",
    "--embed-set",
    "model.head_fc=32",
    "--embed-set",
    "model.small_channels=[8,8,16,16,16]",
];

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn table1_cells_resume_and_refuse_other_settings() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "160x120", 31);
    let out = tmp.path().join("t1");
    let cache = tmp.path().join("cache");
    let args = |epochs: &'static str| -> Vec<String> {
        [
            "experiment",
            "table1",
            "--root",
            root.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--cache",
            cache.to_str().unwrap(),
            "--quick",
            "--quick-epochs",
            epochs,
            "--rnn-steps",
            "4",
            "--rows",
            "ipca,images,m2v",
            "--columns",
            "knn,hmm,hsmm,crf,rnn",
        ]
        .iter()
        .chain(TINY.iter())
        .map(|s| (*s).to_owned())
        .collect()
    };
    let a1 = args("1");
    let a: Vec<&str> = a1.iter().map(String::as_str).collect();
    let text = m2v_ok(&a);
    assert!(
        text.contains("| **M2V** |") && text.contains("(0.829)"),
        "{text}"
    );
    let t = json(&out.join("table1.json"));
    for row in ["ipca", "images", "m2v"] {
        for col in ["knn", "hmm", "hsmm", "crf", "rnn"] {
            let acc = t["cells"][row][col]["mean"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&acc), "{row} {col}: {t}");
        }
    }
    assert_eq!(t["test_trials"], 2);
    assert!(t["cells"]["tcc"].is_null());
    assert!(
        std::fs::read_to_string(out.join("table1.md"))
            .unwrap()
            .contains("| **iPCA** |")
    );
    for f in ["fig1_tsne.png", "fig2_ribbons.png", "fig3_confusion.png"] {
        is_png(&out.join("figures").join(f));
    }
    // the embeddings are in the m2v embed format, the predictions m2v eval's input
    let cell = out.join("cells/m2v/seed0");
    assert!(cell.join("embed/embed.json").is_file());
    let v = json(&cell.join("hsmm.json"));
    assert_eq!(v["trials"], 2);

    // a rerun computes nothing; an interrupted cell (a leftover .partial) is redone
    let hmm = out.join("cells/ipca/seed0/hmm.json");
    let before = std::fs::metadata(&hmm).unwrap().modified().unwrap();
    std::fs::remove_file(out.join("cells/ipca/seed0/knn.json")).unwrap();
    std::fs::remove_dir_all(out.join("cells/ipca/seed0/pred-knn")).unwrap();
    std::fs::create_dir_all(out.join("cells/ipca/seed0/pred-knn.partial")).unwrap();
    std::fs::write(out.join("cells/ipca/seed0/pred-knn.partial/junk.csv"), "x").unwrap();
    m2v_ok(&a);
    assert_eq!(std::fs::metadata(&hmm).unwrap().modified().unwrap(), before);
    assert!(out.join("cells/ipca/seed0/knn.json").is_file());
    assert!(!out.join("cells/ipca/seed0/pred-knn.partial").exists());
    assert!(!out.join("cells/ipca/seed0/pred-knn/junk.csv").exists());
    let t2 = json(&out.join("table1.json"));
    assert_eq!(t["cells"], t2["cells"]);

    // a run of one column over the same OUT keeps every cell in the table (nothing lost)
    let one = with_columns(&a, "hmm");
    let text = m2v_ok(&one);
    let t3 = json(&out.join("table1.json"));
    assert_eq!(t["cells"], t3["cells"], "{text}");

    // other settings in the same directory are refused
    let a2 = args("2");
    let b: Vec<&str> = a2.iter().map(String::as_str).collect();
    let (ok, _, err) = m2v(&b);
    assert!(!ok && err.contains("other settings"), "{err}");
    // so is another biLSTM recipe (its cells would differ), and noise must be >= 0;
    // the recipe's own noise (0.2) is the same settings
    let mut z = a.clone();
    z.extend(["--rnn-noise", "0.1"]);
    let (ok, _, err) = m2v(&z);
    assert!(!ok && err.contains("other settings"), "{err}");
    let x = json(&out.join("experiment.json"));
    assert_eq!(x["rnn"]["input_noise"], 0.2, "{x}");
    let mut same = with_columns(&a, "knn");
    same.extend(["--rnn-noise", "0.2"]);
    m2v_ok(&same);
    z.truncate(z.len() - 2);
    z.push("--rnn-noise=-1");
    let (ok, _, err) = m2v(&z);
    assert!(
        !ok && err.contains("--rnn-noise") && err.contains("a number in [0, 1]"),
        "{err}"
    );
    // so is another embedding (--embed-set); settings it may not make are named
    let mut e = a.clone();
    e.extend(["--embed-set", "loss.mining=random"]);
    let (ok, _, err) = m2v(&e);
    assert!(!ok && err.contains("other settings"), "{err}");
    for (set, says) in [
        ("loss.minning=random", "minning"),
        ("loss.kind=npairs", "the experiment sets those per cell"),
        ("augment.brightness=5", "augment.brightness"),
        ("mining", "expected KEY=VALUE"),
    ] {
        let mut e = a.clone();
        e.extend(["--embed-set", set]);
        let (ok, _, err) = m2v(&e);
        assert!(!ok && err.contains(says), "{set}: {err}");
    }
    // ... and in an OUT of its own, it is every trained cell's, recorded as such
    let out_e = tmp.path().join("t1-random");
    let mut e = a.clone();
    let i = e.iter().position(|s| *s == out.to_str().unwrap()).unwrap();
    e[i] = out_e.to_str().unwrap();
    let i = e.iter().position(|s| *s == "ipca,images,m2v").unwrap();
    e[i] = "m2v";
    let i = e.iter().position(|s| *s == "knn,hmm,hsmm,crf,rnn").unwrap();
    e[i] = "knn";
    e.extend(["--embed-set", "loss.mining=random"]);
    m2v_ok(&e);
    let x = json(&out_e.join("experiment.json"));
    assert_eq!(x["embed_set"]["loss.mining"], "\"random\"", "{x}");
    let cfg = std::fs::read_to_string(out_e.join("cells/m2v/seed0/model/config.toml")).unwrap();
    assert!(cfg.contains("mining = \"random\""), "{cfg}");
    // a row that does not exist is named
    let mut c = a.clone();
    let i = c.iter().position(|s| *s == "ipca,images,m2v").unwrap();
    c[i] = "ipca,bogus";
    let (ok, _, err) = m2v(&c);
    assert!(!ok && err.contains("\"bogus\": not a row"), "{err}");
}

#[test]
fn pose_and_labeled_fraction_write_their_tables_and_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "160x120", 32);
    let cache = tmp.path().join("cache");
    let r = root.to_str().unwrap();
    let c = cache.to_str().unwrap();
    let pose = tmp.path().join("pose");
    let pose_args = |steps: &'static str| -> Vec<String> {
        [
            "experiment",
            "pose",
            "--root",
            r,
            "--out",
            pose.to_str().unwrap(),
            "--cache",
            c,
            "--quick",
            "--quick-epochs",
            "1",
            "--rnn-steps",
            "4",
            "--pose-steps",
            steps,
        ]
        .iter()
        .chain(TINY.iter())
        .map(|s| (*s).to_owned())
        .collect()
    };
    let p50 = pose_args("50");
    let text = m2v_ok(&p50.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(text.contains("| **M2V - Per** | 0.15 |"), "{text}");
    let x = json(&pose.join("experiment.json"));
    assert_eq!(x["pose_steps"], 50, "{x}");
    let t = json(&pose.join("table2.json"));
    for row in ["images-all", "m2v-all", "m2v-per"] {
        let cells = t["rows"][row].as_array().unwrap();
        assert_eq!(cells.len(), 2, "{row}");
        for cell in cells {
            let e = cell["rmse_cm"][0].as_f64().unwrap();
            assert!(e.is_finite() && e > 0.0, "{row}: {cell}");
        }
    }
    is_png(&pose.join("figures/fig4_pose.png"));
    // its cells were trained with 50 steps: another budget in the same OUT is refused
    let p60 = pose_args("60");
    let (ok, _, err) = m2v(&p60.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!ok && err.contains("other settings"), "{err}");

    let fr = tmp.path().join("fraction");
    let fraction: Vec<&str> = vec![
        "experiment",
        "labeled-fraction",
        "--root",
        r,
        "--out",
        fr.to_str().unwrap(),
        "--cache",
        c,
        "--quick",
        "--quick-epochs",
        "1",
        "--rnn-steps",
        "4",
        "--fractions",
        "1,all",
    ];
    let fraction = [&fraction[..], &TINY[..]].concat();
    let text = m2v_ok(&fraction);
    assert!(text.contains("| triplet-rnn-ss |"), "{text}");
    let f = json(&fr.join("fig5.json"));
    for m in [
        "triplet-rnn-ss",
        "triplet-rnn",
        "svtcn-rnn",
        "triplet-hmm",
        "svtcn-hmm",
    ] {
        let pts = f["methods"][m].as_array().unwrap();
        assert_eq!(pts.len(), 2, "{m}");
        assert_eq!(pts[0]["labelled_trials"], 1);
        assert_eq!(pts[1]["labelled_trials"], f["train_trials"]);
    }
    // with every trial labelled the semi-supervised method is the supervised one
    assert_eq!(
        f["methods"]["triplet-rnn-ss"][1]["mean"],
        f["methods"]["triplet-rnn"][1]["mean"]
    );
    assert!(fr.join("cells/m2v-f1/seed0/ss/semi.json").is_file());
    is_png(&fr.join("figures/fig5_labeled_fraction.png"));

    // another semi-supervised recipe in the same OUT: the supervised cells are reused,
    // its own cells and figure sit beside the first recipe's, which stay as they were
    let before = std::fs::read_to_string(fr.join("fig5.json")).unwrap();
    let mut recipe = fraction.clone();
    recipe.extend(["--semi-rounds", "2", "--semi-pseudo-segmenter"]);
    let text = m2v_ok(&recipe);
    assert!(text.contains("semi-supervised recipe r2-pseudo"), "{text}");
    assert_eq!(
        std::fs::read_to_string(fr.join("fig5.json")).unwrap(),
        before
    );
    let g = json(&fr.join("fig5-r2-pseudo.json"));
    assert_eq!(g["semi"]["rounds"], 2);
    assert_eq!(g["semi"]["segmenter_pseudo"], true);
    // ... and the [semi] table it ran with: the size's (1 epoch per round), changed
    assert_eq!(g["semi_config"]["max_rounds"], 2);
    assert_eq!(g["semi_config"]["epochs"], 1);
    assert_eq!(g["semi_config"]["segmenter_pseudo"], true);
    assert_eq!(g["methods"]["triplet-rnn"], f["methods"]["triplet-rnn"]);
    let semi = json(&fr.join("cells/m2v-f1/seed0/ss-r2-pseudo/semi.json"));
    let rounds = semi["rounds"].as_array().unwrap();
    assert!((1..=2).contains(&rounds.len()), "{semi}");
    assert!(rounds[0]["kept_frames"].as_u64().unwrap() > 0, "{semi}");
    is_png(&fr.join("figures/fig5_labeled_fraction-r2-pseudo.png"));

    // self-training of the biLSTM alone: the rounds keep the embedding
    let mut st = fraction.clone();
    st.extend(["--semi-epochs", "0"]);
    let (ok, _, err) = m2v(&st);
    assert!(!ok && err.contains("--semi-pseudo-segmenter"), "{err}");
    st.extend([
        "--semi-pseudo-segmenter",
        "--semi-min-confidence",
        "0.05",
        "--semi-top-k",
        "1000000",
    ]);
    let text = m2v_ok(&st);
    assert!(
        text.contains("semi-supervised recipe e0-pseudo-k1000000-c0.05"),
        "{text}"
    );
    let g = json(&fr.join("fig5-e0-pseudo-k1000000-c0.05.json"));
    assert_eq!(g["semi_config"]["epochs"], 0);
    assert_eq!(g["semi_config"]["min_confidence"], 0.05);
    assert_eq!(g["semi_config"]["top_k"], 1_000_000);
    let cell = fr.join("cells/m2v-f1/seed0");
    assert_eq!(
        std::fs::read(cell.join("ss-e0-pseudo-k1000000-c0.05/embed.safetensors")).unwrap(),
        std::fs::read(cell.join("model/embed.safetensors")).unwrap(),
        "the embedding changed"
    );
    let semi = json(&cell.join("ss-e0-pseudo-k1000000-c0.05/semi.json"));
    assert_eq!(semi["rounds"].as_array().unwrap().len(), 1, "{semi}");
    // the online causal figures: before the rounds, the supervised biLSTM's own
    assert_eq!(
        semi["supervised_test_accuracy_online_causal"],
        json(&cell.join("ss-e0-pseudo-k1000000-c0.05/segmenter.json"))["test_accuracy_online_causal"],
        "{semi}"
    );
    let online = semi["final_test_accuracy_online_causal"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&online), "{semi}");
    assert_eq!(
        semi["rounds"][0]["test_accuracy_online_causal"].as_f64(),
        Some(online)
    );
}

/// Issue 24: Table I under LOUO, the protocol of the JIGSAWS literature: one fold per
/// surgeon (a tiny set has two), each in its own OUT, then mean and spread over folds
/// beside the published figure.
#[test]
fn table1_louo_runs_a_fold_per_surgeon_and_averages_over_folds() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "160x120", 32);
    let out = tmp.path().join("louo");
    let text = m2v_ok(
        &[
            "experiment",
            "table1",
            "--protocol",
            "louo",
            "--root",
            root.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--cache",
            tmp.path().join("cache").to_str().unwrap(),
            "--quick",
            "--quick-epochs",
            "1",
            "--rnn-steps",
            "4",
            "--rows",
            "m2v",
            "--columns",
            "knn,rnn",
        ]
        .iter()
        .chain(TINY.iter())
        .copied()
        .collect::<Vec<_>>(),
    );
    assert!(
        text.contains("Table I under LOUO: 2 folds")
            && text.contains("| TCN (video), published | 0.817 | 86.6 | 0.910 |"),
        "{text}"
    );
    let t = json(&out.join("table1_louo.json"));
    assert_eq!(t["folds"], serde_json::json!([1, 2]));
    for col in ["knn", "rnn"] {
        let c = &t["cells"]["m2v"][col];
        let acc = c["accuracy"].as_array().unwrap();
        assert_eq!(acc.len(), 2, "{c}");
        let mean = (acc[0].as_f64().unwrap() + acc[1].as_f64().unwrap()) / 2.0;
        assert!((c["mean"].as_f64().unwrap() - mean).abs() < 1e-12, "{c}");
        assert!((0.0..=100.0).contains(&c["edit"].as_f64().unwrap()));
    }
    // each fold holds out one surgeon's two trials, and is an OUT of its own
    for k in [1, 2] {
        let fold = json(&out.join(format!("louo/fold{k}/table1.json")));
        assert_eq!(fold["test_trials"], 2, "fold {k}");
        let settings = json(&out.join(format!("louo/fold{k}/experiment.json")));
        assert_eq!(settings["split"], format!("louo:{k}"));
    }
}

/// Issue 24: `--paper` is the command for a user with JIGSAWS and a GPU. It needs the
/// ImageNet weights, says what it will run and how long that takes on one GPU, and
/// `--plan` stops there.
#[test]
fn table1_paper_says_its_plan_and_needs_the_imagenet_weights() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "64x48", 33);
    let out = tmp.path().join("paper");
    let weights = tmp.path().join("inception_v3_imagenet.safetensors");
    std::fs::write(&weights, b"not read by --plan").unwrap();
    let (r, o, w) = (
        root.to_str().unwrap(),
        out.to_str().unwrap(),
        weights.to_str().unwrap(),
    );
    let table1 = ["experiment", "table1", "--root", r, "--out", o];
    let (ok, _, err) = m2v(&[&table1[..], &["--paper"]].concat());
    assert!(
        !ok && err.contains("--weights FILE") && err.contains("export_torchvision.py"),
        "{err}"
    );
    let (ok, _, err) = m2v(&[&table1[..], &["--paper", "--quick"]].concat());
    assert!(!ok && err.contains("cannot be used with"), "{err}");
    let text = m2v_ok(&[&table1[..], &["--paper", "--plan", "--weights", w]].concat());
    assert!(
        text.contains("paper size: inception-v3 at 320x240")
            && text.contains("FC 2048 -> 32-D, 30 epochs")
            && text.contains("5 trained embedding(s) x 4 seed(s)")
            && text.contains("expected on one GPU:"),
        "{text}"
    );
    assert!(!out.join("cells").exists(), "--plan trains nothing");
}
