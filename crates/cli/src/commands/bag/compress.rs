//! `m2v bag compress BAG --compress jpeg[:QUALITY]|png --out OUT`: the bag with its
//! stereo images as image_transport's `compressed` topics, everything else as it was.

use anyhow::Context as _;
use m2v_bag::Compression;
use m2v_data::codec::Compress;
use std::path::PathBuf;

/// Arguments of `m2v bag compress`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The bag (`.mcap` file or rosbag2 directory) with raw `/stereo/{left,right}/image_raw`.
    bag: PathBuf,
    /// `jpeg`, `jpeg:QUALITY` (1-100, default 90) or `png`.
    #[arg(long, value_name = "jpeg[:QUALITY]|png")]
    compress: Compress,
    /// Chunk compression: zstd, lz4 or none.
    #[arg(long, default_value = "zstd")]
    compression: Compression,
    /// Output: a `.mcap` file, or else a rosbag2 directory. Never overwritten.
    #[arg(long)]
    out: PathBuf,
}

/// Runs `m2v bag compress`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let r = m2v_data::to_bag::compress_bag(&args.bag, &args.out, args.compress, args.compression)
        .with_context(|| format!("compressing {}", args.bag.display()))?;
    println!(
        "{}: {} camera images as {} ({:.1} MB raw -> {:.1} MB, {:.1}x), {} other messages copied -> {}",
        args.bag.display(),
        r.images,
        args.compress.format_string(),
        r.bytes.0 as f64 / 1e6,
        r.bytes.1 as f64 / 1e6,
        r.bytes.0 as f64 / r.bytes.1.max(1) as f64,
        r.copied,
        args.out.display()
    );
    Ok(())
}
