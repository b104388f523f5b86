//! The shipped model (`models/suturing-quick`, made by the commands in models/README.md)
//! loads with every part intact, segments the shipped bag above a floor, and labels the
//! bag exactly as it labels the trial the bag was made from.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::Path;
mod common;

use common::repo;

use common::m2v_ok as m2v;

/// (frame, gesture) rows of a predictions CSV.
fn labels(csv: &Path) -> Vec<(usize, String)> {
    let text = std::fs::read_to_string(csv).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let mut f = l.split(',');
            let frame = f.next().unwrap().parse().unwrap();
            f.next();
            (frame, f.next().unwrap().to_owned())
        })
        .collect()
}

#[test]
fn the_shipped_model_segments_the_shipped_bag() {
    let model = repo("models/suturing-quick");
    let bag = repo("bags/suturing_B001_3fps.mcap");
    let info = m2v(&["model", "info", &model]);
    assert!(
        info.contains(": ok)") && !info.contains("MISSING") && !info.contains("CHANGED"),
        "{info}"
    );
    assert!(
        info.contains("segmenter segmenter.safetensors") && info.contains("pose pose.safetensors"),
        "{info}"
    );

    let tmp = tempfile::tempdir().unwrap();
    let pb = tmp.path().join("bag");
    m2v(&[
        "predict",
        "--model",
        &model,
        "--bag",
        &bag,
        "--out",
        pb.to_str().unwrap(),
    ]);
    let from_bag = labels(&pb.join("suturing_B001_3fps.csv"));
    // the bag's ground truth, by source frame
    let file = m2v_bag::BagFile::open(Path::new(&bag)).unwrap();
    let b = file.bag().unwrap();
    let truth: BTreeMap<usize, String> = b
        .messages()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/jigsaws/gesture")
        .map(|m| {
            let s: motion2vec_msgs::motion2vec::Segment = m.decode().unwrap();
            (
                (s.header.stamp.to_nanos() as f64 * 30.0 / 1e9).round() as usize,
                s.gesture,
            )
        })
        .collect();
    let right = from_bag
        .iter()
        .filter(|(f, g)| truth.get(f) == Some(g))
        .count();
    let acc = right as f64 / from_bag.len() as f64;
    // one label per stereo pair of the bag
    let pairs = b
        .topics()
        .iter()
        .find(|t| t.topic == motion2vec_msgs::topics::LEFT_IMAGE)
        .map_or(0, |t| t.count as usize);
    assert_eq!(from_bag.len(), pairs);
    assert!(
        acc >= FLOOR,
        "frame accuracy on the shipped bag {acc:.3} < {FLOOR}"
    );

    // the trial the bag came from (bags/README.md's source set): the same labels
    let src = tmp.path().join("bagsrc");
    let s = src.to_str().unwrap();
    common::synth(&src, 2, 2, "160x120", 2020);
    let pt = tmp.path().join("trial");
    m2v(&[
        "predict",
        "--model",
        &model,
        "--root",
        s,
        "--trials",
        "Suturing_B001",
        "--out",
        pt.to_str().unwrap(),
        "--cache",
        tmp.path().join("cache").to_str().unwrap(),
    ]);
    assert_eq!(labels(&pt.join("Suturing_B001.csv")), from_bag);

    // m2v eval scores the trial's CSV against its transcription: the same accuracy
    let json = tmp.path().join("eval.json");
    let out = m2v(&[
        "eval",
        "--pred",
        pt.to_str().unwrap(),
        "--root",
        s,
        "--trials",
        "Suturing_B001",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.starts_with("1 trials, "), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["trials"], 1);
    assert_eq!(v["frames"], pairs);
    assert!((v["accuracy"].as_f64().unwrap() - acc).abs() < 1e-12, "{v}");
    let edit = v["edit"].as_f64().unwrap();
    assert!((0.0..=100.0).contains(&edit), "{v}");
    for k in ["f1@10", "f1@25", "f1@50"] {
        assert!((0.0..=1.0).contains(&v[k].as_f64().unwrap()), "{k}: {v}");
    }
    assert!(v["f1@10"].as_f64().unwrap() >= v["f1@50"].as_f64().unwrap());
    // the paper split's test trials by default: the missing ones are named, nothing scored
    let (ok, _, err) = common::m2v(&["eval", "--pred", pt.to_str().unwrap(), "--root", s]);
    assert!(
        !ok && err.contains("no predictions of") && err.contains("nothing scored"),
        "{err}"
    );
    assert!(v["pose"]["rmse_cm"][0].as_f64().unwrap() > 0.0, "{v}");
    assert_eq!(v["per_trial"]["Suturing_B001"]["frames"], pairs);

    // bad predictions name the file and the row
    let csv = std::fs::read_to_string(pt.join("Suturing_B001.csv")).unwrap();
    let bad = tmp.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    std::fs::write(
        bad.join("Suturing_B001.csv"),
        lines[..lines.len() / 2].join("\n"),
    )
    .unwrap();
    let (ok, _, err) = common::m2v(&[
        "eval",
        "--pred",
        bad.to_str().unwrap(),
        "--root",
        s,
        "--trials",
        "present",
    ]);
    assert!(!ok && err.contains("differ in length"), "{err}");
    let mut far = lines.clone();
    let last = far.len() - 1;
    let moved = far[last].replacen(far[last].split(',').next().unwrap(), "99999", 1);
    far[last] = &moved;
    std::fs::write(bad.join("Suturing_B001.csv"), far.join("\n")).unwrap();
    let (ok, _, err) = common::m2v(&[
        "eval",
        "--pred",
        bad.to_str().unwrap(),
        "--root",
        s,
        "--trials",
        "present",
    ]);
    assert!(
        !ok && err.contains(&format!(
            "Suturing_B001.csv:{}: frame 99999 is not in Suturing_B001",
            last + 1
        )),
        "{err}"
    );
}

/// Frame accuracy the shipped model must reach on the shipped bag (measured: see models/README.md).
const FLOOR: f64 = 0.6;
