//! Labels per second of the online policy at look-ahead 0, one thread, side by side: the
//! paper's biLSTM (a 64-frame window rerun for every label) against the forward
//! streaming LSTM (one step per label, issue 46), both with 256 hidden units on 32-D
//! embeddings, 11 classes, in a stream that has run 200 frames. Criterion's throughput
//! line is labels/s.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use m2v_model::policy::Online;
use m2v_model::segmenter::{Direction, Segmenter, SegmenterSpec};
use std::hint::black_box;
use tch::Device;

fn embedding(i: usize) -> Vec<f32> {
    (0..32)
        .map(|k| (((i * 31 + k * 7) % 97) as f32 / 97.0 - 0.5) * 0.35)
        .collect()
}

fn bench(c: &mut Criterion) {
    tch::set_num_threads(1);
    let mut g = c.benchmark_group("online_causal_label");
    g.throughput(Throughput::Elements(1));
    for direction in [Direction::Bidirectional, Direction::Forward] {
        let spec = SegmenterSpec {
            direction,
            ..SegmenterSpec::default()
        };
        let seg = Segmenter::new(&spec, Device::Cpu).unwrap();
        let mut online = Online::new(&seg, 0).unwrap();
        for i in 0..200 {
            online.push(&embedding(i)).unwrap();
        }
        let mut i = 200;
        g.bench_function(direction.name(), |b| {
            b.iter(|| {
                i += 1;
                black_box(online.push(&embedding(i)).unwrap())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
