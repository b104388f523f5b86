//! Hostile inputs to the learning and evaluation commands (issue 22): each is refused
//! with one clear error naming the file and field, exit non-zero, before anything is
//! written or started.

#![allow(clippy::unwrap_used)]

mod common;

use common::{m2v, repo};
use std::path::{Path, PathBuf};

/// A copy of the shipped model with `edit` applied to its model.toml text.
fn model_with(tmp: &Path, name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let dir = common::copy_shipped_model(&tmp.join(name));
    let toml = dir.join("model.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    let edited = edit(&text);
    assert_ne!(edited, text, "{name}: the edit changed nothing");
    std::fs::write(&toml, edited).unwrap();
    dir
}

#[test]
fn model_toml_fields_are_checked_by_every_loader_and_by_model_info() {
    let tmp = tempfile::tempdir().unwrap();
    let bag = repo("bags/suturing_B001_3fps.mcap");
    type Edit = Box<dyn Fn(&str) -> String>;
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "fps0",
            Box::new(|t| t.replace("fps = 3.0", "fps = 0.0")),
            "fps = 0",
        ),
        (
            "fpsneg",
            Box::new(|t| t.replace("fps = 3.0", "fps = -3.0")),
            "fps = -3",
        ),
        (
            "std0",
            Box::new(|t| t.replace("std = [0.229, 0.224, 0.225]", "std = [0.0, 0.0, 0.0]")),
            "standard deviations finite and > 0",
        ),
        (
            "dupclass",
            Box::new(|t| t.replace("\"G10\", \"G11\"]", "\"G10\", \"G10\"]")),
            "G10 appears twice",
        ),
        (
            "huge",
            Box::new(|t| t.replace("input_width = 128", "input_width = 100000")),
            "input_height = 100000x96",
        ),
        (
            "dim0",
            Box::new(|t| t.replace("embedding_dim = 32", "embedding_dim = 0")),
            "embedding_dim = 0",
        ),
        (
            "classes10",
            Box::new(|t| t.replace("classes = 11", "classes = 10")),
            "[segmenter.net] classes = 10",
        ),
    ];
    for (name, edit, want) in cases {
        let dir = model_with(tmp.path(), name, edit);
        let d = dir.to_str().unwrap();
        let (ok, _, err) = m2v(&["model", "info", d]);
        assert!(!ok, "{name}: model info accepted it");
        assert!(
            err.contains("model.toml") && err.contains(want),
            "{name}: {err}"
        );
        let out = tmp.path().join(format!("pred-{name}"));
        let (ok, _, err) = m2v(&[
            "predict",
            "--model",
            d,
            "--bag",
            &bag,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!ok && err.contains(want), "{name}: predict: {err}");
        assert!(!out.exists(), "{name}: predict wrote {}", out.display());
    }
}

#[test]
fn model_info_exits_non_zero_when_a_part_does_not_match() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = model_with(tmp.path(), "cut", |t| {
        t.replace("# Motion2Vec", "#  Motion2Vec")
    });
    let seg = dir.join("segmenter.safetensors");
    let bytes = std::fs::read(&seg).unwrap();
    std::fs::write(&seg, &bytes[..bytes.len() / 2]).unwrap();
    let (ok, out, err) = m2v(&["model", "info", dir.to_str().unwrap()]);
    assert!(!ok, "{out}");
    assert!(out.contains("CHANGED"), "{out}");
    assert!(err.contains("do not match model.toml"), "{err}");
    std::fs::remove_file(dir.join("pose.safetensors")).unwrap();
    let (ok, _, err) = m2v(&["model", "info", dir.to_str().unwrap()]);
    assert!(!ok && err.contains("2 part(s)"), "{err}");
    // the shipped model itself is fine
    let (ok, _, err) = m2v(&["model", "info", &repo("models/suturing-quick")]);
    assert!(ok, "{err}");
}

