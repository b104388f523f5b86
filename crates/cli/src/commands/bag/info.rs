//! `m2v bag info BAG [--json]`.

use anyhow::Context as _;
use m2v_bag::BagFile;
use std::path::PathBuf;

/// Arguments of `m2v bag info`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A `.mcap` file or a rosbag2 directory.
    bag: PathBuf,
    /// Print JSON instead of the table.
    #[arg(long)]
    json: bool,
}

fn human_bytes(n: u64) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", units[u])
    }
}

/// Runs `m2v bag info`.
pub fn run(args: &Args) -> anyhow::Result<()> {
    let file = BagFile::open(&args.bag)?;
    let bag = file
        .bag()
        .with_context(|| format!("reading {}", args.bag.display()))?;
    let topics = bag.topics();
    let (start, end) = bag.time_range_ns().unwrap_or((0, 0));
    let total: u64 = topics.iter().map(|t| t.count).sum();
    let compression: Vec<String> = bag
        .compression()
        .iter()
        .map(|(c, n)| format!("{} ({n} chunks)", if c.is_empty() { "none" } else { c }))
        .collect();
    let size = file.size_bytes();
    let files: Vec<String> = file
        .mcap_paths
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    if args.json {
        let v = serde_json::json!({
            "files": files,
            "bag_size_bytes": size,
            "storage_id": "mcap",
            "profile": bag.profile,
            "library": bag.library,
            "rosbag2_version": bag.rosbag2.as_ref().map(|m| m.version),
            "ros_distro": bag.rosbag2.as_ref().map(|m| m.ros_distro.clone()),
            "start_ns": start,
            "end_ns": end,
            "duration_s": (end - start) as f64 / 1e9,
            "message_count": total,
            "chunks": bag.chunk_count(),
            "compression": bag.compression(),
            "topics": topics.iter().map(|t| serde_json::json!({
                "topic": t.topic, "type": t.type_name, "count": t.count, "serialization_format": t.message_encoding,
            })).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(());
    }
    for (i, f) in files.iter().enumerate() {
        let lead = if i == 0 { "Files:" } else { "" };
        println!("{lead:19}{f}");
    }
    println!("Bag size:          {}", human_bytes(size));
    println!("Storage id:        mcap");
    println!(
        "Profile:           {} (written by {})",
        bag.profile, bag.library
    );
    if let Some(md) = &bag.rosbag2 {
        println!(
            "ROS Distro:        {} (rosbag2 metadata version {})",
            md.ros_distro, md.version
        );
    }
    println!("Duration:          {:.9}s", (end - start) as f64 / 1e9);
    println!("Start:             {:.9} s", start as f64 / 1e9);
    println!("End:               {:.9} s", end as f64 / 1e9);
    println!("Messages:          {total}");
    println!(
        "Chunks:            {} ({})",
        bag.chunk_count(),
        compression.join(", ")
    );
    let width = topics.iter().map(|t| t.topic.len()).max().unwrap_or(0);
    for (i, t) in topics.iter().enumerate() {
        let lead = if i == 0 {
            "Topic information: "
        } else {
            "                   "
        };
        println!(
            "{lead}Topic: {:width$} | Type: {} | Count: {} | Serialization Format: {}",
            t.topic, t.type_name, t.count, t.message_encoding
        );
    }
    Ok(())
}
