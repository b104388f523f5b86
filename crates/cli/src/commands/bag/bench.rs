//! `m2v bag bench`: write and read MB/s of 600 frames of 640x480 rgb8 per
//! compression, beside rosbags doing the same in the same run (bags/bench_rosbags.py).

use anyhow::{Context as _, bail};
use m2v_bag::Compression;
use m2v_bag::bench::{frames, read, write};
use std::path::PathBuf;

/// Arguments of `m2v bag bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Frames of 640x480 rgb8.
    #[arg(long, default_value_t = 600, value_parser = clap::value_parser!(u64).range(1..))]
    frames: u64,
    /// Python with rosbags (default: $M2V_PYTHON, then python3); `none` skips the rosbags column.
    #[arg(long)]
    python: Option<String>,
    /// Also write the table as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
}

/// Runs `m2v bag bench`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let tmp = tempfile::tempdir()?;
    let frames = frames(args.frames)?;
    let mb = frames.iter().map(|f| f.data.len()).sum::<usize>() as f64 / 1e6;
    let mut ours = Vec::new();
    let mut files = Vec::new();
    for (name, c) in [
        ("zstd", Compression::Zstd),
        ("lz4", Compression::Lz4),
        ("none", Compression::None),
    ] {
        let path = tmp.path().join(format!("m2v_{name}.mcap"));
        let w = write(&path, &frames, c)?;
        let (r, n) = read(&path)?;
        if n as f64 / 1e6 != mb {
            bail!("read back {n} bytes of image data, wrote {mb} MB");
        }
        let size = std::fs::metadata(&path)?.len();
        ours.push((name, w, r, size));
        files.push(path);
    }
    let python = crate::commands::python_for(args.python.as_deref());
    let theirs: Option<serde_json::Value> = if python == "none" {
        None
    } else {
        let script = crate::commands::home_file("bags/bench_rosbags.py")?;
        let out = std::process::Command::new(&python)
            .arg(&script)
            .arg(tmp.path())
            .args([&files[2], &files[0], &files[1], &files[2]])
            .output()
            .with_context(|| format!("running {python} {}", script.display()))?;
        if !out.status.success() {
            bail!(
                "{}: {}",
                script.display(),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        Some(serde_json::from_slice(&out.stdout)?)
    };
    println!(
        "{} frames of 640x480 rgb8 ({mb:.0} MB of image data), MB/s of image data:",
        args.frames
    );
    println!(
        "| compression | file MB | m2v write | rosbags write | ratio | m2v read | rosbags read | ratio |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for (name, w, r, size) in &ours {
        let tw = theirs
            .as_ref()
            .and_then(|t| t[format!("write_{name}_s")].as_f64());
        let tr = theirs
            .as_ref()
            .and_then(|t| t[format!("read_{name}_s")].as_f64());
        let f = |v: Option<f64>| v.map_or("n/a".to_owned(), |s| format!("{:.0}", mb / s));
        let ratio =
            |a: f64, b: Option<f64>| b.map_or("n/a".to_owned(), |b| format!("{:.2}x", b / a));
        println!(
            "| {name} | {:.1} | {:.0} | {} | {} | {:.0} | {} | {} |",
            *size as f64 / 1e6,
            mb / w,
            f(tw),
            ratio(*w, tw),
            mb / r,
            f(tr),
            ratio(*r, tr)
        );
        rows.push(serde_json::json!({
            "compression": name, "file_bytes": size, "m2v_write_mb_s": mb / w, "m2v_read_mb_s": mb / r,
            "rosbags_write_mb_s": tw.map(|s| mb / s), "rosbags_read_mb_s": tr.map(|s| mb / s),
        }));
    }
    if let Some(p) = &args.json {
        crate::commands::write_new(
            p,
            &serde_json::to_string_pretty(
                &serde_json::json!({"frames": args.frames, "rows": rows}),
            )?,
        )?;
    }
    Ok(())
}
