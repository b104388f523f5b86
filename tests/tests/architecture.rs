//! The layering is what ARCHITECTURE.md says: its crate graph equals `cargo metadata`'s,
//! the torch-free crates link no libtorch, the ROS layer no libtorch, the node logic no
//! DDS crate (its `cargo tree`), and no two files of a crate import each other.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};

type Graph = BTreeMap<String, BTreeSet<String>>;

/// What `cargo ARGS` prints, run in the checkout (the test fails with cargo's stderr).
fn cargo_stdout(args: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(args)
        .current_dir(m2v_tests::root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// `cargo metadata --no-deps` of the workspace.
fn cargo_metadata() -> serde_json::Value {
    serde_json::from_str(&cargo_stdout(&[
        "metadata",
        "--format-version",
        "1",
        "--no-deps",
    ]))
    .unwrap()
}

/// Each workspace crate's `src/`.
fn crate_src_dirs() -> Vec<std::path::PathBuf> {
    let v = cargo_metadata();
    v["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            std::path::Path::new(p["manifest_path"].as_str().unwrap())
                .parent()
                .unwrap()
                .join("src")
        })
        .filter(|d| d.is_dir())
        .collect()
}

/// `cargo metadata`: every workspace crate's normal dependencies (workspace crates only,
/// plus `tch` and `ros2-client`, whose presence is the point of the layering).
fn metadata() -> (Graph, Graph) {
    let v = cargo_metadata();
    let members: BTreeSet<String> = v["workspace_members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap().to_owned())
        .collect();
    let mut workspace = Graph::new();
    let mut heavy = Graph::new();
    let names: BTreeSet<String> = v["packages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| members.contains(p["id"].as_str().unwrap()))
        .map(|p| p["name"].as_str().unwrap().to_owned())
        .collect();
    for p in v["packages"].as_array().unwrap() {
        if !members.contains(p["id"].as_str().unwrap()) {
            continue;
        }
        let name = p["name"].as_str().unwrap().to_owned();
        let normal = p["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["kind"].is_null());
        let (mut ws, mut hv) = (BTreeSet::new(), BTreeSet::new());
        for d in normal {
            let dn = d["name"].as_str().unwrap().to_owned();
            if names.contains(&dn) {
                ws.insert(dn);
            } else if dn == "tch" || dn == "ros2-client" {
                hv.insert(dn);
            }
        }
        workspace.insert(name.clone(), ws);
        heavy.insert(name, hv);
    }
    (workspace, heavy)
}

/// The graph block of ARCHITECTURE.md (`crate -> dep, dep`).
fn documented() -> Graph {
    let text = std::fs::read_to_string(m2v_tests::root().join("ARCHITECTURE.md")).unwrap();
    let after = text
        .split("## The crate graph")
        .nth(1)
        .expect("ARCHITECTURE.md has a '## The crate graph' section");
    let block = after
        .split("```text\n")
        .nth(1)
        .and_then(|b| b.split("```").next())
        .expect("a ```text block in it");
    block
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let (name, deps) = l.split_once("->").expect("crate -> deps");
            let deps = deps
                .split(',')
                .map(str::trim)
                .filter(|d| !d.is_empty())
                .map(String::from)
                .collect();
            (name.trim().to_owned(), deps)
        })
        .collect()
}

#[test]
fn architecture_md_graph_is_cargo_metadata() {
    let (ws, _) = metadata();
    assert_eq!(documented(), ws);
}

#[test]
fn torch_and_ros_are_apart() {
    let (ws, heavy) = metadata();
    // what links a crate, directly or through workspace crates
    fn closure(ws: &Graph, heavy: &Graph, c: &str, seen: &mut BTreeSet<String>) {
        for d in heavy.get(c).into_iter().flatten() {
            seen.insert(d.clone());
        }
        for d in ws.get(c).into_iter().flatten() {
            if seen.insert(d.clone()) {
                closure(ws, heavy, d, seen);
            }
        }
    }
    let links = |c: &str| {
        let mut s = BTreeSet::new();
        closure(&ws, &heavy, c, &mut s);
        s
    };
    for c in [
        "motion2vec-msgs",
        "m2v-home",
        "m2v-kinematics",
        "m2v-bag",
        "m2v-data",
        "m2v-synth",
        "m2v-eval",
    ] {
        let l = links(c);
        assert!(
            !l.contains("tch") && !l.contains("ros2-client"),
            "{c}: {l:?}"
        );
    }
    let ros = links("m2v-ros");
    assert!(
        ros.contains("ros2-client") && !ros.contains("tch"),
        "m2v-ros: {ros:?}"
    );
}

/// `cargo build -p m2v --no-default-features` (bag, kin, msgs, data, synth, eval) links
/// no libtorch: neither tch nor torch-sys is in that build's tree (`scripts/test.sh`
/// checks that it compiles).
#[test]
fn the_m2v_without_learn_has_no_libtorch_in_its_tree() {
    let t = tree_with("m2v", &["--no-default-features"]);
    assert!(t.contains("m2v-data"), "{t:?}");
    for torch in ["tch", "torch-sys"] {
        assert!(
            !t.contains(torch),
            "m2v --no-default-features depends on {torch}"
        );
    }
    assert!(
        tree("m2v").contains("tch"),
        "the default m2v lost its libtorch"
    );
}

/// Every package in a crate's normal dependency tree (`cargo tree -e normal`).
fn tree(krate: &str) -> BTreeSet<String> {
    tree_with(krate, &[])
}

/// [`tree`] with more `cargo tree` flags (`--no-default-features`).
fn tree_with(krate: &str, flags: &[&str]) -> BTreeSet<String> {
    let mut args = vec![
        "tree",
        "--offline",
        "-p",
        krate,
        "-e",
        "normal",
        "--prefix",
        "none",
        "--format",
        "{p}",
    ];
    args.extend_from_slice(flags);
    cargo_stdout(&args)
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .collect()
}

/// The compiler keeps the nodes' logic transport-free: no DDS crate anywhere in its
/// dependency tree. The nodes and the suite load models without linking training code.
#[test]
fn the_node_logic_has_no_dds_crate_in_its_tree() {
    let logic = tree("m2v-node-logic");
    for dds in ["m2v-ros", "ros2-client", "rustdds", "tokio"] {
        assert!(!logic.contains(dds), "m2v-node-logic depends on {dds}");
    }
    assert!(logic.contains("m2v-model"), "{logic:?}");
    for c in ["m2v-node-logic", "m2v-nodes", "m2v-suite"] {
        let t = tree(c);
        assert!(!t.contains("m2v-train"), "{c} links the training code");
    }
}

#[test]
fn no_command_module_imports_another() {
    let dir = m2v_tests::root().join("crates/cli/src/commands");
    let mut files = Vec::new();
    let mut stack = vec![dir];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                files.push(p);
            }
        }
    }
    let commands: Vec<String> = files
        .iter()
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .filter(|s| s != "mod")
        .collect();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for c in &commands {
            for pat in [
                format!("super::{c}::"),
                format!("commands::{c}::"),
                format!("super::super::{c}::"),
            ] {
                assert!(
                    !text.contains(&pat),
                    "{} imports the command module {c} ({pat})",
                    f.display()
                );
            }
        }
    }
}

