//! The data commands at the process boundary: synth -> data info -> data calibrate ->
//! bag from-jigsaws -> bag info -> bag recover, and their errors.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::m2v;

#[test]
fn synth_info_calibrate_and_bags() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    let r = root.to_str().unwrap();
    let (ok, out, err) = m2v(&[
        "synth",
        "--out",
        r,
        "--surgeons",
        "2",
        "--trials",
        "2",
        "--stitches",
        "1",
        "--size",
        "64x48",
    ]);
    assert!(ok, "{err}");
    assert!(out.starts_with("wrote 4 trials"), "{out}");
    // a second run refuses to overwrite
    let (ok, _, err) = m2v(&["synth", "--out", r]);
    assert!(!ok && err.contains("already exists"), "{err}");

    let (ok, out, err) = m2v(&["data", "info", "--root", r]);
    assert!(ok, "{err}");
    assert!(
        out.contains("Suturing_C002")
            && out.contains("class histogram")
            && out.contains("PUSH-N-T"),
        "{out}"
    );
    assert!(
        out.contains("paper split: 2 train trials (4 videos), 2 test trials (4 videos)"),
        "{out}"
    );

    let json = tmp.path().join("cal.json");
    let (ok, out, err) = m2v(&[
        "data",
        "calibrate",
        "--root",
        r,
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("(a) 1-NN on raw"), "{out}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // the JSON is never overwritten
    let (ok, _, err) = m2v(&[
        "data",
        "calibrate",
        "--root",
        r,
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("refusing to overwrite"), "{err}");
    let (a, b) = (
        v["pixel_1nn_accuracy"].as_f64().unwrap(),
        v["kinematics_sequence_accuracy"].as_f64().unwrap(),
    );
    assert!((0.0..=1.0).contains(&a) && (0.0..=1.0).contains(&b));

    // the statistics beside real JIGSAWS', as a table and as JSON
    let (ok, out, err) = m2v(&["data", "stats", "--root", r]);
    assert!(ok, "{err}");
    for row in [
        "gestures per trial",
        "mean segment G3 (s)",
        "share IDLE",
        "transitions G2>G3 (per 39 trials)",
        "tool-tip speed p50 (mm/s)",
        "gripper angle p5 (rad)",
        "1-NN on standardised kinematics",
        "majority class",
    ] {
        assert!(out.contains(row), "{row}: {out}");
    }
    assert!(out.contains("statistics within their bounds"), "{out}");
    assert!(
        out.contains("gradient boosting on kinematics + deltas"),
        "{out}"
    );
    let (ok, out, err) = m2v(&[
        "data",
        "stats",
        "--root",
        r,
        "--python",
        "/nonexistent/python",
    ]);
    assert!(!ok && err.contains("/nonexistent/python"), "{out}{err}");
    let (ok, out, err) = m2v(&["data", "stats", "--root", r, "--python", "none"]);
    assert!(
        ok && out.contains("gradient boosting left out"),
        "{out}{err}"
    );
    let (ok, out, err) = m2v(&["data", "stats", "--root", r, "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["stats"]["trials"], 4);
    assert_eq!(v["real_jigsaws"]["majority_accuracy"], 0.347);
    assert!(v["checks"].as_array().unwrap().len() > 30);
    // the video twin of this set
    let twin = tmp.path().join("twin");
    let (ok, out, err) = m2v(&[
        "synth",
        "--motion-from",
        r,
        "--out",
        twin.to_str().unwrap(),
        "--size",
        "64x48",
    ]);
    assert!(ok, "{err}");
    assert!(out.starts_with("wrote the video twin of 4 trials"), "{out}");
    let (ok, out, err) = m2v(&["data", "info", "--root", twin.to_str().unwrap()]);
    assert!(ok && out.contains("Suturing_C002"), "{out}{err}");
    let (ok, _, err) = m2v(&[
        "synth",
        "--motion-from",
        r,
        "--out",
        twin.to_str().unwrap(),
        "--trials",
        "3",
    ]);
    assert!(!ok && err.contains("cannot be used with"), "{err}");

    let cache = tmp.path().join("cache");
    let (ok, out, err) = m2v(&[
        "data",
        "cache",
        "--root",
        r,
        "--size",
        "32x24",
        "--out",
        cache.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(out.contains("wrote 8 cache files"), "{out}");
    // again: every cache is current and kept; one cut to 100 bytes is rebuilt; another
    // size onto the same directory is refused, naming the file, and overwrites nothing
    let first = std::fs::read_dir(&cache)
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "m2vc"))
        .unwrap();
    let bytes = std::fs::read(&first).unwrap();
    std::fs::write(&first, &bytes[..100]).unwrap();
    let c = cache.to_str().unwrap();
    let (ok, out, err) = m2v(&["data", "cache", "--root", r, "--size", "32x24", "--out", c]);
    assert!(ok, "{err}");
    assert!(
        out.contains("wrote 1 cache files (1 of them replacing damaged or stale ones), kept 7"),
        "{out}"
    );
    assert_eq!(std::fs::read(&first).unwrap(), bytes);
    // a trial edited (or a set regenerated) at the same path: its caches are stale, rebuilt
    let tr = root.join("Suturing/transcriptions/Suturing_C002.txt");
    let text = std::fs::read_to_string(&tr).unwrap();
    let first_label = text.split_whitespace().nth(2).unwrap().to_owned();
    let other = if first_label == "G2" { "G5" } else { "G2" };
    std::fs::write(&tr, text.replacen(&first_label, other, 1)).unwrap();
    let (ok, out, err) = m2v(&["data", "cache", "--root", r, "--size", "32x24", "--out", c]);
    assert!(ok, "{err}");
    assert!(
        out.contains("wrote 2 cache files (2 of them replacing damaged or stale ones), kept 6"),
        "{out}"
    );
    let (ok, _, err) = m2v(&["data", "cache", "--root", r, "--size", "64x48", "--out", c]);
    assert!(
        !ok && err.contains("built at 32x24") && err.contains("nothing was overwritten"),
        "{err}"
    );

    let bag = tmp.path().join("b001.mcap");
    let (ok, out, err) = m2v(&[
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
    assert!(out.contains("Suturing_B001:"), "{out}");
    let (ok, out, _) = m2v(&["bag", "info", bag.to_str().unwrap(), "--json"]);
    assert!(ok);
    let info: serde_json::Value = serde_json::from_str(&out).unwrap();
    let topics = info["topics"].as_array().unwrap();
    assert_eq!(topics.len(), 11);
    let n = topics[0]["count"].as_u64().unwrap();
    assert!(
        topics.iter().all(|t| t["count"].as_u64() == Some(n)),
        "every topic has one message per frame"
    );

    // a truncated copy: info names the file and offset, recover restores the complete chunks
    let bytes = std::fs::read(&bag).unwrap();
    let cut = tmp.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let (ok, _, err) = m2v(&["bag", "info", cut.to_str().unwrap()]);
    assert!(!ok && err.contains("cut.mcap: at byte offset"), "{err}");
    // this cut leaves no complete chunk (the bag is one chunk): recover says so, exits
    // non-zero and leaves no output, so that a retry does not meet "already exists"
    let fixed = tmp.path().join("fixed.mcap");
    let (ok, _, err) = m2v(&[
        "bag",
        "recover",
        cut.to_str().unwrap(),
        fixed.to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("no message could be recovered"),
        "{err}"
    );
    assert!(!fixed.exists());
    // an existing output is refused and kept
    std::fs::write(&fixed, b"mine").unwrap();
    let (ok, _, err) = m2v(&[
        "bag",
        "recover",
        cut.to_str().unwrap(),
        fixed.to_str().unwrap(),
    ]);
    assert!(!ok && err.contains("already exists"), "{err}");
    assert_eq!(std::fs::read(&fixed).unwrap(), b"mine");

    // unknown trial and a bad size are clear errors
    let (ok, _, err) = m2v(&[
        "bag",
        "from-jigsaws",
        "--root",
        r,
        "--trial",
        "Suturing_Z009",
        "--out",
        "x.mcap",
    ]);
    assert!(!ok && err.contains("no trial Suturing_Z009"), "{err}");
    let (ok, _, err) = m2v(&["synth", "--out", "y", "--size", "63x48"]);
    assert!(!ok && err.contains("even"), "{err}");
}

#[test]
fn from_jigsaws_all_is_resumable_and_bad_trials_are_named() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    let r = root.to_str().unwrap();
    common::synth(&root, 1, 3, "64x48", 5);
    // one trial's kinematics emptied: skipped and named, the others converted
    let kin = root.join("Suturing/kinematics/AllGestures/Suturing_B002.txt");
    std::fs::write(&kin, "").unwrap();
    let out = tmp.path().join("bags");
    let o = out.to_str().unwrap();
    let (ok, stdout, err) = m2v(&["bag", "from-jigsaws", "--root", r, "--all", "--out", o]);
    assert!(!ok, "{stdout}");
    assert!(
        err.contains("1 trial(s) not converted")
            && err.contains("Suturing_B002")
            && err.contains("no kinematics rows"),
        "{err}"
    );
    assert!(
        out.join("Suturing_B001.mcap").is_file() && out.join("Suturing_B003.mcap").is_file(),
        "{stdout}\n{err}\n{:?}",
        std::fs::read_dir(&out).map(|d| d.map(|e| e.map(|e| e.file_name())).collect::<Vec<_>>())
    );
    assert!(
        !out.join("Suturing_B002.mcap").exists()
            && !out.join("Suturing_B002.partial.mcap").exists()
    );
    // a partial output of an interrupted run is redone, complete ones are kept
    std::fs::write(out.join("Suturing_B002.partial.mcap"), b"cut short").unwrap();
    let before = std::fs::metadata(out.join("Suturing_B001.mcap"))
        .unwrap()
        .modified()
        .unwrap();
    let (ok, stdout, err) = m2v(&["bag", "from-jigsaws", "--root", r, "--all", "--out", o]);
    assert!(!ok);
    assert!(
        stdout.contains("Suturing_B001.mcap exists: kept"),
        "{stdout}"
    );
    assert!(!out.join("Suturing_B002.partial.mcap").exists(), "{err}");
    let after = std::fs::metadata(out.join("Suturing_B001.mcap"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after);
    // one trial onto an existing output: refused before anything is decoded
    let (ok, _, err) = m2v(&[
        "bag",
        "from-jigsaws",
        "--root",
        r,
        "--trial",
        "Suturing_B001",
        "--out",
        out.join("Suturing_B003.mcap").to_str().unwrap(),
    ]);
    assert!(
        !ok && err.contains("already exists") && err.contains("nothing was decoded"),
        "{err}"
    );
    // info prints the channel's own message encoding
    let (ok, info, _) = m2v(&[
        "bag",
        "info",
        out.join("Suturing_B001.mcap").to_str().unwrap(),
    ]);
    assert!(ok && info.contains("Serialization Format: cdr"), "{info}");
}

#[test]
fn data_info_says_undecodable_with_ffprobes_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 1, 1, "64x48", 3);
    let video = root.join("Suturing/video/Suturing_B001_capture1.avi");
    std::fs::write(&video, "not a video").unwrap();
    let (ok, out, err) = m2v(&["data", "info", "--root", root.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(
        out.contains("undecodable (") && out.contains("ffprobe cannot read it"),
        "{out}"
    );
    std::fs::remove_file(&video).unwrap();
    let (_, out, _) = m2v(&["data", "info", "--root", root.to_str().unwrap()]);
    assert!(out.contains("missing"), "{out}");
}

#[test]
fn a_recording_without_metadata_is_named_and_reindexed() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("syn");
    common::synth(&root, 1, 1, "160x120", 4);
    let dir = tmp.path().join("rec");
    let d = dir.to_str().unwrap();
    let (ok, _, err) = m2v(&[
        "bag",
        "from-jigsaws",
        "--root",
        root.to_str().unwrap(),
        "--trial",
        "Suturing_B001",
        "--out",
        d,
    ]);
    assert!(ok, "{err}");
    let (_, info_before, _) = m2v(&["bag", "info", d, "--json"]);
    let before: serde_json::Value = serde_json::from_str(&info_before).unwrap();
    // a complete storage file whose metadata.yaml is gone: indexed as it is
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let (ok, _, err) = m2v(&["bag", "info", d]);
    assert!(!ok && err.contains("m2v bag reindex"), "{err}");
    let (ok, out, err) = m2v(&["bag", "reindex", d]);
    assert!(ok && out.contains("wrote"), "{err}");
    let (ok, info, err) = m2v(&["bag", "info", d, "--json"]);
    assert!(ok, "{err}");
    let after: serde_json::Value = serde_json::from_str(&info).unwrap();
    assert_eq!(after["message_count"], before["message_count"]);
    let (ok, _, err) = m2v(&["bag", "reindex", d]);
    assert!(!ok && err.contains("already exists"), "{err}");

    // SIGKILLed: no metadata.yaml, the storage file cut short: the complete chunks are
    // recovered beside it (the original is kept) and indexed
    std::fs::remove_file(dir.join("metadata.yaml")).unwrap();
    let mcap = dir.join("rec.mcap");
    let bytes = std::fs::read(&mcap).unwrap();
    std::fs::write(&mcap, &bytes[..bytes.len() * 3 / 4]).unwrap();
    let (ok, out, err) = m2v(&["bag", "reindex", d]);
    assert!(ok && out.contains("unfinished; recovered"), "{out}{err}");
    assert!(dir.join("rec.reindexed.mcap").is_file() && mcap.is_file());
    let (ok, info, err) = m2v(&["bag", "info", d, "--json"]);
    assert!(ok, "{err}");
    let cut: serde_json::Value = serde_json::from_str(&info).unwrap();
    let n = cut["message_count"].as_u64().unwrap();
    assert!(
        n > 0 && n < before["message_count"].as_u64().unwrap(),
        "{info}"
    );
}

/// Issue 24: the default generator is as hard to read as real JIGSAWS Suturing, not
/// easier, on two seeds: every bound of `m2v data stats`, the two classifiers within 0.03
/// of real (1-NN 0.813, gradient boosting 0.908), tool-tip speed percentiles within 25 %.
#[test]
fn the_default_generator_reads_as_hard_as_real_jigsaws_on_two_seeds() {
    let tmp = tempfile::tempdir().unwrap();
    for seed in ["2020", "777"] {
        let root = tmp.path().join(format!("k{seed}"));
        let r = root.to_str().unwrap();
        let (ok, _, err) = m2v(&["synth", "--out", r, "--seed", seed, "--no-video"]);
        assert!(ok, "{err}");
        let (ok, out, err) = m2v(&["data", "stats", "--root", r, "--json"]);
        assert!(ok, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let checks = v["checks"].as_array().unwrap();
        let out_of_bounds: Vec<_> = checks.iter().filter(|c| c["ok"] != true).collect();
        assert!(out_of_bounds.is_empty(), "seed {seed}: {out_of_bounds:?}");
        for name in [
            "1-NN on standardised kinematics",
            "gradient boosting on kinematics + deltas",
            "tool-tip speed p10 (mm/s)",
        ] {
            assert!(checks.iter().any(|c| c["name"] == name), "{name}");
        }
        let gb = v["stats"]["gradient_boosting_accuracy"].as_f64().unwrap();
        assert!((gb - 0.908).abs() <= 0.03, "seed {seed}: {gb}");
    }
}
