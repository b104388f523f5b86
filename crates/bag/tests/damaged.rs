//! Truncated, corrupted and foreign files: errors name the file and the offset, never a panic;
//! `recover` restores every complete chunk; a SIGKILLed writer loses at most its open chunk.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use m2v_bag::{Bag, BagWriter, RecoverReport, WriteConfig, recover};
use proptest::prelude::*;
use std::io::{BufRead, Write};

fn read_all(bytes: &[u8]) -> Result<usize, m2v_bag::BagError> {
    let bag = Bag::parse(bytes, "damaged.mcap")?;
    let mut n = 0;
    for m in bag.messages() {
        m?;
        n += 1;
    }
    Ok(n)
}

fn recover_bytes(bytes: &[u8]) -> (RecoverReport, Vec<u8>) {
    let mut cur = std::io::Cursor::new(Vec::new());
    let mut w = BagWriter::new(&mut cur, "recovered.mcap", WriteConfig::default()).unwrap();
    let report = recover(bytes, "damaged.mcap", &mut w).unwrap();
    w.finish().unwrap();
    (report, cur.into_inner())
}

#[test]
fn non_mcap_and_truncated_files_name_file_and_offset() {
    let e = read_all(b"not an mcap file at all")
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "damaged.mcap: at byte offset 0: not an MCAP file (the first 8 bytes are not the MCAP magic)"
    );
    let (bytes, _) = common::sample_bytes(
        30,
        WriteConfig {
            chunk_size_bytes: 4096,
            ..Default::default()
        },
    );
    let cut = &bytes[..bytes.len() / 2];
    let e = read_all(cut).unwrap_err().to_string();
    assert!(
        e.starts_with("damaged.mcap: at byte offset ") && e.contains("truncated"),
        "{e}"
    );
}

#[test]
fn a_bad_chunk_crc_is_reported_with_its_offset() {
    let (mut bytes, _) = common::sample_bytes(
        30,
        WriteConfig {
            chunk_size_bytes: 4096,
            ..WriteConfig::default()
        },
    );
    // flip a byte in the middle of the data section (inside some chunk's compressed data)
    let i = bytes.len() / 3;
    bytes[i] ^= 0x5a;
    let e = read_all(&bytes).unwrap_err().to_string();
    assert!(e.starts_with("damaged.mcap: at byte offset "), "{e}");
    let (report, rec) = recover_bytes(&bytes);
    assert_eq!(report.chunks_bad.len(), 1, "{report:?}");
    assert!(read_all(&rec).unwrap() > 0);
}

