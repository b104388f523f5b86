//! The learning commands at the process boundary: train -> model info -> embed (twice, in
//! fresh processes: the same bytes), and their refusals.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::m2v;

const TINY: &str = r#"
[data]
eval_frames = 64
eval_reference_frames = 128
[model]
size = "32x24"
small_channels = [4, 8, 8, 8, 8]
head_channels = 8
head_fc = 16
[loss]
classes_per_batch = 4
tcc_frames = 8
[train]
epochs = 2
steps_per_epoch = 3
batch = 16
threads = 1
[segmenter]
hidden = 8
window = 16
batch = 4
steps = 10
[pose]
steps = 10
batch = 32
"#;

#[test]
fn train_info_embed_round_trip() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    let r = root.to_str().unwrap();
    common::synth(&root, 2, 2, "64x48", 2020);
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let cache = tmp.path().join("cache");
    let model = tmp.path().join("model");
    let (c, ca, mo) = (
        cfg.to_str().unwrap(),
        cache.to_str().unwrap(),
        model.to_str().unwrap(),
    );
    let (ok, out, err) = m2v(&[
        "train", "--root", r, "--out", mo, "--config", c, "--cache", ca,
    ]);
    assert!(ok, "{err}");
    assert!(
        out.starts_with("embedding: model ") && out.contains("1-NN frame accuracy"),
        "{out}"
    );
    assert!(
        out.contains("\nsegmenter: test frame accuracy") && out.contains("\npose (M2V-all)"),
        "{out}"
    );
    assert!(
        !out.contains("semi-supervised"),
        "every trial labelled: no rounds\n{out}"
    );
    // never overwritten
    let (ok, _, err) = m2v(&[
        "train", "--root", r, "--out", mo, "--config", c, "--cache", ca,
    ]);
    assert!(!ok && err.contains("already exists"), "{err}");

    let (ok, out, err) = m2v(&["model", "info", mo]);
    assert!(ok, "{err}");
    assert!(
        out.contains("small backbone, input 32x24 at 3 fps")
            && out.contains("Classes:      11 (IDLE G1 G2 G3 G4 G5 G6 G8 G9 G10 G11)")
            && out.contains("2 train (2 labelled), 2 test")
            && out.contains(": ok)"),
        "{out}"
    );
    let (ok, out, _) = m2v(&["model", "info", mo, "--json"]);
    assert!(ok);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(j["training"]["loss"], "triplet");

    let (e1, e2) = (tmp.path().join("e1"), tmp.path().join("e2"));
    for e in [&e1, &e2] {
        let (ok, out, err) = m2v(&[
            "embed",
            "--model",
            mo,
            "--root",
            r,
            "--trials",
            "all",
            "--out",
            e.to_str().unwrap(),
            "--cache",
            ca,
        ]);
        assert!(ok, "{err}");
        assert!(out.starts_with("embedded 4 trials"), "{out}");
    }
    for t in ["Suturing_B001", "Suturing_C002"] {
        let a = std::fs::read(e1.join(format!("{t}.npy"))).unwrap();
        let b = std::fs::read(e2.join(format!("{t}.npy"))).unwrap();
        assert_eq!(
            a, b,
            "{t}: fresh processes give the same embeddings, bit for bit"
        );
        let (rows, cols, data) = m2v_model::npy::decode_f32(&a).unwrap();
        let frames =
            m2v_model::npy::decode_i64(&std::fs::read(e1.join(format!("{t}_frames.npy"))).unwrap())
                .unwrap();
        assert_eq!((cols, frames.len()), (32, rows));
        assert_eq!(&frames[..3], &[0, 10, 20]);
        let norm: f32 = data[..32].iter().map(|x| x * x).sum::<f32>().sqrt();
        assert!((norm - 1.0).abs() < 1e-5, "{norm}");
    }
    let idx: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(e1.join("embed.json")).unwrap()).unwrap();
    assert_eq!(
        (idx["camera"].as_str(), idx["dim"].as_i64()),
        (Some("fused"), Some(32))
    );
    // the test trials of the model's split; an existing output is refused
    let (ok, out, err) = m2v(&[
        "embed",
        "--model",
        mo,
        "--root",
        r,
        "--trials",
        "test",
        "--out",
        tmp.path().join("e3").to_str().unwrap(),
        "--cache",
        ca,
        "--camera",
        "left",
    ]);
    assert!(ok && out.starts_with("embedded 2 trials"), "{out}{err}");
    let (ok, _, err) = m2v(&[
        "embed",
        "--model",
        mo,
        "--root",
        r,
        "--out",
        e1.to_str().unwrap(),
        "--cache",
        ca,
    ]);
    assert!(!ok && err.contains("already exists"), "{err}");
    let (ok, _, err) = m2v(&[
        "embed",
        "--model",
        mo,
        "--root",
        r,
        "--trials",
        "Suturing_Z009",
        "--out",
        tmp.path().join("e4").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("no trial Suturing_Z009"), "{err}");

    // predict on a trial and on the bag made from it: the same labels, for every policy
    let bag = tmp.path().join("b001.mcap");
    let (ok, _, err) = m2v(&[
        "bag",
        "from-jigsaws",
        "--root",
        r,
        "--trial",
        "Suturing_B001",
        "--out",
        bag.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let column = |csv: &std::path::Path, name: &str| -> Vec<String> {
        let text = std::fs::read_to_string(csv).unwrap();
        let mut lines = text.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let k = head.iter().position(|h| *h == name).unwrap();
        lines
            .map(|l| l.split(',').nth(k).unwrap().to_owned())
            .collect()
    };
    let policies: [&[&str]; 3] = [
        &[],
        &["--policy", "online"],
        &["--policy", "online", "--look-ahead", "8"],
    ];
    for (i, extra) in policies.iter().enumerate() {
        let (p1, p2) = (
            tmp.path().join(format!("p{i}a")),
            tmp.path().join(format!("p{i}b")),
        );
        let mut a = vec![
            "predict",
            "--model",
            mo,
            "--root",
            r,
            "--trials",
            "Suturing_B001",
            "--out",
            p1.to_str().unwrap(),
            "--cache",
            ca,
        ];
        a.extend(extra.iter().copied());
        let (ok, out, err) = m2v(&a);
        assert!(ok && out.starts_with("predicted 1 trials"), "{out}{err}");
        let mut b = vec![
            "predict",
            "--model",
            mo,
            "--bag",
            bag.to_str().unwrap(),
            "--out",
            p2.to_str().unwrap(),
        ];
        b.extend(extra.iter().copied());
        let (ok, out, err) = m2v(&b);
        assert!(ok, "{out}{err}");
        let (ta, tb) = (p1.join("Suturing_B001.csv"), p2.join("b001.csv"));
        assert_eq!(column(&ta, "frame"), column(&tb, "frame"), "{extra:?}");
        assert_eq!(
            column(&ta, "gesture"),
            column(&tb, "gesture"),
            "{extra:?}: trial and bag labels"
        );
        // the same pixels give the same embeddings, up to the last printed digit:
        // libtorch's CPU kernels may sum in another order from run to run (one run
        // printed -0.271270 and -0.271271 for the same frame)
        let (ea, eb) = (column(&ta, "e0"), column(&tb, "e0"));
        assert_eq!(ea.len(), eb.len(), "{extra:?}: the same embeddings");
        for (i, (a, b)) in ea.iter().zip(&eb).enumerate() {
            let (x, y): (f64, f64) = (a.parse().unwrap(), b.parse().unwrap());
            assert!(
                (x - y).abs() <= 1e-5,
                "{extra:?}: the same embeddings, frame {i}: {a} vs {b}"
            );
        }
        let text = std::fs::read_to_string(&ta).unwrap();
        let head = text.lines().next().unwrap();
        assert!(
            head.starts_with("frame,time_s,gesture,surgeme,confidence,p_IDLE,p_G1,"),
            "{head}"
        );
        assert!(
            head.contains(
                ",p_G11,psm1_x,psm1_y,psm1_z,psm1_qx,psm1_qy,psm1_qz,psm1_qw,psm1_jaw,psm2_x,"
            ) && head.ends_with(",e30,e31"),
            "{head}"
        );
        assert!(
            column(&ta, "psm2_jaw")
                .iter()
                .all(|v| v.parse::<f64>().is_ok())
        );
    }
    let (ok, _, err) = m2v(&[
        "predict",
        "--model",
        mo,
        "--bag",
        bag.to_str().unwrap(),
        "--out",
        tmp.path().join("p9").to_str().unwrap(),
        "--policy",
        "online",
        "--look-ahead",
        "64",
    ]);
    assert!(!ok && err.contains("64"), "{err}");
    let (ok, _, err) = m2v(&[
        "predict",
        "--model",
        mo,
        "--bag",
        bag.to_str().unwrap(),
        "--out",
        tmp.path().join("p10").to_str().unwrap(),
        "--look-ahead",
        "3",
    ]);
    assert!(
        !ok && err.contains("--look-ahead applies to --policy online"),
        "{err}"
    );
    // a bag without the stereo topics is refused, naming what it has
    let mono = tmp.path().join("gestures.mcap");
    let mut w = m2v_bag::BagWriter::create_file(&mono, m2v_bag::WriteConfig::default()).unwrap();
    let ch = w
        .add_topic::<motion2vec_msgs::motion2vec::Segment>(
            "/jigsaws/gesture",
            &m2v_bag::Qos::default(),
        )
        .unwrap();
    w.write(ch, 0, &motion2vec_msgs::motion2vec::Segment::default())
        .unwrap();
    w.finish().unwrap();
    let (ok, _, err) = m2v(&[
        "predict",
        "--model",
        mo,
        "--bag",
        mono.to_str().unwrap(),
        "--out",
        tmp.path().join("p11").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains(
            "neither /stereo/left/image_raw nor /stereo/left/image_raw/compressed (it has: /jigsaws/gesture)"
        ),
        "{err}"
    );

    // the segmenter retrained under another recipe: model.toml records that recipe
    let cfg2 = tmp.path().join("tiny-causal.toml");
    std::fs::write(
        &cfg2,
        TINY.replace(
            "steps = 10\n[pose]",
            "steps = 5\ncausal_weight = 0.5\n[pose]",
        ),
    )
    .unwrap();
    let (ok, out, err) = m2v(&[
        "train",
        "--root",
        r,
        "--out",
        mo,
        "--config",
        cfg2.to_str().unwrap(),
        "--cache",
        ca,
        "--stage",
        "segmenter",
    ]);
    assert!(
        ok && out.contains("segmenter: test frame accuracy"),
        "{out}{err}"
    );
    let (ok, out, _) = m2v(&["model", "info", mo, "--json"]);
    assert!(ok);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let seg = &j["training"]["config"]["segmenter"];
    assert_eq!(
        (seg["steps"].as_u64(), seg["causal_weight"].as_f64()),
        (Some(5), Some(0.5)),
        "{seg}"
    );
}

#[test]
fn bad_flags_and_stages_are_refused_with_the_reason() {
    let (ok, out, _) = m2v(&["train", "--show-default-config"]);
    assert!(ok && out.contains("[loss]") && out.contains("margin = 0.2"));
    for (args, want) in [
        (vec!["--labelled", "0"], "at least one trial"),
        (vec!["--labelled", "nan"], "expected all"),
        (vec!["--epochs", "0"], "epochs"),
        (vec!["--size", "7x5"], "7x5"),
        (vec!["--loss", "contrastive"], "expected triplet"),
        (vec!["--stage", "everything"], "expected embed, segmenter"),
        (vec!["--split", "loso:7"], "loso folds are 1..=5"),
        (vec!["--quick", "--config", "x.toml"], "choose one"),
    ] {
        let mut a = vec!["train", "--root", "/nonexistent", "--out", "/nonexistent/m"];
        a.extend(args.iter().copied());
        let (ok, _, err) = m2v(&a);
        assert!(!ok && err.contains(want), "{args:?}: {err}");
    }
    let (ok, _, err) = m2v(&["model", "info", "/nonexistent"]);
    assert!(!ok && err.contains("not a model directory"), "{err}");
}

/// The semi-supervised stage's line: offline and online causal accuracy before and after
/// the rounds, as `semi.json` records them.
#[test]
fn train_with_unlabelled_trials_reports_the_rounds_offline_and_online() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "64x48", 2020);
    let cfg = tmp.path().join("tiny.toml");
    let semi = "[semi]\nmax_rounds = 1\nepochs = 0\nsegmenter_pseudo = true\ntop_k = 1000000\n";
    std::fs::write(&cfg, TINY.replace("[pose]", &format!("{semi}[pose]"))).unwrap();
    let model = tmp.path().join("model");
    let cache = tmp.path().join("cache");
    let train = |extra: &[&str]| {
        let mut args = vec![
            "train",
            "--root",
            root.to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
            "--cache",
            cache.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        m2v(&args)
    };
    let (ok, _, err) = train(&["--labelled", "1", "--stage", "embed"]);
    assert!(ok, "{err}");
    let (ok, o, err) = train(&["--stage", "segmenter"]);
    assert!(ok && o.contains(", 1 labelled trial, "), "{err}\n{o}");
    let (ok, o, err) = train(&["--stage", "semi"]);
    assert!(ok, "{err}\n{o}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("semi.json")).unwrap()).unwrap();
    let f = |k: &str| format!("{:.3}", j[k].as_f64().unwrap());
    let want = format!(
        "semi-supervised: test frame accuracy {} -> {} in 1 round, online causal {} -> {} (",
        f("supervised_test_accuracy"),
        f("final_test_accuracy"),
        f("supervised_test_accuracy_online_causal"),
        f("final_test_accuracy_online_causal"),
    );
    assert!(o.starts_with(&want), "{o}\nwanted: {want}");
}

/// `m2v train --crossfit 2`: two members, each a whole model directory whose embedding
/// trained outside its fold; `m2v predict` on the ensemble gives each frame the mean of
/// the members' class probabilities, and what reads one model refuses the ensemble
/// naming a member.
#[test]
fn crossfit_trains_members_and_predict_averages_their_probabilities() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    // 3 trials per surgeon: 001 and 002 train (folds 1 and 2 of 2), 003 is the test trial
    common::synth(&root, 2, 3, "64x48", 2020);
    let cfg = tmp.path().join("tiny.toml");
    std::fs::write(&cfg, TINY).unwrap();
    let (r, c) = (root.to_str().unwrap(), cfg.to_str().unwrap());
    let cache = tmp.path().join("cache");
    let ca = cache.to_str().unwrap();
    let ens = tmp.path().join("ens");
    let e = ens.to_str().unwrap();
    let train = |extra: &[&str]| {
        let mut a = vec![
            "train", "--root", r, "--out", e, "--config", c, "--cache", ca,
        ];
        a.extend_from_slice(extra);
        m2v(&a)
    };
    let (ok, out, err) = train(&["--crossfit", "2"]);
    assert!(ok, "{err}");
    assert!(
        out.starts_with("member fold-1:\nembedding: model ")
            && out.contains("\nmember fold-2:\nembedding: model ")
            && out.matches("\nsegmenter: test frame accuracy").count() == 2
            && out.contains("\nensemble: 2 cross-fitted members in "),
        "{out}"
    );
    // each member's embedding trained on the other fold's trials only: 2 of the 4
    let (ok, out, err) = m2v(&["model", "info", e, "--json"]);
    assert!(ok, "{err}");
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        j["ensemble"]["members"],
        serde_json::json!(["fold-1", "fold-2"])
    );
    for (k, m) in j["members"].as_array().unwrap().iter().enumerate() {
        let t = &m["training"];
        assert_eq!(t["config"]["data"]["crossfit"], format!("{}/2", k + 1));
        assert_eq!(t["train_trials"].as_array().unwrap().len(), 4, "{t}");
    }
    let used = |k: usize| -> u64 {
        let p = ens.join(format!("fold-{k}/embed_eval.json"));
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v["reference_frames"].as_u64().unwrap()
    };
    let (ok, whole, _) = m2v(&["model", "info", e]);
    assert!(ok && whole.starts_with("Ensemble:") && whole.contains("Cross-fit:    fold 2/2"));
    assert!(used(1) > 0 && used(2) > 0 && used(1) != used(2), "{whole}");

    // interrupted, then resumed: the same members, and the ensemble once they label
    let part = tmp.path().join("part");
    let pa = part.to_str().unwrap();
    let resumable = |extra: &[&str]| {
        let mut a = vec![
            "train",
            "--root",
            r,
            "--out",
            pa,
            "--config",
            c,
            "--cache",
            ca,
            "--crossfit",
            "2",
        ];
        a.extend_from_slice(extra);
        m2v(&a)
    };
    // (the first stage alone starts a new ensemble as the whole pipeline does)
    let (ok, out, err) = resumable(&["--stage", "embed", "--stop-after-epochs", "1"]);
    assert!(
        ok && out.contains("fold-1, fold-2 without a segmenter yet"),
        "{out}{err}"
    );
    assert!(!part.join("ensemble.toml").exists());
    let (ok, out, err) = resumable(&["--resume"]);
    assert!(
        ok && out.contains("\nensemble: 2 cross-fitted members"),
        "{out}{err}"
    );
    for k in [1, 2] {
        let id = |d: &std::path::Path| {
            let t = std::fs::read_to_string(d.join(format!("fold-{k}/model.toml"))).unwrap();
            t.lines()
                .find(|l| l.starts_with("id = "))
                .unwrap()
                .to_owned()
        };
        assert_eq!(id(&part), id(&ens), "fold-{k}: resumed as if never stopped");
    }

    // never over an existing ensemble; folds are --crossfit's alone
    let (ok, _, err) = train(&["--crossfit", "2"]);
    assert!(!ok && err.contains("refusing to overwrite"), "{err}");
    let cf = tmp.path().join("cf.toml");
    std::fs::write(&cf, TINY.replace("[model]", "crossfit = \"1/2\"\n[model]")).unwrap();
    let (ok, _, err) = m2v(&[
        "train",
        "--root",
        r,
        "--out",
        "/nonexistent/m",
        "--config",
        cf.to_str().unwrap(),
        "--crossfit",
        "2",
    ]);
    assert!(!ok && err.contains("leave data.crossfit out"), "{err}");
    let (ok, _, err) = train(&["--crossfit", "1"]);
    assert!(!ok && err.contains("--crossfit"), "{err}");

    for policy in ["offline", "online"] {
        let pred = |model: &str, name: &str| {
            let d = tmp.path().join(format!("{name}-{policy}"));
            let (ok, _, err) = m2v(&[
                "predict",
                "--model",
                model,
                "--root",
                r,
                "--out",
                d.to_str().unwrap(),
                "--cache",
                ca,
                "--policy",
                policy,
                "--no-pose",
            ]);
            assert!(ok, "{err}");
            d
        };
        let whole = pred(e, "ens");
        let members = [
            pred(ens.join("fold-1").to_str().unwrap(), "m1"),
            pred(ens.join("fold-2").to_str().unwrap(), "m2"),
        ];
        for t in ["Suturing_B003", "Suturing_C003"] {
            let read = |d: &std::path::Path| -> (Vec<String>, Vec<Vec<f64>>) {
                let text = std::fs::read_to_string(d.join(format!("{t}.csv"))).unwrap();
                let mut lines = text.lines();
                let head: Vec<&str> = lines.next().unwrap().split(',').collect();
                let g = head.iter().position(|h| *h == "gesture").unwrap();
                let p: Vec<usize> = (0..head.len())
                    .filter(|&i| head[i].starts_with("p_"))
                    .collect();
                let (mut gs, mut ps) = (Vec::new(), Vec::new());
                for l in lines {
                    let f: Vec<&str> = l.split(',').collect();
                    gs.push(f[g].to_owned());
                    ps.push(p.iter().map(|&i| f[i].parse().unwrap()).collect());
                }
                (gs, ps)
            };
            let (g, p) = read(&whole);
            let (a, b) = (read(&members[0]).1, read(&members[1]).1);
            assert!(!p.is_empty() && p.len() == a.len() && p.len() == b.len());
            for i in 0..p.len() {
                for c in 0..p[i].len() {
                    let mean = (a[i][c] + b[i][c]) / 2.0;
                    assert!(
                        (p[i][c] - mean).abs() < 2e-6,
                        "{t} row {i}: {} vs {mean}",
                        p[i][c]
                    );
                }
                let best = (0..p[i].len()).fold(0, |m, c| if p[i][c] > p[i][m] { c } else { m });
                let classes = [
                    "IDLE", "G1", "G2", "G3", "G4", "G5", "G6", "G8", "G9", "G10", "G11",
                ];
                assert_eq!(g[i], classes[best], "{t} row {i}");
            }
        }
    }
    let (ok, _, err) = m2v(&[
        "embed",
        "--model",
        e,
        "--root",
        r,
        "--out",
        tmp.path().join("emb").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("an ensemble of 2 models") && err.contains("fold-1"),
        "{err}"
    );
    // the nodes run one model: the suite refuses before starting anything
    let bag = common::repo("bags/suturing_B001_3fps.mcap");
    let (ok, _, err) = m2v(&["demo", "--model", e, "--bag", &bag]);
    assert!(
        !ok && err.contains("an ensemble of 2 models") && err.contains("pass a member"),
        "{err}"
    );
}
