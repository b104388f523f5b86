//! `m2v bag reindex DIR`: rebuilds a rosbag2 directory's `metadata.yaml` (rosbag2's
//! `ros2 bag reindex`), for a recording killed before it could write it (SIGKILL, a
//! power cut). A complete storage file is indexed as it is; an unfinished one (no summary,
//! no footer) is first recovered, every complete chunk of it, into `NAME.reindexed.mcap`
//! beside it: the original file is never changed.

use anyhow::{Context as _, bail};
use m2v_bag::{Bag, BagMetadata};
use std::path::{Path, PathBuf};

/// Arguments of `m2v bag reindex`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The rosbag2 directory (its .mcap storage files without a metadata.yaml).
    dir: PathBuf,
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Runs `m2v bag reindex`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let dir = &args.dir;
    if !dir.is_dir() {
        bail!(
            "{}: not a directory (reindex rebuilds a rosbag2 directory's metadata.yaml)",
            dir.display()
        );
    }
    let meta = dir.join("metadata.yaml");
    if meta.exists() {
        bail!(
            "{}: already exists: nothing to reindex (move it away to rebuild it)",
            meta.display()
        );
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "mcap") && !file_name(p).ends_with(".reindexed.mcap")
        })
        .collect();
    files.sort();
    let Some(file) = files.first() else {
        bail!("{}: no .mcap storage file to index", dir.display());
    };
    if files.len() > 1 {
        bail!(
            "{}: {} storage files; split bags are not supported yet (reindex one at a time)",
            dir.display(),
            files.len()
        );
    }
    let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
    let name = file.display().to_string();
    let complete = Bag::parse(&bytes, &name).ok().and_then(|b| b.rosbag2);
    let (storage, mut md): (PathBuf, BagMetadata) = match complete {
        Some(md) => (file.clone(), md),
        None => {
            // unfinished (or without our metadata record): recover it into a new file
            let stem = file_name(file).trim_end_matches(".mcap").to_owned();
            let out_path = dir.join(format!("{stem}.reindexed.mcap"));
            let (report, summary) = super::recover::recover_into(&bytes, &name, &out_path)?;
            println!(
                "{}: unfinished; recovered {} messages from {} chunks into {}",
                file.display(),
                report.messages,
                report.chunks_ok,
                out_path.display()
            );
            (out_path, summary.metadata)
        }
    };
    let rel = file_name(&storage);
    md.relative_file_paths = vec![rel.clone()];
    for f in &mut md.files {
        f.path.clone_from(&rel);
    }
    let text = md.to_file_yaml().context("metadata.yaml")?;
    super::super::write_new(&meta, &text)?;
    println!(
        "wrote {} ({} messages on {} topics in {rel})",
        meta.display(),
        md.message_count,
        md.topics_with_message_count.len()
    );
    Ok(())
}
