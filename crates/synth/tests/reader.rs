//! The reader on a hand-written fixture in the real JIGSAWS format (CRLF, trailing
//! spaces, empty meta fields, a missing trial, unequal video/kinematics lengths),
//! and on the generator's output (round trip, determinism).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_data::cache::{CacheFile, Frames, build};
use m2v_data::classes::Gesture;
use m2v_data::formats::{Arm, ArmState, Skill};
use m2v_data::layout::Dataset;
use m2v_data::video::{FrameWriter, probe};
use m2v_synth::{SynthConfig, generate};
use std::path::Path;

fn kin_row(i: usize) -> String {
    // 76 columns; PSM-L x grows with the row, rotation identity
    let mut v = vec![0.0f64; 76];
    for a in 0..4 {
        let c = a * 19;
        v[c] = i as f64 * 0.001;
        v[c + 3] = 1.0;
        v[c + 7] = 1.0;
        v[c + 11] = 1.0;
        v[c + 18] = -0.5;
    }
    v.iter()
        .map(|x| format!("{x:.6e}"))
        .collect::<Vec<_>>()
        .join("   ")
        + "  \r\n"
}

fn write_video(path: &Path, frames: usize) {
    let mut w = FrameWriter::create(path, 64, 48, 30.0).unwrap();
    for i in 0..frames {
        w.write_frame(&vec![(i * 5 % 256) as u8; 64 * 48 * 3])
            .unwrap();
    }
    w.finish().unwrap();
}

/// A tiny JIGSAWS tree with the dataset's quirks.
fn fixture(root: &Path) {
    let s = root.join("Suturing");
    for d in ["video", "kinematics/AllGestures", "transcriptions"] {
        std::fs::create_dir_all(s.join(d)).unwrap();
    }
    // B001: 40 kinematics rows, video of 38 frames (unequal lengths)
    std::fs::write(
        s.join("kinematics/AllGestures/Suturing_B001.txt"),
        (0..40).map(kin_row).collect::<String>(),
    )
    .unwrap();
    std::fs::write(
        s.join("transcriptions/Suturing_B001.txt"),
        "3 12 G1 \r\n13 30 G3 \r\n35 45 G6 \r\n",
    )
    .unwrap();
    write_video(&s.join("video/Suturing_B001_capture1.avi"), 38);
    write_video(&s.join("video/Suturing_B001_capture2.avi"), 38);
    // B002: equal lengths
    std::fs::write(
        s.join("kinematics/AllGestures/Suturing_B002.txt"),
        (0..31).map(kin_row).collect::<String>(),
    )
    .unwrap();
    std::fs::write(s.join("transcriptions/Suturing_B002.txt"), "1 31 G2\n").unwrap();
    write_video(&s.join("video/Suturing_B002_capture1.avi"), 31);
    write_video(&s.join("video/Suturing_B002_capture2.avi"), 31);
    // meta: tab separated with empty fields; B003 is listed but has no files
    std::fs::write(
        s.join("meta_file_Suturing.txt"),
        "Suturing_B001\t\tN\t\t13\t\t2\t\t2\t\t3\t\t2\t\t2\t\t2\r\nSuturing_B002\t\tN\t\t15\t\t3\t\t2\t\t3\t\t2\t\t3\t\t2\r\nSuturing_B003\t\t\t\t\t\t\n",
    )
    .unwrap();
    let split = root
        .join("Experimental_setup/Suturing/unBalanced/GestureClassification/UserOut/1_Out/itr_1");
    std::fs::create_dir_all(&split).unwrap();
    std::fs::write(split.join("Train.txt"), "Suturing_B001_000003_000012.txt           G1\r\nSuturing_B001_000013_000030.txt           G3\r\n").unwrap();
    std::fs::write(
        split.join("Test.txt"),
        "Suturing_B002_000001_000031.txt           G2\n",
    )
    .unwrap();
}

