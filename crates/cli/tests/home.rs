//! A binary built in one checkout and run from another uses the other's files, or
//! refuses: the shipped model and bag are found at run time (`m2v_home`), and node
//! binaries built from other sources are never started.

#![allow(clippy::unwrap_used)]

mod common;

use std::path::Path;
use std::process::Command;

/// A directory that looks like a checkout (what `m2v_home::is_checkout` asks for), with
/// an `m2v` binary in its `target/debug/`.
fn fake_checkout(root: &Path) -> std::path::PathBuf {
    for d in [
        "models/suturing-quick",
        "bags",
        "crates/home",
        "target/debug",
    ] {
        std::fs::create_dir_all(root.join(d)).unwrap();
    }
    std::fs::write(root.join("crates/home/Cargo.toml"), "").unwrap();
    let exe = root.join("target/debug/m2v");
    std::fs::copy(common::M2V, &exe).unwrap();
    exe
}

fn run(exe: &Path, args: &[&str], cwd: &Path, home: Option<&Path>) -> (bool, String, String) {
    let mut c = Command::new(exe);
    c.args(args).current_dir(cwd).env_remove("M2V_HOME");
    if let Some(h) = home {
        c.env("M2V_HOME", h);
    }
    // a file this process just wrote (the copied m2v) can be briefly busy: a parallel
    // test's fork holds its write descriptor until that child execs (ETXTBSY)
    let mut tries = 0;
    let out = loop {
        match c.output() {
            Err(e) if e.kind() == std::io::ErrorKind::ExecutableFileBusy && tries < 50 => {
                tries += 1;
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            r => break r.unwrap(),
        }
    };
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn write_node(dir: &Path, name: &str, build_id: &str) {
    use std::os::unix::fs::PermissionsExt as _;
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!("#!/bin/sh\n[ \"$1\" = --m2v-build-id ] && echo {build_id} && exit 0\nexit 3\n"),
    )
    .unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
}

#[test]
fn a_binary_in_checkout_b_uses_b_files_whatever_the_working_directory() {
    let b = tempfile::tempdir().unwrap();
    let exe = fake_checkout(b.path());
    let b_root = std::fs::canonicalize(b.path()).unwrap();
    // run from this checkout (A): the defaults are still B's
    let (ok, out, err) = run(
        &exe,
        &["demo", "--help"],
        Path::new(&common::repo("")),
        None,
    );
    assert!(ok, "{err}");
    assert!(
        out.contains(&format!(
            "{} (found by the executable's checkout)",
            b_root.display()
        )),
        "{out}"
    );
    // B has no bag yet: one line naming B's path and what to pass
    let (ok, _, err) = run(&exe, &["demo"], Path::new(&common::repo("")), None);
    assert!(!ok);
    let bag = b_root.join("bags/suturing_B001_3fps.mcap");
    assert!(
        err.contains(&format!(
            "the bag {} does not exist: pass --bag FILE",
            bag.display()
        )),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{err}");
}

#[test]
fn node_binaries_missing_or_built_from_other_sources_are_refused_before_anything_starts() {
    let b = tempfile::tempdir().unwrap();
    let exe = fake_checkout(b.path());
    let root = std::fs::canonicalize(b.path()).unwrap();
    std::fs::write(root.join("bags/suturing_B001_3fps.mcap"), "").unwrap();
    std::fs::write(root.join("models/suturing-quick/model.toml"), "").unwrap();
    let out_dir = root.join("demo-out");
    let out_s = out_dir.display().to_string();
    let debug = root.join("target/debug");

    let (ok, _, err) = run(&exe, &["demo", "--out", &out_s], &root, None);
    assert!(!ok);
    assert!(
        err.contains("node binary") && err.contains("segmenter not found"),
        "{err}"
    );
    assert!(
        !out_dir.exists(),
        "nothing written before the inputs are checked"
    );

    // a segmenter of another build (another clone, an older commit)
    write_node(&debug, "segmenter", "0123456789abcdef");
    write_node(&debug, "pose", m2v_home::BUILD_ID);
    write_node(&debug, "embedder", m2v_home::BUILD_ID);
    let (ok, _, err) = run(&exe, &["demo", "--out", &out_s], &root, None);
    assert!(!ok);
    assert!(
        err.contains("refusing to start the segmenter node")
            && err.contains("was built from other sources (build 0123456789abcdef"),
        "{err}"
    );
    assert!(!out_dir.exists());

    // one that predates build ids
    std::fs::write(debug.join("segmenter"), "#!/bin/sh\nexit 0\n").unwrap();
    let (ok, _, err) = run(&exe, &["demo", "--out", &out_s], &root, None);
    assert!(!ok);
    assert!(err.contains("does not answer --m2v-build-id"), "{err}");
}

#[test]
fn outside_any_checkout_m2v_home_then_the_working_directory_then_a_clear_error() {
    let b = tempfile::tempdir().unwrap();
    fake_checkout(b.path());
    let b_root = std::fs::canonicalize(b.path()).unwrap();
    let bin = tempfile::tempdir().unwrap();
    let exe = bin.path().join("m2v");
    std::fs::copy(common::M2V, &exe).unwrap();
    let nowhere = tempfile::tempdir().unwrap();

    let (ok, out, err) = run(&exe, &["suite", "--help"], nowhere.path(), Some(&b_root));
    assert!(ok, "{err}");
    assert!(out.contains("(found by M2V_HOME)"), "{out}");

    let (ok, out, err) = run(&exe, &["demo", "--help"], &b_root.join("bags"), None);
    assert!(ok, "{err}");
    assert!(
        out.contains(&format!(
            "{} (found by the working directory's checkout)",
            b_root.display()
        )),
        "{out}"
    );

    let (ok, _, err) = run(&exe, &["demo"], nowhere.path(), None);
    assert!(!ok);
    assert!(
        err.contains("no Motion2Vec checkout found") && err.contains("pass --bag FILE"),
        "{err}"
    );
    // given the files, it needs no checkout: here it stops at the missing model
    let (ok, _, err) = run(
        &exe,
        &[
            "demo",
            "--bag",
            &common::repo("bags/suturing_B001_3fps.mcap"),
            "--model",
            "/nonexistent/model",
        ],
        nowhere.path(),
        None,
    );
    assert!(!ok);
    assert!(
        err.contains("the model /nonexistent/model is not a model directory (no model.toml): pass --model DIR"),
        "{err}"
    );
}
