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
    let files: Vec<PathBuf> = m2v_bag::storage_files_in(dir)?
        .into_iter()
        .filter(|p| !file_name(p).ends_with(".reindexed.mcap"))
        .collect();
    if files.is_empty() {
        bail!("{}: no .mcap storage file to index", dir.display());
    }
    // each storage file, in split order: indexed as it is, or recovered first
    let mut parts: Vec<(String, BagMetadata)> = Vec::new();
    for file in &files {
        let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
        let name = file.display().to_string();
        let rel = file_name(file);
        let complete = Bag::parse(&bytes, &name)
            .ok()
            .filter(|b| b.complete)
            .map(|b| b.file_metadata(&rel));
        match complete {
            Some(md) => parts.push((rel, md)),
            None => parts.extend(recover_part(dir, file, bytes, &name, &rel)?),
        }
    }
    let Some(md) = BagMetadata::merge(&parts) else {
        bail!(
            "{}: no storage file holds a message that could be indexed",
            dir.display()
        );
    };
    let text = md.to_file_yaml().context("metadata.yaml")?;
    super::super::write_new(&meta, &text)?;
    println!(
        "wrote {} ({} messages on {} topics in {})",
        meta.display(),
        md.message_count,
        md.topics_with_message_count.len(),
        md.relative_file_paths.join(", ")
    );
    Ok(())
}

/// An unfinished storage file (SIGKILL: no summary, no footer) recovered into
/// `<stem>.reindexed.mcap` (or the one an earlier reindex wrote), with its metadata;
/// `None` when nothing in it could be kept.
fn recover_part(
    dir: &Path,
    file: &Path,
    bytes: Vec<u8>,
    name: &str,
    rel: &str,
) -> anyhow::Result<Option<(String, BagMetadata)>> {
    // unfinished (SIGKILL: no summary, no footer): recover it into a new file
    let stem = rel.trim_end_matches(".mcap").to_owned();
    let out_path = dir.join(format!("{stem}.reindexed.mcap"));
    if out_path.exists() {
        // an earlier reindex recovered it already: index that file
        let done =
            std::fs::read(&out_path).with_context(|| format!("reading {}", out_path.display()))?;
        let rel = file_name(&out_path);
        match Bag::parse(&done, &out_path.display().to_string()) {
            Ok(b) if b.complete => {
                println!("{}: recovered earlier into {rel}", file.display());
                let md = b.file_metadata(&rel);
                return Ok(Some((rel, md)));
            }
            _ => bail!(
                "{}: exists but is not a complete bag: remove it to recover {} again",
                out_path.display(),
                file.display()
            ),
        }
    }
    let (reports, summary) = match m2v_bag::recover_into(&[(bytes, name.to_owned())], &out_path) {
        Ok(r) => r,
        Err(e) => {
            // nothing in it could be kept (killed before its first chunk
            // closed): the other files are still indexed
            eprintln!("{}: skipped: {e:#}", file.display());
            return Ok(None);
        }
    };
    let (messages, chunks) = reports
        .iter()
        .fold((0, 0), |(m, c), (_, r)| (m + r.messages, c + r.chunks_ok));
    println!(
        "{}: unfinished; recovered {messages} messages from {chunks} chunks into {}",
        file.display(),
        out_path.display()
    );
    let rel = file_name(&out_path);
    let mut md = summary.metadata;
    md.relative_file_paths = vec![rel.clone()];
    for f in &mut md.files {
        f.path.clone_from(&rel);
    }
    Ok(Some((rel, md)))
}
