//! Every numeric field of the training configuration and of `model.toml` at absurd values
//! (NaN, infinities, -1, 0, 10^9), through the very functions `m2v train --config` and
//! `m2v model info` (every loader) read them with: refused with the key named, or accepted
//! where the value means something, never a panic and never NaN, an infinity or a
//! negative accepted. The fields are read from the texts themselves (the default
//! configuration, the shipped model's model.toml), so a new field is covered the day it
//! is added. The binary's side of it (a clean exit, nothing written) is sampled in
//! `crates/cli/tests/bad_flags.rs`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_model::checkpoint::read_model;
use m2v_model::config::{DEFAULT_CONFIG_TOML, EmbedConfig};
use std::path::Path;

const ABSURD: [&str; 5] = ["nan", "inf", "-1", "0", "1000000000"];

/// The `key = number` lines of a TOML text, with their section: (line index, section, key).
fn numeric_fields(text: &str) -> Vec<(usize, String, String)> {
    let mut section = String::new();
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.starts_with('[') {
            section = l
                .split('#')
                .next()
                .unwrap_or("")
                .trim()
                .trim_matches(|c| c == '[' || c == ']')
                .to_owned();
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

/// An error and its causes, as the binary prints them.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut src = e.source();
    while let Some(c) = src {
        s.push_str(": ");
        s.push_str(&c.to_string());
        src = c.source();
    }
    s
}

#[test]
fn every_numeric_config_field_at_absurd_values_is_refused_naming_its_key() {
    let fields = numeric_fields(DEFAULT_CONFIG_TOML);
    assert!(fields.len() > 20, "{fields:?}");
    let mut accepted = Vec::new();
    for (i, section, key) in &fields {
        for v in ABSURD {
            match EmbedConfig::from_toml(&with_value(DEFAULT_CONFIG_TOML, *i, v), "c.toml") {
                Ok(_) => {
                    // NaN, infinities and negatives are never a configuration
                    assert!(
                        !["nan", "inf", "-1"].contains(&v),
                        "[{section}] {key} = {v} was accepted"
                    );
                    accepted.push(format!("{section}.{key} = {v}"));
                }
                Err(e) => {
                    let msg = chain(&e);
                    assert!(
                        msg.contains(key.as_str()) && msg.contains("c.toml"),
                        "[{section}] {key} = {v}: {msg}"
                    );
                }
            }
        }
    }
    eprintln!("accepted (meaningful) values: {accepted:?}");
}

#[test]
fn every_numeric_model_toml_field_at_absurd_values_is_refused_by_read_model() {
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/suturing-quick");
    let text = std::fs::read_to_string(shipped.join("model.toml")).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let fields = numeric_fields(&text);
    assert!(fields.len() > 20, "{fields:?}");
    let mut accepted = Vec::new();
    for (i, section, key) in &fields {
        for v in ABSURD {
            std::fs::write(dir.join("model.toml"), with_value(&text, *i, v)).unwrap();
            match read_model(dir) {
                Ok(_) => {
                    // what a model may hold: a seed or noise of 0, a record of how it
                    // was trained
                    assert!(
                        !["nan", "inf", "-1"].contains(&v),
                        "[{section}] {key} = {v} was accepted"
                    );
                    accepted.push(format!("{section}.{key} = {v}"));
                }
                Err(e) => {
                    let msg = chain(&e);
                    assert!(msg.contains(key.as_str()), "[{section}] {key} = {v}: {msg}");
                }
            }
        }
    }
    eprintln!("accepted (meaningful) values: {accepted:?}");
}
