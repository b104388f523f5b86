//! Sequence models on saved embeddings at the process boundary: `m2v embed` -> `m2v
//! seqmodel --kind hmm|hsmm|crf|knn|rnn` -> `m2v eval`, and their errors.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{m2v, m2v_ok, repo};

#[test]
fn every_sequence_model_on_embeddings_is_scored_by_eval() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 2, 2, "160x120", 31);
    let r = root.to_str().unwrap();
    let emb = tmp.path().join("emb");
    m2v_ok(&[
        "embed",
        "--model",
        &repo("models/suturing-quick"),
        "--root",
        r,
        "--trials",
        "all",
        "--out",
        emb.to_str().unwrap(),
        "--cache",
        tmp.path().join("cache").to_str().unwrap(),
    ]);
    let e = emb.to_str().unwrap();
    for (i, (kind, extra)) in [
        ("hmm", vec!["--states", "6", "--iters", "5"]),
        ("crf", vec!["--epochs", "3"]),
        ("knn", vec!["--k", "3"]),
        (
            "hsmm",
            vec![
                "--states",
                "6",
                "--iters",
                "5",
                "--hsmm-iters",
                "3",
                "--max-duration",
                "20",
            ],
        ),
        ("rnn", vec!["--rnn-steps", "4"]),
        // the segmenter node's policy, trained with the causal weight
        (
            "rnn",
            vec![
                "--rnn-steps",
                "4",
                "--rnn-causal-weight",
                "1",
                "--policy",
                "online",
            ],
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let out = tmp.path().join(format!("{kind}{i}"));
        let mut a = vec![
            "seqmodel",
            "--kind",
            kind,
            "--embed",
            e,
            "--root",
            r,
            "--out",
            out.to_str().unwrap(),
        ];
        a.extend(extra);
        let text = m2v_ok(&a);
        assert!(
            text.contains("on 2 training trials -> 2 test trials"),
            "{text}"
        );
        let json = tmp.path().join(format!("{kind}{i}.json"));
        m2v_ok(&[
            "eval",
            "--pred",
            out.to_str().unwrap(),
            "--root",
            r,
            "--json",
            json.to_str().unwrap(),
        ]);
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(v["trials"], 2, "{kind}: {v}");
        if i == 0 {
            // a reader that stopped reading (`m2v eval ... | head -1`) does not cost the file
            let (reader, writer) = std::io::pipe().unwrap();
            drop(reader);
            let closed = tmp.path().join("closed-stdout.json");
            let status = std::process::Command::new(common::M2V)
                .args([
                    "eval",
                    "--pred",
                    out.to_str().unwrap(),
                    "--root",
                    r,
                    "--json",
                ])
                .arg(&closed)
                .stdout(writer)
                .status()
                .unwrap();
            assert!(!status.success(), "stdout was closed: {status}");
            assert_eq!(
                std::fs::read_to_string(&closed).unwrap(),
                std::fs::read_to_string(&json).unwrap()
            );
        }
        let acc = v["accuracy"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&acc), "{kind}: {v}");
        // the biLSTM's CSVs carry its class probabilities (which an ensemble averages),
        // summing to 1, with the label their largest and its confidence that probability
        let csv = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| p.extension().is_some_and(|x| x == "csv"))
            .unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let p_cols: Vec<usize> = (0..header.len())
            .filter(|&i| header[i].starts_with("p_"))
            .collect();
        if kind == "rnn" {
            assert_eq!(p_cols.len(), 11, "{kind}: {header:?}");
            for line in lines {
                let f: Vec<&str> = line.split(',').collect();
                let p: Vec<f64> = p_cols.iter().map(|&i| f[i].parse().unwrap()).collect();
                assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-4, "{line}");
                let mut best = 0;
                for (i, x) in p.iter().enumerate() {
                    if *x > p[best] {
                        best = i;
                    }
                }
                assert_eq!(header[p_cols[best]], format!("p_{}", f[2]), "{line}");
                let conf: f64 = f[4].parse().unwrap();
                assert!((conf - p.iter().cloned().fold(0.0, f64::max)).abs() < 1e-5);
            }
        } else {
            assert!(p_cols.is_empty(), "{kind}: {header:?}");
        }
        // the output is never overwritten
        let (ok, _, err) = m2v(&a);
        assert!(!ok && err.contains("already exists"), "{err}");
    }
    // intervals from a seeded bootstrap over the trials, and a paired difference
    let (hmm, crf) = (tmp.path().join("hmm0"), tmp.path().join("crf1"));
    let json = tmp.path().join("boot.json");
    let boot = [
        "eval",
        "--pred",
        hmm.to_str().unwrap(),
        "--root",
        r,
        "--bootstrap",
        "200",
        "--seed",
        "3",
        "--baseline",
        crf.to_str().unwrap(),
    ];
    let mut with_json = boot.to_vec();
    with_json.extend(["--json", json.to_str().unwrap()]);
    let text = m2v_ok(&with_json);
    assert!(
        text.contains(
            "95 % intervals (200 bootstrap resamples of the 2 trials, seed 3): accuracy "
        ),
        "{text}"
    );
    assert!(
        text.contains(&format!("minus {} (paired", crf.display())),
        "{text}"
    );
    assert_eq!(m2v_ok(&boot), text, "the same seed, the same intervals");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let (a, lo, hi) = (
        v["accuracy"].as_f64().unwrap(),
        v["bootstrap"]["accuracy"]["lo"].as_f64().unwrap(),
        v["bootstrap"]["accuracy"]["hi"].as_f64().unwrap(),
    );
    assert!(lo <= a && a <= hi, "{v}");
    assert_eq!(v["bootstrap"]["accuracy"]["value"].as_f64().unwrap(), a);
    let d = &v["paired_difference"]["accuracy"];
    assert!(
        d["lo"].as_f64().unwrap() <= d["value"].as_f64().unwrap(),
        "{v}"
    );
    let (ok, _, err) = m2v(&[
        "eval",
        "--pred",
        hmm.to_str().unwrap(),
        "--root",
        r,
        "--seed",
        "1",
    ]);
    assert!(
        !ok && err.contains("--bootstrap"),
        "--seed without --bootstrap: {err}"
    );

    // the labelling policy is the biLSTM's; a look-ahead needs the online policy
    for (extra, why) in [
        (
            vec!["--kind", "knn", "--policy", "online"],
            "apply to --kind rnn",
        ),
        (
            vec!["--kind", "rnn", "--look-ahead", "3"],
            "--look-ahead applies to --policy online",
        ),
        (
            vec!["--kind", "rnn", "--policy", "centred"],
            "expected offline or online",
        ),
    ] {
        let mut a = vec!["seqmodel", "--embed", e, "--root", r, "--out"];
        let out = tmp.path().join("refused");
        a.push(out.to_str().unwrap());
        a.extend(extra);
        let (ok, _, err) = m2v(&a);
        assert!(!ok && err.contains(why), "{err}");
        assert!(!out.exists());
    }
    // embeddings of only some trials: a clear error
    let (ok, _, err) = m2v(&[
        "seqmodel",
        "--kind",
        "hmm",
        "--embed",
        tmp.path().to_str().unwrap(),
        "--root",
        r,
        "--out",
        tmp.path().join("x").to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("m2v embed --trials all"), "{err}");
    // more neighbours than reference frames
    let (ok, _, err) = m2v(&[
        "seqmodel",
        "--kind",
        "knn",
        "--k",
        "1000000",
        "--embed",
        e,
        "--root",
        r,
        "--out",
        tmp.path().join("k").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("--k 1000000") && err.contains("reference frames"),
        "{err}"
    );
    // a test trial without its embedding is named, not skipped
    let (_, test) = m2v_data::layout::Dataset::open(&root, "Suturing")
        .unwrap()
        .paper_split();
    std::fs::remove_file(emb.join(format!("{}.npy", test[0]))).unwrap();
    let (ok, _, err) = m2v(&[
        "seqmodel",
        "--kind",
        "knn",
        "--embed",
        e,
        "--root",
        r,
        "--out",
        tmp.path().join("m").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains(&test[0]) && err.contains("cannot be scored"),
        "{err}"
    );
    assert!(!tmp.path().join("m").exists());
}
