//! The video twin (`m2v synth --motion-from`) of the generator's own output: the same
//! frame counts, the files copied unchanged, and the tools drawn where the source's
//! kinematics put them, in both cameras.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_data::formats::{self, Arm, ArmState};
use m2v_data::layout::Dataset;
use m2v_data::video::{FrameReader, probe};
use m2v_synth::twin::{self, WorkspaceMap};
use m2v_synth::{Stage, SynthConfig, generate, render};

fn source(dir: &std::path::Path) -> std::path::PathBuf {
    let root = dir.join("src");
    let cfg = SynthConfig {
        surgeons: 1,
        trials: 2,
        stitches: 1,
        width: 64,
        height: 48,
        seed: 5,
        ..SynthConfig::default()
    };
    generate(&cfg, &root, |_, _| {}).unwrap();
    root
}

#[test]
fn the_twin_of_a_set_has_its_frames_files_and_tool_positions() {
    let tmp = tempfile::tempdir().unwrap();
    let src = source(tmp.path());
    let out = tmp.path().join("twin");
    let report = twin::twin(&src, &out, 160, 120, 9, |_, _| {}).unwrap();
    assert!(report.skipped.is_empty(), "{:?}", report.skipped);
    assert_eq!(report.trials.len(), 2);
    let ds = Dataset::open(&src, "Suturing").unwrap();
    let stage = Stage::new(160, 120, 30.0).unwrap();
    let cams = twin::cameras(&stage);
    for (i, t) in ds.trials.iter().enumerate() {
        // frame counts: the source's
        let n = probe(&t.video[0]).unwrap().frames;
        for c in 1..=2 {
            let v = out.join(format!("Suturing/video/{}_capture{c}.avi", t.name));
            let info = probe(&v).unwrap();
            assert_eq!(
                (info.frames, info.width, info.height),
                (n, 160, 120),
                "{}",
                v.display()
            );
        }
        // kinematics and transcriptions copied byte for byte
        for rel in [
            format!("Suturing/kinematics/AllGestures/{}.txt", t.name),
            format!("Suturing/transcriptions/{}.txt", t.name),
        ] {
            assert_eq!(
                std::fs::read(src.join(&rel)).unwrap(),
                std::fs::read(out.join(&rel)).unwrap(),
                "{rel}"
            );
        }
        // the tools sit where the placed kinematics put them
        let d = ds.load(t).unwrap();
        let map = WorkspaceMap::fit(&d.kinematics).unwrap();
        let frames = twin::scene_frames(&stage, &d.kinematics, &d.labels, &map);
        assert_eq!(frames.len(), n);
        let mut far = 0;
        for (row, fr) in d.kinematics.iter().zip(&frames) {
            for (a, arm) in [Arm::PsmL, Arm::PsmR].into_iter().enumerate() {
                let placed = map.place(&ArmState::from_row(row, arm).position_m);
                let want = stage.world_from_cam * nalgebra::Point3::from(placed);
                let got = fr.tip_in_world[a].translation.vector;
                if (want.coords - got).norm() > 0.001 {
                    far += 1;
                }
                for cam in &cams {
                    let (u, v, _) = cam.project(&got).expect("in front of both cameras");
                    assert!(
                        (0.0..160.0).contains(&u) && (0.0..120.0).contains(&v),
                        "({u}, {v})"
                    );
                }
            }
        }
        assert!(
            far * 100 <= frames.len() * 2,
            "{far} tool tips more than 1 mm off"
        );
        // and the video shows them there: frame 0 of both cameras is nearer, around each
        // projected tool tip, to a render of the scene than to one without the tools
        let (demo, rng) = twin::appearance(9, i);
        let mut empty = frames[0].clone();
        for a in 0..2 {
            for p in [&mut empty.wrist_in_world[a], &mut empty.rcm_in_world[a]] {
                *p += nalgebra::Vector3::new(0.0, 0.0, 5.0);
            }
            empty.tip_in_world[a].translation.vector.z += 5.0;
        }
        let mut render_rng = rng.clone();
        let mut decoded = Vec::new();
        for (c, cam) in cams.iter().enumerate() {
            let bg = render::background(cam, &demo);
            let (mut with, mut without) = (vec![0u8; 160 * 120 * 3], vec![0u8; 160 * 120 * 3]);
            let mut r2 = render_rng.clone();
            render::render(&frames[0], cam, &bg, &demo, &mut render_rng, &mut with);
            render::render(&empty, cam, &bg, &demo, &mut r2, &mut without);
            let v = out.join(format!("Suturing/video/{}_capture{}.avi", t.name, c + 1));
            let mut reader = FrameReader::open(&v, None).unwrap();
            assert!(reader.next_frame(&mut decoded).unwrap());
            for a in 0..2 {
                // a point of the dark wrist-to-tip segment, just behind the tip
                let tip = frames[0].tip_in_world[a].translation.vector;
                let p = tip + (frames[0].wrist_in_world[a] - tip) * 0.3;
                let (u, v, _) = cam.project(&p).unwrap();
                let (mut d_with, mut d_without) = (0.0, 0.0);
                for y in (v as usize).saturating_sub(1)..=(v as usize + 1).min(119) {
                    for x in (u as usize).saturating_sub(1)..=(u as usize + 1).min(159) {
                        for ch in 0..3 {
                            let k = (y * 160 + x) * 3 + ch;
                            d_with += (decoded[k] as f64 - with[k] as f64).abs();
                            d_without += (decoded[k] as f64 - without[k] as f64).abs();
                        }
                    }
                }
                assert!(
                    d_with < d_without,
                    "{} camera {c} arm {a}: the video at ({u:.0}, {v:.0}) is not the tool ({d_with} vs {d_without})",
                    t.name
                );
            }
        }
    }
    // the meta file and the splits are copied
    for rel in [
        "Suturing/meta_file_Suturing.txt",
        "Experimental_setup/Suturing/unBalanced/GestureClassification/UserOut/1_Out/itr_1/Test.txt",
    ] {
        assert_eq!(
            std::fs::read(src.join(rel)).unwrap(),
            std::fs::read(out.join(rel)).unwrap(),
            "{rel}"
        );
    }
    // never over an existing twin
    assert!(twin::twin(&src, &out, 160, 120, 9, |_, _| {}).is_err());
    let _ = formats::KINEMATICS_COLUMNS;
}

