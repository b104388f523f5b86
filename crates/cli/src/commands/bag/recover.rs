//! `m2v bag recover IN OUT`.

use anyhow::Context as _;
use m2v_bag::{recover_into, storage_files};
use std::path::PathBuf;

/// Arguments of `m2v bag recover`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The damaged `.mcap`, or a rosbag2 directory: every storage file it lists (or, without
    /// a readable metadata.yaml, every .mcap in it, in split order) goes into one new bag.
    input: PathBuf,
    /// The new bag: `*.mcap` for a bare file, otherwise a rosbag2 directory. Must not exist.
    output: PathBuf,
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