#[test]
fn reads_the_real_format_with_its_quirks() {
    let tmp = tempfile::tempdir().unwrap();
    fixture(tmp.path());
    let ds = Dataset::open(tmp.path(), "Suturing").unwrap();
    assert_eq!(
        ds.trials
            .iter()
            .map(|t| t.name.as_str())
            .collect::<Vec<_>>(),
        ["Suturing_B001", "Suturing_B002"]
    );
    assert_eq!(ds.missing, ["Suturing_B003"]);
    assert_eq!(ds.meta[0].skill, Some(Skill::N));
    assert_eq!(ds.meta[2].skill, None);
    let b1 = ds.load(&ds.trials[0]).unwrap();
    assert_eq!(b1.kinematics.len(), 40);
    // 1-based inclusive: frame 3 is index 2; 31..34 are IDLE; the G6 interval runs past the end
    assert_eq!(
        (b1.labels[1], b1.labels[2], b1.labels[11], b1.labels[12]),
        (Gesture::Idle, Gesture::G1, Gesture::G1, Gesture::G3)
    );
    assert_eq!(
        (b1.labels[30], b1.labels[34], b1.labels[39]),
        (Gesture::Idle, Gesture::G6, Gesture::G6)
    );
    let psm = ArmState::from_row(&b1.kinematics[10], Arm::PsmL);
    assert!((psm.position_m[0] - 0.010).abs() < 1e-12 && psm.gripper_angle == -0.5);
    let (train, test) = ds.experimental_split("UserOut", 1, false).unwrap();
    assert_eq!(
        (train, test),
        (
            vec!["Suturing_B001".to_owned()],
            vec!["Suturing_B002".to_owned()]
        )
    );

    // cache at 3 fps: 38 video frames vs 40 rows -> 38 frames -> source 0, 10, 20, 30
    let out = tmp.path().join("b001.m2vc");
    let h = build(&ds, &ds.trials[0], 0, 3.0, (32, 24), &out).unwrap();
    assert_eq!(h.source_indices, vec![0, 10, 20, 30]);
    assert_eq!(
        h.labels,
        vec![Gesture::Idle, Gesture::G1, Gesture::G3, Gesture::Idle]
    );
    let c = CacheFile::open(&out).unwrap();
    assert_eq!(c.len(), 4);
    assert_eq!(c.frame(3).unwrap().len(), 32 * 24 * 3);
    assert!(c.frame(4).is_err());
    // pose target: identity rotation -> quaternion (0, 0, 0, 1)
    assert_eq!(&h.poses[1][0][3..7], &[0.0, 0.0, 0.0, 1.0]);
    // never overwritten
    assert!(matches!(
        build(&ds, &ds.trials[0], 0, 3.0, (32, 24), &out),
        Err(m2v_data::DataError::Exists { .. })
    ));
    // the cache is used transparently when it matches, decoding otherwise, same frames
    std::fs::rename(&out, tmp.path().join("Suturing_B001_capture1.m2vc")).unwrap();
    let cached = Frames::open(&ds, &ds.trials[0], 0, 3.0, (32, 24), Some(tmp.path())).unwrap();
    assert!(matches!(cached, Frames::Cached(_)));
    let decoded = Frames::open(&ds, &ds.trials[0], 0, 3.0, (32, 24), None).unwrap();
    assert!(matches!(decoded, Frames::Decoded { .. }));
    assert_eq!(cached.len(), decoded.len());
    assert_eq!(cached.frame(2).unwrap(), decoded.frame(2).unwrap());
    assert_eq!(cached.header(), decoded.header());
}

