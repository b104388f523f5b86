//! Write and read throughput of 600 frames of 640x480 rgb8 per compression
//! (the Python side, rosbags in the same run, is `bags/bench_rosbags.py`; see BENCHMARKS.md).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use m2v_bag::{Bag, BagWriter, Compression, Qos, WriteConfig};
use motion2vec_msgs::{builtin_interfaces::Time, sensor_msgs::Image, std_msgs::Header};

fn frames() -> Vec<Image> {
    (0..600u64)
        .map(|i| {
            // a smooth synthetic scene: compressible like video, not like zeros
            let data = (0..480u32 * 640 * 3)
                .map(|k| (((k / 3 % 640) / 4 + (k / 1920) / 3 + (k % 3) * 40) as u64 + i) as u8)
                .collect();
            let h = Header {
                stamp: Time::from_nanos(i * 33_333_333),
                frame_id: "left".into(),
            };
            Image::packed(h, 640, 480, "rgb8", data).expect("valid image")
        })
        .collect()
}

fn write(frames: &[Image], compression: Compression) -> Vec<u8> {
    let mut cur = std::io::Cursor::new(Vec::with_capacity(200 << 20));
    let mut w = BagWriter::new(
        &mut cur,
        "bench.mcap",
        WriteConfig {
            compression,
            ..Default::default()
        },
    )
    .expect("writer");
    let ch = w
        .add_topic::<Image>("/stereo/left/image_raw", &Qos::default())
        .expect("topic");
    for (i, f) in frames.iter().enumerate() {
        w.write(ch, i as u64 * 33_333_333, f).expect("write");
    }
    w.finish().expect("finish");
    cur.into_inner()
}

fn bench(c: &mut Criterion) {
    let frames = frames();
    let bytes: u64 = frames.iter().map(|f| f.data.len() as u64).sum();
    let mut g = c.benchmark_group("bag_600x640x480_rgb8");
    g.sample_size(10).throughput(Throughput::Bytes(bytes));
    for (name, comp) in [
        ("zstd", Compression::Zstd),
        ("lz4", Compression::Lz4),
        ("none", Compression::None),
    ] {
        g.bench_function(format!("write_{name}"), |b| b.iter(|| write(&frames, comp)));
        let file = write(&frames, comp);
        g.bench_function(format!("read_{name}"), |b| {
            b.iter(|| {
                let bag = Bag::parse(&file, "bench.mcap").expect("parse");
                bag.messages()
                    .map(|m| {
                        m.expect("message")
                            .decode::<Image>()
                            .expect("image")
                            .data
                            .len()
                    })
                    .sum::<usize>()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
