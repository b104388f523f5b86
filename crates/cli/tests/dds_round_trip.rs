//! `m2v bag play` -> DDS on loopback -> `m2v bag record`, across processes:
//! 30 Hz stereo 640x480 rgb8 for 20 s (1,200 images, far past any queue the transport
//! holds; M2V_ROUNDTRIP_SECONDS to change), no message lost, and the recorded bag equals
//! the source in content, topic by topic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use m2v_bag::{BagFile, BagSet, BagWriter, Compression, Qos, WriteConfig};
use motion2vec_msgs::{builtin_interfaces::Time, sensor_msgs::Image, std_msgs::Header};
use std::collections::BTreeMap;
use std::hash::{DefaultHasher, Hash, Hasher};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const M2V: &str = env!("CARGO_BIN_EXE_m2v");

fn source_bag(path: &Path, seconds: u64) -> u64 {
    let (w, h) = (640u32, 480u32);
    let size = (w * h * 3) as usize;
    // a textured base twice the frame size; each frame is a shifted window of it
    let base: Vec<u8> = (0..2 * size)
        .map(|k| ((k % 1920) / 6 + (k / 1920) / 2) as u8 ^ (k as u8 & 0x0f))
        .collect();
    let cfg = WriteConfig {
        compression: Compression::Lz4,
        ..Default::default()
    };
    let mut bw = BagWriter::create_file(path, cfg).unwrap();
    let left = bw
        .add_topic::<Image>("/stereo/left/image_raw", &Qos::default())
        .unwrap();
    let right = bw
        .add_topic::<Image>("/stereo/right/image_raw", &Qos::default())
        .unwrap();
    let frames = seconds * 30;
    for i in 0..frames {
        let t = i * 1_000_000_000 / 30;
        for (ch, frame_id, shift) in [
            (left, "camera_left_optical", 0),
            (right, "camera_right_optical", 7),
        ] {
            let off = ((i as usize * 3 * 11) + shift * 3) % size;
            let header = Header {
                stamp: Time::from_nanos(t),
                frame_id: frame_id.into(),
            };
            let img = Image::packed(header, w, h, "rgb8", base[off..off + size].to_vec()).unwrap();
            bw.write(ch, t, &img).unwrap();
        }
    }
    bw.finish().unwrap();
    frames * 2
}

/// topic -> hashes of the payloads, in order
fn content(bag: &BagSet<'_>) -> BTreeMap<String, Vec<u64>> {
    let mut out: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    for m in bag.messages() {
        let m = m.unwrap();
        let mut h = DefaultHasher::new();
        m.data().hash(&mut h);
        out.entry(m.channel.topic.clone())
            .or_default()
            .push(h.finish());
    }
    out
}

#[test]
fn play_to_record_over_dds_loses_nothing_at_30hz_stereo_vga() {
    let seconds: u64 = std::env::var("M2V_ROUNDTRIP_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(20);
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("source.mcap");
    let n = source_bag(&src, seconds);
    let out = tmp.path().join("recorded");
    let domain = (std::process::id() % 100 + 100).to_string();

    let rec = Command::new(M2V)
        .args([
            "bag",
            "record",
            "-o",
            out.to_str().unwrap(),
            "--compression",
            "lz4",
            "--domain-id",
            &domain,
        ])
        .args(["/stereo/left/image_raw", "/stereo/right/image_raw"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let play_out = common::m2v_ok(&[
        "bag",
        "play",
        src.to_str().unwrap(),
        "--wait-for-subscribers",
        "20",
        "--domain-id",
        &domain,
    ]);
    eprintln!("{play_out}");
    // let the last samples arrive, then stop the recorder as a user would
    std::thread::sleep(Duration::from_secs(2));
    let pid = rec.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-INT", &pid])
            .status()
            .unwrap()
            .success()
    );
    let rec_out = rec.wait_with_output().unwrap();
    assert!(rec_out.status.success(), "record failed");
    let rec_text = String::from_utf8_lossy(&rec_out.stdout).into_owned();
    eprintln!("{rec_text} (wall {:.1} s)", t0.elapsed().as_secs_f64());

    let source = BagFile::open(&src).unwrap();
    let recorded = BagFile::open(&out).unwrap();
    let a = content(&source.bag().unwrap());
    let b = content(&recorded.bag().unwrap());
    for topic in ["/stereo/left/image_raw", "/stereo/right/image_raw"] {
        eprintln!(
            "{topic}: sent {}, recorded {}",
            a[topic].len(),
            b.get(topic).map_or(0, Vec::len)
        );
    }
    assert_eq!(a.values().map(Vec::len).sum::<usize>() as u64, n);
    assert_eq!(a, b, "the recorded bag differs from the source");
    assert!(
        rec_text.contains(&format!("recorded {n} messages")),
        "{rec_text}"
    );
}