#[test]
fn absurd_sizes_and_counts_are_refused_up_front() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("syn");
    let o = out.to_str().unwrap();
    for size in ["100000x100000", "4x20000"] {
        let (ok, _, err) = m2v(&["synth", "--out", o, "--size", size]);
        assert!(!ok && err.contains("at most 8192"), "{size}: {err}");
        assert!(!out.exists(), "{size}: synth left {o}");
    }
    let m = tmp.path().join("m");
    for (flags, want) in [
        (vec!["--batch", "100000000"], "train.batch = 100000000"),
        (vec!["--epochs", "1000000000"], "train.epochs = 1000000000"),
        (
            vec!["--size", "4096x4096", "--batch", "128"],
            "GiB of input alone",
        ),
    ] {
        let mut a = vec![
            "train",
            "--root",
            "/nonexistent",
            "--out",
            m.to_str().unwrap(),
            "--quick",
        ];
        a.extend(flags.iter().copied());
        let (ok, _, err) = m2v(&a);
        assert!(!ok && err.contains(want), "{flags:?}: {err}");
        assert!(!m.exists());
    }
    let cfg = tmp.path().join("threads.toml");
    let (ok, text, _) = m2v(&["train", "--show-default-config"]);
    assert!(ok && text.contains("threads = 0"), "{text}");
    std::fs::write(&cfg, text.replace("threads = 0", "threads = 100000")).unwrap();
    let (ok, _, err) = m2v(&[
        "train",
        "--root",
        "/nonexistent",
        "--out",
        m.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("train.threads = 100000"), "{err}");
}

#[test]
fn predict_refuses_flags_that_do_not_apply() {
    let tmp = tempfile::tempdir().unwrap();
    let model = repo("models/suturing-quick");
    let bag = repo("bags/suturing_B001_3fps.mcap");
    let out = tmp.path().join("p");
    let o = out.to_str().unwrap();
    let (ok, _, err) = m2v(&[
        "predict",
        "--model",
        &model,
        "--bag",
        &bag,
        "--surgeon",
        "Z",
        "--out",
        o,
    ]);
    assert!(
        !ok && err.contains("--surgeon Z") && err.contains("networks for all"),
        "{err}"
    );
    let (ok, _, err) = m2v(&[
        "predict",
        "--model",
        &model,
        "--root",
        "/x",
        "--surgeon",
        "B",
        "--out",
        o,
    ]);
    assert!(!ok && err.contains("--bag"), "{err}");
    let (ok, _, err) = m2v(&[
        "predict", "--model", &model, "--bag", &bag, "--trials", "all", "--out", o,
    ]);
    assert!(!ok && err.contains("--trials"), "{err}");
    // stamps every 1/3 s at --source-fps 1: three pairs at one frame number
    let (ok, _, err) = m2v(&[
        "predict",
        "--model",
        &model,
        "--bag",
        &bag,
        "--source-fps",
        "1",
        "--out",
        o,
    ]);
    assert!(
        !ok && err.contains("--source-fps 1") && err.contains("both at frame"),
        "{err}"
    );
    assert!(
        !out.join("suturing_B001_3fps.csv").exists(),
        "a CSV was written"
    );
}

#[test]
fn duplicate_trials_are_refused_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "64x48", 5);
    let out = tmp.path().join("emb");
    let (ok, _, err) = m2v(&[
        "embed",
        "--model",
        &repo("models/suturing-quick"),
        "--root",
        root.to_str().unwrap(),
        "--trials",
        "Suturing_B001,Suturing_B001",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("Suturing_B001 is named twice"), "{err}");
    assert!(!out.exists());
}

#[test]
fn eval_errors_say_what_happened() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "64x48", 6);
    let pred = tmp.path().join("pred");
    std::fs::create_dir_all(&pred).unwrap();
    // a pose value no arm reaches
    let header = m2v_eval::csv::header(&m2v_data::classes::ClassMap::suturing(), 0);
    let n_probs = 11;
    let mut row = String::from("0,0.000000,G1,REACH-N-R,1.0");
    row.push_str(&",0.1".repeat(n_probs));
    row.push_str(",1e308");
    row.push_str(&",0.0".repeat(15));
    std::fs::write(pred.join("Suturing_B001.csv"), format!("{header}\n{row}\n")).unwrap();
    let (ok, _, err) = m2v(&[
        "eval",
        "--pred",
        pred.to_str().unwrap(),
        "--root",
        root.to_str().unwrap(),
        "--trials",
        "present",
    ]);
    assert!(
        !ok && err.contains("psm1_x") && err.contains("is not a pose value"),
        "{err}"
    );
    // a missing directory is not an "existing file"
    let (ok, _, err) = m2v(&[
        "eval",
        "--pred",
        "/nonexistent/pred",
        "--root",
        root.to_str().unwrap(),
        "--json",
        tmp.path().join("e.json").to_str().unwrap(),
    ]);
    assert!(!ok && !err.contains("refusing to overwrite"), "{err}");
    // --json over an existing file is refused before anything is scored
    let json = tmp.path().join("there.json");
    std::fs::write(&json, "{}").unwrap();
    let (ok, _, err) = m2v(&[
        "eval",
        "--pred",
        "/nonexistent/pred",
        "--root",
        root.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("already exists"), "{err}");
}

