//! The shipped test bags are what the commands in bags/README.md produce today
//! (same messages, byte for byte); if the generator changes, regenerate them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_bag::BagFile;
use std::path::Path;
use std::process::Command;

const M2V: &str = env!("CARGO_BIN_EXE_m2v");

fn run(args: &[&str]) {
    let out = Command::new(M2V).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "m2v {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn messages(path: &Path) -> Vec<(String, u64, Vec<u8>)> {
    let file = BagFile::open(path).unwrap();
    let bag = file.bag().unwrap();
    bag.messages()
        .map(|m| m.unwrap())
        .map(|m| (m.channel.topic.clone(), m.log_time_ns, m.data().to_vec()))
        .collect()
}

#[test]
fn shipped_bags_are_current() {
    let tmp = tempfile::tempdir().unwrap();
    let src = tmp.path().join("bagsrc");
    let s = src.to_str().unwrap();
    run(&[
        "synth",
        "--out",
        s,
        "--surgeons",
        "2",
        "--trials",
        "2",
        "--stitches",
        "1",
        "--size",
        "160x120",
        "--seed",
        "2020",
    ]);
    let bags = Path::new(
        &std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned()),
    )
    .join("../../bags");
    for (trial, size, name) in [
        ("Suturing_B001", "160x120", "suturing_B001_3fps.mcap"),
        ("Suturing_C001", "96x72", "suturing_C001_3fps"),
    ] {
        let out = tmp.path().join(name);
        run(&[
            "bag",
            "from-jigsaws",
            "--root",
            s,
            "--trial",
            trial,
            "--size",
            size,
            "--out",
            out.to_str().unwrap(),
        ]);
        let (ours, shipped) = (messages(&out), messages(&bags.join(name)));
        assert_eq!(ours.len(), shipped.len(), "{name}");
        assert!(
            ours == shipped,
            "bags/{name} is stale: regenerate it with the commands in bags/README.md"
        );
    }
}
