//! `m2v bag recover IN OUT`.

use anyhow::Context as _;
use m2v_bag::{BagWriter, WriteConfig};
use std::path::PathBuf;

/// Arguments of `m2v bag recover`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The damaged `.mcap` (for a directory bag, its .mcap file).
    input: PathBuf,
    /// The new bag: `*.mcap` for a bare file, otherwise a rosbag2 directory. Must not exist.
    output: PathBuf,
}

/// Runs `m2v bag recover`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let input = if args.input.is_dir() {
        std::fs::read_dir(&args.input)
            .with_context(|| format!("reading {}", args.input.display()))?
            .filter_map(Result::ok)
            .map(|e| e.path())
            .find(|p| p.extension().is_some_and(|e| e == "mcap"))
            .with_context(|| format!("{}: no .mcap file in the directory", args.input.display()))?
    } else {
        args.input.clone()
    };
    let data = std::fs::read(&input).with_context(|| format!("reading {}", input.display()))?;
    let cfg = WriteConfig::default();
    let mut out = if args.output.extension().is_some_and(|e| e == "mcap") {
        BagWriter::create_file(&args.output, cfg)?
    } else {
        BagWriter::create_dir(&args.output, cfg)?
    };
    let report = m2v_bag::recover(&data, &input.display().to_string(), &mut out)?;
    out.finish()?;
    println!(
        "recovered {} messages from {} chunks into {}",
        report.messages,
        report.chunks_ok,
        args.output.display()
    );
    for (topic, n) in &report.per_topic {
        println!("  {topic}: {n}");
    }
    for (offset, why) in &report.chunks_bad {
        println!("  skipped the chunk at byte offset {offset}: {why}");
    }
    if let Some((offset, why)) = &report.stopped_at {
        println!("  readable records end at byte offset {offset}: {why}");
    }
    if report.orphaned > 0 {
        println!(
            "  {} messages lost: their channel was declared only in a damaged part",
            report.orphaned
        );
    }
    Ok(())
}