#[test]
fn suite_outputs_are_checked_before_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let json = tmp.path().join("summary.json");
    std::fs::write(&json, "{}").unwrap();
    let (ok, _, err) = m2v(&[
        "suite",
        &repo("bags/suturing_B001_3fps.mcap"),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("already exists"), "{err}");
    let (ok, _, err) = m2v(&[
        "suite",
        &repo("bags/suturing_B001_3fps.mcap"),
        "--record",
        "/nonexistent/dir/out.mcap",
    ]);
    assert!(!ok && err.contains("cannot write there"), "{err}");
}

#[test]
fn damaged_caches_bad_trials_and_counts_beyond_the_set_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "64x48", 8);
    let r = root.to_str().unwrap();
    // a frame cache with bytes overwritten inside its body
    let cache = tmp.path().join("cache");
    let c = cache.to_str().unwrap();
    let build = ["data", "cache", "--root", r, "--size", "32x24", "--out", c];
    common::m2v_ok(&build);
    let text = common::m2v_ok(&["data", "cache", "--verify", "--out", c]);
    assert!(text.contains("8 of 8 frame caches"), "{text}");
    let f = cache.join("Suturing_B001_capture1.m2vc");
    let mut bytes = std::fs::read(&f).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid..mid + 5000].fill(0xAB);
    std::fs::write(&f, &bytes).unwrap();
    let (ok, _, err) = m2v(&["data", "cache", "--verify", "--out", c]);
    assert!(
        !ok && err.contains("Suturing_B001_capture1.m2vc") && err.contains("checksum"),
        "{err}"
    );
    // the cache command rebuilds it
    let text = common::m2v_ok(&build);
    assert!(text.contains("1 of them replacing"), "{text}");
    common::m2v_ok(&["data", "cache", "--verify", "--out", c]);
    // a trial that does not exist, more labelled trials than the split has
    let (ok, _, err) = m2v(&[
        "synth",
        "--drop-trial",
        "Suturing_Z009",
        "--out",
        tmp.path().join("s").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("--drop-trial Suturing_Z009: no such trial"),
        "{err}"
    );
    assert!(!tmp.path().join("s").exists());
    let m = tmp.path().join("m");
    let (ok, _, err) = m2v(&[
        "train",
        "--root",
        r,
        "--out",
        m.to_str().unwrap(),
        "--quick",
        "--labelled",
        "99",
    ]);
    assert!(
        !ok && err.contains("data.labelled") && err.contains("99 labelled trials"),
        "{err}"
    );
    assert!(!m.exists());
    // an empty config with a small batch: no complaint about the TCC loss it does not use
    let empty = tmp.path().join("empty.toml");
    std::fs::write(&empty, "").unwrap();
    let (ok, _, err) = m2v(&[
        "train",
        "--root",
        "/nonexistent",
        "--out",
        m.to_str().unwrap(),
        "--config",
        empty.to_str().unwrap(),
        "--batch",
        "16",
    ]);
    assert!(
        !ok && !err.contains("tcc_frames") && err.contains("/nonexistent"),
        "{err}"
    );
    // an empty transcription, a kinematics "file" that is a directory
    let task = root.join("Suturing");
    let pred = tmp.path().join("pred");
    std::fs::create_dir_all(&pred).unwrap();
    let header = m2v_eval::csv::header(&m2v_data::classes::ClassMap::suturing(), 0);
    let mut row = String::from("0,0.000000,G1,REACH-N-R,1.0");
    row.push_str(&",0.1".repeat(11));
    row.push_str(&",".repeat(16));
    std::fs::write(pred.join("Suturing_B001.csv"), format!("{header}\n{row}\n")).unwrap();
    std::fs::write(task.join("transcriptions/Suturing_B001.txt"), "").unwrap();
    let eval = [
        "eval",
        "--pred",
        pred.to_str().unwrap(),
        "--root",
        r,
        "--trials",
        "present",
    ];
    let (ok, _, err) = m2v(&eval);
    assert!(
        !ok && err.contains("empty transcription") && err.contains("Suturing_B001"),
        "{err}"
    );
    std::fs::remove_file(task.join("kinematics/AllGestures/Suturing_C002.txt")).unwrap();
    std::fs::create_dir(task.join("kinematics/AllGestures/Suturing_C002.txt")).unwrap();
    let (ok, _, err) = m2v(&eval);
    assert!(
        !ok && err.contains("Suturing_C002.txt") && err.contains("not a file"),
        "{err}"
    );
}