/// Every `.rs` file under `dir`, as `(path relative to dir, text)`.
fn sources(dir: &std::path::Path) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let rel = p
                    .strip_prefix(dir)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/");
                out.push((rel, std::fs::read_to_string(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// No two files of a crate import each other, directly or in a loop.
#[test]
fn no_module_import_circles() {
    let mut found = Vec::new();
    for dir in crate_src_dirs() {
        let graph = m2v_tests::modules::import_graph(&sources(&dir));
        for c in m2v_tests::modules::circles(&graph) {
            let name = |m: &Vec<String>| match m.join("::") {
                n if n.is_empty() => "lib".to_owned(),
                n => n,
            };
            // each file's imports inside the circle, so the loop can be read off
            let edges: Vec<String> = c
                .iter()
                .map(|m| {
                    let to: Vec<String> = graph[m]
                        .iter()
                        .filter(|t| c.contains(t))
                        .map(name)
                        .collect();
                    format!("{} -> {}", name(m), to.join(", "))
                })
                .collect();
            found.push(format!("{}: {}", dir.display(), edges.join("; ")));
        }
    }
    assert!(found.is_empty(), "import circles:\n{}", found.join("\n"));
}

/// The longest a function may be outside tests (lines from `fn` to its closing brace).
const MAX_FUNCTION_LINES: usize = 100;

/// No function of any crate's `src/` (binaries included) is over 100 lines.
#[test]
fn no_function_over_100_lines() {
    let mut long = Vec::new();
    for dir in crate_src_dirs() {
        for (rel, text) in sources(&dir) {
            for (name, line, n) in m2v_tests::modules::function_lengths(&text) {
                if n > MAX_FUNCTION_LINES {
                    long.push(format!(
                        "{}/{rel}:{line}: {name} is {n} lines",
                        dir.display()
                    ));
                }
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines:\n{}",
        long.join("\n")
    );
}
