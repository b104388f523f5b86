//! The forward (streaming) segmenter: the state carried from frame to frame gives what
//! reading the whole sequence from its start gives, online is causal only, a reset
//! starts the stream again, and a forward segmenter's file is not a biLSTM's.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_model::policy::{Online, label_offline, label_online};
use m2v_model::segmenter::{Direction, Segmenter, SegmenterSpec};
use tch::{Device, Kind, Tensor};

fn forward(hidden: i64) -> Segmenter {
    tch::manual_seed(11);
    let spec = SegmenterSpec {
        input_dim: 8,
        hidden,
        classes: 5,
        window: 512,
        direction: Direction::Forward,
    };
    Segmenter::new(&spec, Device::Cpu).unwrap()
}

fn sequence(n: i64) -> Tensor {
    tch::manual_seed(12);
    Tensor::randn([n, 8], (Kind::Float, Device::Cpu))
}

#[test]
fn frame_by_frame_equals_the_whole_sequence_read_once() {
    let seg = forward(16);
    let seq = sequence(150);
    let offline = label_offline(&seg, &seq).unwrap();
    let online = label_online(&seg, &seq, 0).unwrap();
    assert_eq!((offline.len(), online.len()), (150, 150));
    for (a, b) in offline.iter().zip(&online) {
        assert_eq!((a.index, a.class, b.future_frames), (b.index, b.class, 0));
        for (p, q) in a.probs.iter().zip(&b.probs) {
            assert!((p - q).abs() < 1e-5, "frame {}: {p} against {q}", a.index);
        }
    }
    // the carried state matters: frame 149 alone is labelled otherwise than in its stream
    let mut fresh = Online::new(&seg, 0).unwrap();
    let last: Vec<f32> = Vec::<f32>::try_from(seq.get(149)).unwrap();
    let alone = fresh.push(&last).unwrap().unwrap();
    let gap: f32 = alone
        .probs
        .iter()
        .zip(&online[149].probs)
        .map(|(p, q)| (p - q).abs())
        .sum();
    assert!(gap > 1e-4, "the state carried nothing: {gap}");
}

#[test]
fn a_forward_segmenter_is_causal_and_a_reset_starts_the_stream_again() {
    let seg = forward(8);
    let e = Online::new(&seg, 1).unwrap_err();
    assert!(e.to_string().contains('0'), "{e}");
    let seq = sequence(20);
    let rows: Vec<Vec<f32>> = (0..20)
        .map(|i| Vec::<f32>::try_from(seq.get(i)).unwrap())
        .collect();
    let mut on = Online::new(&seg, 0).unwrap();
    let first: Vec<_> = rows.iter().map(|r| on.push(r).unwrap().unwrap()).collect();
    assert!(on.finish().unwrap().is_empty(), "nothing waits");
    on.reset();
    let again: Vec<_> = rows.iter().map(|r| on.push(r).unwrap().unwrap()).collect();
    assert_eq!(first, again);
    assert!(
        on.push(&[f32::NAN; 8]).is_err(),
        "a NaN embedding is refused"
    );
    assert!(on.push(&[0.0; 7]).is_err(), "a short embedding is refused");
}

#[test]
fn a_forward_file_loads_into_a_forward_segmenter_only() {
    let seg = forward(8);
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("seg.safetensors");
    seg.save(&f).unwrap();
    let mut back = forward(8);
    tch::manual_seed(99);
    back.load(&f).unwrap();
    let seq = sequence(30);
    assert_eq!(
        label_offline(&seg, &seq).unwrap(),
        label_offline(&back, &seq).unwrap()
    );
    let mut bi = Segmenter::new(
        &SegmenterSpec {
            direction: Direction::Bidirectional,
            ..seg.spec
        },
        Device::Cpu,
    )
    .unwrap();
    assert!(
        bi.load(&f).is_err(),
        "a biLSTM loaded a forward LSTM's file"
    );
    assert!(bi.step(&[0.0; 8], None).is_err(), "a biLSTM does not step");
}
