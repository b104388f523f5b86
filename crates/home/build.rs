//! Computes `M2V_BUILD_ID`: a hash of the sources every binary of the workspace is built
//! from (each crate's `src/` and `Cargo.toml`, the message definitions, the URDF,
//! `Cargo.lock`). Two binaries with the same id were built from the same sources; `m2v`
//! compares its own id with the node binaries' before it starts them.
//!
//! The hash is FNV-1a 64 over (relative path, length, bytes) of every file, in path order.

use std::path::{Path, PathBuf};

// what the node binaries and `m2v`'s suite commands are built from (training and the
// experiments are not: a change there does not make the node binaries stale)
const HASHED_DIRS: &[&str] = &[
    "msgs/src",
    "msgs/defs",
    "msgs/msg",
    "urdf",
    "crates/bag/src",
    "crates/cli/src",
    "crates/data/src",
    "crates/eval/src",
    "crates/home/src",
    "crates/kinematics/src",
    "crates/model/src",
    "crates/ros/src",
    "crates/suite/src",
    "crates/synth/src",
    "nodes/logic/src",
    "nodes/src",
];
const HASHED_FILES: &[&str] = &[
    "Cargo.toml",
    "Cargo.lock",
    "msgs/Cargo.toml",
    "crates/bag/Cargo.toml",
    "crates/cli/Cargo.toml",
    "crates/data/Cargo.toml",
    "crates/eval/Cargo.toml",
    "crates/home/Cargo.toml",
    "crates/home/build.rs",
    "crates/kinematics/Cargo.toml",
    "crates/model/Cargo.toml",
    "crates/ros/Cargo.toml",
    "crates/suite/Cargo.toml",
    "crates/synth/Cargo.toml",
    "nodes/logic/Cargo.toml",
    "nodes/Cargo.toml",
];

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, out);
        } else {
            out.push(p);
        }
    }
}

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= u64::from(*b);
        *h = h.wrapping_mul(0x0100_0000_01b3);
    }
}

fn main() {
    let manifest = PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    let root = manifest.join("../..");
    let mut files = Vec::new();
    for d in HASHED_DIRS {
        let dir = root.join(d);
        println!("cargo:rerun-if-changed={}", dir.display());
        walk(&dir, &mut files);
    }
    for f in HASHED_FILES {
        let p = root.join(f);
        println!("cargo:rerun-if-changed={}", p.display());
        files.push(p);
    }
    let mut rel: Vec<(String, PathBuf)> = files
        .into_iter()
        .map(|p| {
            let r = p
                .strip_prefix(&root)
                .map_or_else(|_| p.display().to_string(), |r| r.display().to_string());
            (r, p)
        })
        .collect();
    rel.sort();
    rel.dedup();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for (r, p) in &rel {
        let bytes = std::fs::read(p).unwrap_or_default();
        fnv(&mut h, r.as_bytes());
        fnv(&mut h, &(bytes.len() as u64).to_le_bytes());
        fnv(&mut h, &bytes);
    }
    println!("cargo:rustc-env=M2V_BUILD_ID={h:016x}");
}
