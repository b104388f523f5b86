//! `m2v bag recover IN OUT`.

use anyhow::Context as _;
use m2v_bag::{BagSummary, BagWriter, RecoverReport, WriteConfig};
use std::path::{Path, PathBuf};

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
    let (report, _) = recover_into(&data, &input.display().to_string(), &args.output)?;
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

/// Recovers `data` (the file `name`) into a new bag at `output` (`*.mcap` for a bare file,
/// otherwise a rosbag2 directory; an existing one is refused). The output is ours until it
/// holds something: a failed recovery, or one that recovers no message, leaves nothing
/// behind, so that a retry does not meet "already exists".
pub(super) fn recover_into(
    data: &[u8],
    name: &str,
    output: &Path,
) -> anyhow::Result<(RecoverReport, BagSummary)> {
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
    let report = match m2v_bag::recover(data, name, &mut out) {
        Ok(r) => r,
        Err(e) => {
            drop(out);
            remove_output();
            return Err(e.into());
        }
    };
    let summary = match out.finish() {
        Ok(s) => s,
        Err(e) => {
            remove_output();
            return Err(e.into());
        }
    };
    if report.messages == 0 {
        remove_output();
        let mut why = String::new();
        if let Some((offset, w)) = &report.stopped_at {
            why = format!(" (readable records end at byte offset {offset}: {w})");
        }
        anyhow::bail!("{name}: no message could be recovered{why}; nothing written");
    }
    Ok((report, summary))
}
