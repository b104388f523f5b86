//! `m2v bag recover IN OUT`.

use anyhow::Context as _;
use m2v_bag::{BagSummary, BagWriter, RecoverReport, WriteConfig};
use std::path::{Path, PathBuf};

/// Arguments of `m2v bag recover`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The damaged `.mcap`, or a rosbag2 directory: every storage file it lists (or, without
    /// a readable metadata.yaml, every .mcap in it, in split order) goes into one new bag.
    input: PathBuf,
    /// The new bag: `*.mcap` for a bare file, otherwise a rosbag2 directory. Must not exist.
    output: PathBuf,
}

/// The storage files of `input`: itself, or those of the directory.
pub(super) fn storage_files(input: &Path) -> anyhow::Result<Vec<PathBuf>> {
    if !input.is_dir() {
        return Ok(vec![input.to_owned()]);
    }
    let listed = std::fs::read_to_string(input.join("metadata.yaml"))
        .ok()
        .and_then(|t| m2v_bag::BagMetadata::from_file_yaml(&t).ok())
        .map(|md| {
            md.relative_file_paths
                .iter()
                .map(|r| input.join(r))
                .filter(|p| {
                    let there = p.is_file();
                    if !there {
                        eprintln!(
                            "{}: listed in metadata.yaml but missing: not recovered",
                            p.display()
                        );
                    }
                    there
                })
                .collect::<Vec<_>>()
        })
        .filter(|v| !v.is_empty());
    let files = match listed {
        Some(f) => f,
        None => m2v_bag::storage_files_in(input)?,
    };
    if files.is_empty() {
        anyhow::bail!("{}: no .mcap file in the directory", input.display());
    }
    Ok(files)
}

/// Runs `m2v bag recover`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut inputs = Vec::new();
    for f in storage_files(&args.input)? {
        let data = std::fs::read(&f).with_context(|| format!("reading {}", f.display()))?;
        inputs.push((data, f.display().to_string()));
    }
    let (reports, _) = recover_into(&inputs, &args.output)?;
    let messages: u64 = reports.iter().map(|(_, r)| r.messages).sum();
    let chunks: u64 = reports.iter().map(|(_, r)| r.chunks_ok).sum();
    println!(
        "recovered {messages} messages from {chunks} chunks into {}",
        args.output.display()
    );
    let mut per_topic: std::collections::BTreeMap<&str, u64> = Default::default();
    for (_, r) in &reports {
        for (t, n) in &r.per_topic {
            *per_topic.entry(t).or_default() += n;
        }
    }
    for (topic, n) in &per_topic {
        println!("  {topic}: {n}");
    }
    for (name, report) in &reports {
        let at = if reports.len() > 1 {
            format!("{name}: ")
        } else {
            String::new()
        };
        for (offset, why) in &report.chunks_bad {
            println!("  {at}skipped the chunk at byte offset {offset}: {why}");
        }
        if let Some((offset, why)) = &report.stopped_at {
            println!("  {at}readable records end at byte offset {offset}: {why}");
        }
        if report.orphaned > 0 {
            println!(
                "  {at}{} messages lost: their channel was declared only in a damaged part",
                report.orphaned
            );
        }
    }
    Ok(())
}

/// Recovers each of `inputs` (the bytes of a file and its name), in order, into one new
/// bag at `output` (`*.mcap` for a bare file, otherwise a rosbag2 directory; an existing
/// one is refused). The output is ours until it holds something: a failed recovery, or
/// one that recovers no message, leaves nothing behind, so that a retry does not meet
/// "already exists".
pub(super) fn recover_into(
    inputs: &[(Vec<u8>, String)],
    output: &Path,
) -> anyhow::Result<(Vec<(String, RecoverReport)>, BagSummary)> {
    if output.exists() {
        anyhow::bail!(
            "{}: already exists (refusing to overwrite)",
            output.display()
        );
    }
    let remove_output = || {
        let _ = if output.is_dir() {
            std::fs::remove_dir_all(output)
        } else {
            std::fs::remove_file(output)
        };
    };
    let cfg = WriteConfig::default();
    let mut out = if output.extension().is_some_and(|e| e == "mcap") {
        BagWriter::create_file(output, cfg)?
    } else {
        BagWriter::create_dir(output, cfg)?
    };
    let mut reports = Vec::new();
    for (data, name) in inputs {
        match m2v_bag::recover(data, name, &mut out) {
            Ok(r) => reports.push((name.clone(), r)),
            Err(e) => {
                drop(out);
                remove_output();
                return Err(e.into());
            }
        }
    }
    let summary = match out.finish() {
        Ok(s) => s,
        Err(e) => {
            remove_output();
            return Err(e.into());
        }
    };
    if reports.iter().all(|(_, r)| r.messages == 0) {
        remove_output();
        let why: Vec<String> = reports
            .iter()
            .map(|(name, r)| match &r.stopped_at {
                Some((offset, w)) => {
                    format!("{name}: readable records end at byte offset {offset}: {w}")
                }
                None => format!("{name}: no message in any intact chunk"),
            })
            .collect();
        anyhow::bail!(
            "no message could be recovered ({}); nothing written",
            why.join("; ")
        );
    }
    Ok((reports, summary))
}
