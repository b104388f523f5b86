//! Every numeric flag of every subcommand refuses NaN, infinities and negatives (and zero
//! where zero makes no sense) at parse time: a clean clap error within 5 s, never a panic,
//! a hang or a run on a nonsense value. The subcommands and flags are read from `--help`,
//! so a new flag is covered the day it is added. Absurd values in a `--config` file or a
//! model.toml end the run cleanly too, naming the key and writing nothing (one field per
//! section here; every field in-process in `crates/model/tests/model/absurd_fields.rs`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
mod common;

/// Placeholders of numeric flags that have no numeric default in `--help`.
const NUMERIC: &[&str] = &[
    "DURATION",
    "WAIT_FOR_SUBSCRIBERS",
    "DOMAIN_ID",
    "EPOCHS",
    "BATCH",
    "STEPS_PER_EPOCH",
    "SEED",
    "STOP_AFTER_EPOCHS",
    "ROUNDS",
    "STEPS",
    "THREADS",
];

/// Zero is a meaningful value of these flags.
const ZERO_OK: &[&str] = &[
    "--look-ahead",
    "--start-offset",
    "--delay",
    "--wait-for-subscribers",
    "--seed",
    "--domain-id",
    "--rnn-noise",
    "--first-seed",
    "--semi-epochs",
    "--semi-min-confidence",
];

fn help(path: &[String]) -> String {
    let out = Command::new(common::M2V)
        .args(path)
        .arg("--help")
        .output()
        .unwrap();
    assert!(out.status.success(), "{path:?} --help");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn section<'a>(text: &'a str, title: &str) -> Vec<&'a str> {
    text.lines()
        .skip_while(|l| !l.starts_with(title))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .collect()
}

/// Every leaf subcommand, as its path of names.
fn leaves(path: Vec<String>, out: &mut Vec<Vec<String>>) {
    let h = help(&path);
    let subs: Vec<String> = section(&h, "Commands:")
        .iter()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|n| *n != "help")
        .map(str::to_owned)
        .collect();
    if subs.is_empty() {
        out.push(path);
    } else {
        for s in subs {
            let mut p = path.clone();
            p.push(s);
            leaves(p, out);
        }
    }
}

/// `(flag, placeholder)` of the numeric flags in a subcommand's help.
fn numeric_flags(h: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let lines: Vec<&str> = h.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let t = t
            .split_once(", ")
            .filter(|(s, _)| s.len() == 2)
            .map_or(t, |(_, r)| r);
        let Some(rest) = t.strip_prefix("--") else {
            continue;
        };
        let mut it = rest.split_whitespace();
        let (Some(flag), Some(ph)) = (it.next(), it.next()) else {
            continue;
        };
        let Some(ph) = ph.strip_prefix('<').and_then(|p| p.split('>').next()) else {
            continue;
        };
        // the description (and `[default: ..]`) may run on over the next lines
        let mut desc = l.to_string();
        for next in &lines[i + 1..] {
            if next.trim_start().starts_with('-') || next.trim().is_empty() {
                break;
            }
            desc.push_str(next);
        }
        let default_numeric = desc
            .split("[default: ")
            .nth(1)
            .and_then(|d| d.split(']').next())
            .is_some_and(|d| d.parse::<f64>().is_ok());
        if default_numeric || NUMERIC.contains(&ph) {
            out.push((format!("--{flag}"), ph.to_owned()));
        }
    }
    out
}