#[test]
fn bad_trials_are_named_and_skipped() {
    let tmp = tempfile::tempdir().unwrap();
    let src = source(tmp.path());
    let kin = |n: &str| src.join(format!("Suturing/kinematics/AllGestures/{n}.txt"));
    // B001: kinematics shorter than its transcription
    let text = std::fs::read_to_string(kin("Suturing_B001")).unwrap();
    let short: String = text.lines().take(100).map(|l| format!("{l}\n")).collect();
    std::fs::write(kin("Suturing_B001"), short).unwrap();
    // B002: tools that never move (a degenerate workspace)
    let text = std::fs::read_to_string(kin("Suturing_B002")).unwrap();
    let first = text.lines().next().unwrap().to_owned();
    let n = text.lines().count();
    std::fs::write(kin("Suturing_B002"), format!("{first}\n").repeat(n)).unwrap();
    let out = tmp.path().join("twin");
    let report = twin::twin(&src, &out, 64, 48, 1, |_, _| {}).unwrap();
    assert!(report.trials.is_empty(), "{report:?}");
    let why: Vec<String> = report
        .skipped
        .iter()
        .map(|s| format!("{}: {}", s.0, s.1))
        .collect();
    assert!(
        why[0].contains("Suturing_B001.txt:")
            && why[0].contains("run past the kinematics' 100 rows"),
        "{why:?}"
    );
    assert!(why[1].contains("degenerate workspace"), "{why:?}");
    assert!(
        !out.join("Suturing/kinematics/AllGestures/Suturing_B001.txt")
            .exists()
    );
    // a non-finite value names the file and line
    let mut text = std::fs::read_to_string(kin("Suturing_B002")).unwrap();
    text = text.replacen(first.split_whitespace().next().unwrap(), "nan", 1);
    std::fs::write(kin("Suturing_B002"), text).unwrap();
    let report = twin::twin(&src, &tmp.path().join("twin2"), 64, 48, 1, |_, _| {}).unwrap();
    let why = &report.skipped[1].1;
    assert!(
        why.contains("Suturing_B002.txt:1:") && why.contains("not a finite number"),
        "{why}"
    );
}