#[test]
fn bad_inputs_name_the_file_and_line() {
    let tmp = tempfile::tempdir().unwrap();
    fixture(tmp.path());
    let s = tmp.path().join("Suturing");
    std::fs::write(
        s.join("transcriptions/Suturing_B002.txt"),
        "1 10 G2\n8 20 G3\n",
    )
    .unwrap();
    let ds = Dataset::open(tmp.path(), "Suturing").unwrap();
    let e = ds.load(&ds.trials[1]).unwrap_err().to_string();
    assert!(
        e.ends_with("Suturing_B002.txt:2: interval 8-20 overlaps or precedes 1-10 on line 1"),
        "{e}"
    );
    // a missing and an undecodable video name the file
    std::fs::remove_file(s.join("video/Suturing_B002_capture1.avi")).unwrap();
    let e = probe(&s.join("video/Suturing_B002_capture1.avi"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Suturing_B002_capture1.avi: no such video file"),
        "{e}"
    );
    std::fs::write(
        s.join("video/Suturing_B002_capture1.avi"),
        b"this is not a video",
    )
    .unwrap();
    let e = probe(&s.join("video/Suturing_B002_capture1.avi"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("Suturing_B002_capture1.avi: ffprobe cannot read it"),
        "{e}"
    );
    // a kinematics row with a bad column
    let mut k =
        std::fs::read_to_string(s.join("kinematics/AllGestures/Suturing_B001.txt")).unwrap();
    k.push_str("1.0 2.0\n");
    std::fs::write(s.join("kinematics/AllGestures/Suturing_B001.txt"), k).unwrap();
    let e = ds.load(&ds.trials[0]).unwrap_err().to_string();
    assert!(
        e.ends_with("Suturing_B001.txt:41: 2 columns, expected 76"),
        "{e}"
    );
}

fn tiny() -> SynthConfig {
    SynthConfig {
        surgeons: 2,
        trials: 2,
        stitches: 1,
        width: 64,
        height: 48,
        fps: 30.0,
        seed: 7,
        drop_trial: None,
        video: true,
    }
}

#[test]
fn the_generator_round_trips_through_the_reader_and_is_deterministic() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let report = generate(&tiny(), &a, |_, _| {}).unwrap();
    assert_eq!(
        report.trials,
        [
            "Suturing_B001",
            "Suturing_B002",
            "Suturing_C001",
            "Suturing_C002"
        ]
    );
    let ds = Dataset::open(&a, "Suturing").unwrap();
    assert_eq!(ds.trials.len(), 4);
    assert!(ds.missing.is_empty());
    for (t, frames) in ds.trials.iter().zip(&report.frames) {
        let d = ds.load(t).unwrap();
        assert_eq!(d.kinematics.len(), *frames);
        for v in &t.video {
            let info = probe(v).unwrap();
            assert_eq!(
                (info.width, info.height, info.frames),
                (64, 48, *frames),
                "{}",
                v.display()
            );
        }
        // the grammar: maybe reach, move, orient; position, push, pull; ...; drop
        let seq: Vec<Gesture> = d.intervals.iter().map(|i| i.gesture).collect();
        let cycle = seq
            .iter()
            .position(|g| *g == Gesture::G2)
            .expect("a positioning");
        assert!(
            seq[..cycle]
                .iter()
                .all(|g| [Gesture::G1, Gesture::G5, Gesture::G8].contains(g))
        );
        assert_eq!(
            &seq[cycle..cycle + 3],
            &[Gesture::G2, Gesture::G3, Gesture::G6]
        );
        assert_eq!(seq.last(), Some(&Gesture::G11));
        // rotation matrices are rotations
        let r = ArmState::from_row(&d.kinematics[frames / 2], Arm::PsmR).rotation;
        let det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6])
            + r[2] * (r[3] * r[7] - r[4] * r[6]);
        assert!((det - 1.0).abs() < 1e-4, "{det}");
    }
    assert_eq!(ds.meta.len(), 4);
    assert_eq!(ds.meta[2].skill, Some(Skill::I), "C is an intermediate");
    let (_, test) = ds.experimental_split("UserOut", 2, false).unwrap();
    assert_eq!(test, ["Suturing_C001", "Suturing_C002"]);
    let (_, test) = ds.experimental_split("SuperTrialOut", 1, false).unwrap();
    assert_eq!(test, ["Suturing_B001", "Suturing_C001"]);
    // same seed, same files
    let b = tmp.path().join("b");
    generate(&tiny(), &b, |_, _| {}).unwrap();
    for f in [
        "kinematics/AllGestures/Suturing_C002.txt",
        "transcriptions/Suturing_B001.txt",
        "meta_file_Suturing.txt",
    ] {
        assert_eq!(
            std::fs::read(a.join("Suturing").join(f)).unwrap(),
            std::fs::read(b.join("Suturing").join(f)).unwrap(),
            "{f}"
        );
    }
    // never overwrite
    assert!(matches!(
        generate(&tiny(), &a, |_, _| {}),
        Err(m2v_data::DataError::Exists { .. })
    ));
}