#[test]
fn recover_restores_every_complete_chunk_of_a_truncated_file() {
    let (bytes, n) = common::sample_bytes(
        90,
        WriteConfig {
            chunk_size_bytes: 4096,
            ..WriteConfig::default()
        },
    );
    let full = Bag::parse(&bytes, "x").unwrap();
    let all: Vec<_> = full.messages().map(|m| m.unwrap()).collect();
    assert_eq!(all.len() as u64, n);
    // cut inside the data section, at several points
    for frac in [0.3, 0.6, 0.9] {
        let cut = &bytes[..(bytes.len() as f64 * frac) as usize];
        let (report, rec) = recover_bytes(cut);
        assert!(report.stopped_at.is_some(), "{report:?}");
        let bag = Bag::parse(&rec, "recovered.mcap").unwrap();
        let got: Vec<_> = bag.messages().map(|m| m.unwrap()).collect();
        assert_eq!(got.len() as u64, report.messages);
        assert!(report.messages > 0 && report.messages <= n, "{report:?}");
        if frac < 0.5 {
            assert!(report.messages < n);
        }
        // the recovered messages are a prefix of the original stream, byte for byte
        for g in &got {
            assert!(all.iter().any(|a| a.log_time_ns == g.log_time_ns
                && a.data() == g.data()
                && a.channel.topic == g.channel.topic));
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn reading_and_recovering_never_panic(cut in 0usize..20_000, pos in 0usize..20_000, byte in any::<u8>()) {
        let (mut bytes, _) = common::sample_bytes(40, WriteConfig { chunk_size_bytes: 2048, ..WriteConfig::default() });
        let p = pos % bytes.len();
        bytes[p] = byte;
        let cut = cut.min(bytes.len());
        for data in [&bytes[..], &bytes[..cut]] {
            if let Err(e) = read_all(data) {
                let text = e.to_string();
                prop_assert!(text.starts_with("damaged.mcap"), "{}", text);
            }
            let mut cur = std::io::Cursor::new(Vec::new());
            let mut w = BagWriter::new(&mut cur, "r.mcap", WriteConfig::default()).unwrap();
            let _ = recover(data, "damaged.mcap", &mut w);
        }
    }

    #[test]
    fn random_bytes_never_panic(mut data in proptest::collection::vec(any::<u8>(), 0..4096)) {
        let _ = read_all(&data);
        if data.len() >= 8 { data[..8].copy_from_slice(m2v_bag_magic()); }
        let _ = read_all(&data);
    }
}

fn m2v_bag_magic() -> &'static [u8; 8] {
    b"\x89MCAP0\r\n"
}

/// Not a test of its own: the child process of
/// `a_sigkilled_writer_loses_at_most_the_open_chunk`, which runs it with `--ignored`. It
/// writes frames forever to the file named in M2V_BAG_CHILD, flushing every 20 frames and
/// printing how many frames were written before each flush.
#[test]
#[ignore = "the child process of a_sigkilled_writer_loses_at_most_the_open_chunk"]
fn child_writer() {
    let path = std::env::var_os("M2V_BAG_CHILD").expect("M2V_BAG_CHILD names the bag to write");
    let mut w =
        BagWriter::create_file(std::path::Path::new(&path), WriteConfig::default()).unwrap();
    let img = w
        .add_topic::<motion2vec_msgs::sensor_msgs::Image>(
            "/stereo/left/image_raw",
            &m2v_bag::Qos::default(),
        )
        .unwrap();
    let mut out = std::io::stdout();
    for i in 0.. {
        w.write(img, i * 33_333_333, &common::image(i, 64, 48))
            .unwrap();
        if (i + 1) % 20 == 0 {
            w.flush().unwrap();
            writeln!(out, "flushed {}", i + 1).unwrap();
            out.flush().unwrap();
        }
    }
}

#[test]
fn a_sigkilled_writer_loses_at_most_the_open_chunk() {
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("killed.mcap");
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "child_writer",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("M2V_BAG_CHILD", &path)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(child.stdout.take().unwrap()).lines();
    let mut flushed = 0u64;
    while flushed < 200 {
        let line = lines.next().unwrap().unwrap();
        if let Some(n) = line.strip_prefix("flushed ") {
            flushed = n.parse().unwrap();
        }
    }
    // SIGKILL: no destructor, no summary, no footer
    child.kill().unwrap();
    child.wait().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert!(
        Bag::parse(&bytes, "killed.mcap").is_err(),
        "no footer after SIGKILL"
    );
    let (report, rec) = recover_bytes(&bytes);
    assert!(
        report.messages >= flushed,
        "recovered {} of {flushed} flushed: {report:?}",
        report.messages
    );
    let bag = Bag::parse(&rec, "recovered.mcap").unwrap();
    let times: Vec<u64> = bag.messages().map(|m| m.unwrap().log_time_ns).collect();
    for i in 0..flushed {
        assert_eq!(
            times[i as usize],
            i * 33_333_333,
            "message {i} recovered in order"
        );
    }
}

/// `(start, end, messages)` of every chunk of an intact MCAP, by the mcap crate.
fn chunk_layout(bytes: &[u8]) -> Vec<(usize, usize, u64)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let n = summary.stream_chunk(bytes, ci).unwrap().count() as u64;
            let start = ci.chunk_start_offset as usize;
            (start, start + ci.chunk_length as usize, n)
        })
        .collect()
}

fn multi_chunk() -> (Vec<u8>, u64) {
    common::sample_bytes(
        40,
        WriteConfig {
            chunk_size_bytes: 2048,
            ..WriteConfig::default()
        },
    )
}

#[test]
fn a_bad_first_chunk_loses_only_its_own_messages() {
    let (mut bytes, n) = multi_chunk();
    let layout = chunk_layout(&bytes);
    assert!(layout.len() > 5, "{layout:?}");
    let (s, e, first) = layout[0];
    bytes[(s + e) / 2] ^= 0x01;
    let (report, rec) = recover_bytes(&bytes);
    assert_eq!(report.messages, n - first, "{report:?}");
    assert_eq!(report.chunks_bad.len(), 1, "{report:?}");
    assert_eq!(read_all(&rec).unwrap() as u64, n - first);
}

#[test]
fn a_damaged_chunk_length_does_not_hide_the_chunks_after_it() {
    let (mut bytes, n) = multi_chunk();
    let layout = chunk_layout(&bytes);
    let (s, _, lost) = layout[1];
    // the record length (u64 after the opcode) of the second chunk, made absurd
    bytes[s + 1 + 6] ^= 0x40;
    let (report, _) = recover_bytes(&bytes);
    assert_eq!(report.messages, n - lost, "{report:?}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// One flipped bit anywhere, or a cut anywhere: recover never panics and keeps every
    /// message of every chunk the damage did not touch.
    #[test]
    fn recover_keeps_every_message_of_every_intact_chunk(pos in 8usize..1_000_000, bit in 0u8..8, cut in any::<bool>()) {
        let (orig, _) = multi_chunk();
        let layout = chunk_layout(&orig);
        let pos = 8 + pos % (orig.len() - 8);
        let (bytes, intact): (Vec<u8>, u64) = if cut {
            let kept = layout.iter().filter(|c| c.1 <= pos).map(|c| c.2).sum();
            (orig[..pos].to_vec(), kept)
        } else {
            let mut b = orig;
            b[pos] ^= 1 << bit;
            let kept = layout.iter().filter(|c| !(c.0..c.1).contains(&pos)).map(|c| c.2).sum();
            (b, kept)
        };
        let _ = read_all(&bytes);
        let (report, rec) = recover_bytes(&bytes);
        prop_assert!(report.messages >= intact, "pos {pos} cut {cut}: {} < {intact}: {report:?}", report.messages);
        prop_assert_eq!(read_all(&rec).unwrap() as u64, report.messages);
    }
}
