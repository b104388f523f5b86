//! What the CLI tests share: running `m2v` and writing small synthetic sets.

#![allow(dead_code, clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The binary under test.
pub const M2V: &str = env!("CARGO_BIN_EXE_m2v");

/// A path of this checkout, found at run time (cargo sets `CARGO_MANIFEST_DIR` for a test).
pub fn repo(p: &str) -> String {
    Path::new(
        &std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned()),
    )
    .join("../..")
    .join(p)
    .to_str()
    .unwrap()
    .to_owned()
}

/// Runs `m2v args`: (success, stdout, stderr).
pub fn m2v(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(M2V).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Runs `m2v args`, which must succeed; its stdout.
pub fn m2v_ok(args: &[&str]) -> String {
    let (ok, out, err) = m2v(args);
    assert!(ok, "m2v {args:?}: {err}");
    out
}

/// `m2v synth` of `surgeons` x `trials` one-stitch trials at `size` into `root`.
pub fn synth(root: &Path, surgeons: usize, trials: usize, size: &str, seed: u64) -> String {
    m2v_ok(&[
        "synth",
        "--out",
        root.to_str().unwrap(),
        "--surgeons",
        &surgeons.to_string(),
        "--trials",
        &trials.to_string(),
        "--stitches",
        "1",
        "--size",
        size,
        "--seed",
        &seed.to_string(),
    ])
}

/// A copy of the shipped model directory at `dir` (created), for tests that edit it.
pub fn copy_shipped_model(dir: &Path) -> PathBuf {
    let src = PathBuf::from(repo("models/suturing-quick"));
    std::fs::create_dir_all(dir).unwrap();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
    }
    dir.to_owned()
}

/// `f` of every item on 4 threads (the checks that start `m2v` hundreds of times wait on
/// process start-up, not on the CPU), results in the items' order.
#[allow(dead_code)]
pub fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let mut out: Vec<(usize, R)> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..4)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        let Some(item) = items.get(i) else { break };
                        done.push((i, f(item)));
                    }
                    done
                })
            })
            .collect();
        workers
            .into_iter()
            .flat_map(|w| w.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    out.sort_by_key(|(i, _)| *i);
    out.into_iter().map(|(_, r)| r).collect()
}