/// Runs `m2v args`, killed (and the test failed) after `limit`: (exit code, stderr, time).
fn run_limited<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(
    args: &[S],
    limit: Duration,
) -> (Option<i32>, String, Duration) {
    let t0 = Instant::now();
    let mut child = Command::new(common::M2V)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read as _;
            child
                .stderr
                .take()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (st.code(), err, t0.elapsed());
        }
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("m2v {args:?} still running after {} s", limit.as_secs());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn every_numeric_flag_refuses_nan_inf_negative_and_meaningless_zero() {
    let mut cmds = Vec::new();
    leaves(Vec::new(), &mut cmds);
    assert!(cmds.len() > 20, "{cmds:?}");
    let mut runs = Vec::new();
    for path in &cmds {
        for (flag, ph) in numeric_flags(&help(path)) {
            for value in ["nan", "inf", "-1", "0"] {
                let mut args = path.clone();
                args.push(format!("{flag}={value}"));
                // an unknown flag after it: a value clap accepts ends in that error, not in a run
                args.push("--no-such-flag-zz".into());
                runs.push((args, flag.clone(), ph.clone(), value));
            }
        }
    }
    let checked = runs.len();
    let failures: Vec<String> = common::par_map(&runs, |(args, flag, ph, value)| {
        let (code, err, _) = run_limited(args, Duration::from_secs(5));
        let named = err.contains("invalid value") && err.contains(flag.as_str());
        let accepted = err.contains("--no-such-flag-zz");
        let ok = code == Some(2)
            && !err.contains("panicked")
            && if *value == "0" && ZERO_OK.contains(&flag.as_str()) {
                named || accepted
            } else {
                named
            };
        (!ok).then(|| {
            format!(
                "m2v {} ({ph}): {code:?} {}",
                args.join(" "),
                err.lines().next().unwrap_or("")
            )
        })
    })
    .into_iter()
    .flatten()
    .collect();
    assert!(
        checked > 100,
        "only {checked} checks: is the help parsing broken?"
    );
    assert!(
        failures.is_empty(),
        "{} of {checked}:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn a_closed_pipe_ends_quietly() {
    // `m2v msgs json | head -c1`: the reader goes away after one byte
    let mut child = Command::new(common::M2V)
        .args(["msgs", "json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = child.stdout.take().unwrap();
    let mut one = [0u8; 1];
    use std::io::Read as _;
    out.read_exact(&mut one).unwrap();
    drop(out);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
}

/// Runs `m2v args` to its end (killed after 60 s: a hang fails the test); returns
/// (exit code, stderr). A signal (abort, segfault) or a panic fails the test.
fn run_to_end(args: &[&str]) -> (i32, String) {
    let (code, err, _) = run_limited(args, Duration::from_secs(60));
    let code = code.unwrap_or_else(|| panic!("{args:?}: killed by a signal: {err}"));
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    (code, err)
}

/// The `key = number` lines of a TOML text, with their section: (line index, section, key).
fn numeric_fields(text: &str) -> Vec<(usize, String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.starts_with('[') {
            section = l.trim_matches(|c| c == '[' || c == ']').to_owned();
            continue;
        }
        if let Some((k, v)) = l.split_once(" = ") {
            let v = v.split('#').next().unwrap_or("").trim();
            if v.parse::<f64>().is_ok() {
                out.push((i, section.clone(), k.trim().to_owned()));
            }
        }
    }
    out
}

/// `text` with line `i`'s value replaced by `value`.
fn with_value(text: &str, i: usize, value: &str) -> String {
    text.lines()
        .enumerate()
        .map(|(j, l)| match l.split_once(" = ") {
            Some((k, _)) if j == i => format!("{k} = {value}"),
            _ => l.to_owned(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

const ABSURD: [&str; 5] = ["nan", "inf", "-1", "0", "1000000000"];

/// The first numeric field of every section: every field at every absurd value goes
/// through the same parser in-process (`crates/model/tests/model/absurd_fields.rs`, in
/// milliseconds); here each section's field shows the binary's side of it, a clean
/// exit naming the key and nothing written (each `m2v` start costs libtorch's half
/// second, and all of them took minutes).
fn one_per_section(fields: Vec<(usize, String, String)>) -> Vec<(usize, String, String)> {
    let mut seen = std::collections::BTreeSet::new();
    fields
        .into_iter()
        .filter(|(_, section, _)| seen.insert(section.clone()))
        .collect()
}

#[test]
fn absurd_config_fields_fail_train_cleanly_and_write_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let text = common::m2v_ok(&["train", "--show-default-config"]);
    let fields = one_per_section(numeric_fields(&text));
    assert!(fields.len() >= 6, "{fields:?}");
    let runs: Vec<(usize, &(usize, String, String), &str)> = fields
        .iter()
        .flat_map(|f| ABSURD.iter().map(move |v| (f, *v)))
        .enumerate()
        .map(|(n, (f, v))| (n, f, v))
        .collect();
    // each run its own configuration file and output directory
    let accepted: Vec<String> = common::par_map(&runs, |(n, (i, section, key), v)| {
        let cfg = tmp.path().join(format!("c{n}.toml"));
        let out = tmp.path().join(format!("out{n}"));
        std::fs::write(&cfg, with_value(&text, *i, v)).unwrap();
        let args = [
            "train",
            "--root",
            "/nonexistent",
            "--out",
            out.to_str().unwrap(),
            "--config",
            cfg.to_str().unwrap(),
        ];
        let (code, err) = run_to_end(&args);
        assert_ne!(code, 0, "{section}.{key} = {v}: {err}");
        assert!(
            !out.exists(),
            "{section}.{key} = {v} left {}",
            out.display()
        );
        if err.contains("/nonexistent") {
            // NaN, infinities and negatives are never a configuration
            assert!(
                !["nan", "inf", "-1"].contains(v),
                "{section}.{key} = {v} was accepted: {err}"
            );
            Some(format!("{section}.{key} = {v}"))
        } else {
            assert!(
                err.contains(key.as_str()) && err.contains(cfg.to_str().unwrap()),
                "{section}.{key} = {v}: {err}"
            );
            None
        }
    })
    .into_iter()
    .flatten()
    .collect();
    eprintln!("accepted (meaningful) values: {accepted:?}");
}

#[test]
fn absurd_model_toml_fields_are_refused_by_model_info() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = common::copy_shipped_model(&tmp.path().join("m"));
    let toml = dir.join("model.toml");
    let text = std::fs::read_to_string(&toml).unwrap();
    let fields = one_per_section(numeric_fields(&text));
    assert!(fields.len() >= 6, "{fields:?}");
    let mut accepted = Vec::new();
    for (i, section, key) in fields {
        for v in ABSURD {
            std::fs::write(&toml, with_value(&text, i, v)).unwrap();
            let (code, err) = run_to_end(&["model", "info", dir.to_str().unwrap()]);
            if code == 0 {
                accepted.push(format!("{section}.{key} = {v}"));
            } else {
                assert!(
                    err.contains(key.as_str()) && err.contains("model.toml"),
                    "{section}.{key} = {v}: {err}"
                );
            }
        }
    }
    std::fs::write(&toml, &text).unwrap();
    // what a model may hold: a seed or noise of 0, a record of how it was trained
    for a in &accepted {
        assert!(
            !a.ends_with("= nan") && !a.ends_with("= inf") && !a.ends_with("= -1"),
            "accepted: {accepted:?}"
        );
    }
    eprintln!("accepted (meaningful) values: {accepted:?}");
}
