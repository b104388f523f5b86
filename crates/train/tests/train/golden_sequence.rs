//! The sequence and pose parts against PyTorch (fixtures by `golden/make_fixtures.py`),
//! and the online policy against the stateless API over the windows it names.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_model::policy::{Online, label_offline, label_online, offline_window};
use m2v_model::pose::{canonicalise, pose_loss};
use m2v_model::segmenter::{Segmenter, SegmenterSpec};
use std::collections::BTreeMap;
use std::path::Path;
use tch::{Device, Kind, Tensor};

fn fixture() -> BTreeMap<String, Tensor> {
    let p = Path::new(
        &std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned()),
    )
    .join("tests/golden/sequence_pose.safetensors");
    Tensor::read_safetensors(&p).unwrap().into_iter().collect()
}

fn max_err(a: &Tensor, b: &Tensor) -> f64 {
    assert_eq!(a.size(), b.size());
    (a - b).abs().max().double_value(&[])
}

fn fixture_segmenter(f: &BTreeMap<String, Tensor>) -> Segmenter {
    let spec = SegmenterSpec {
        input_dim: 32,
        hidden: 16,
        classes: 11,
        window: 64,
        ..SegmenterSpec::default()
    };
    let mut seg = Segmenter::new(&spec, Device::Cpu).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("seg.safetensors");
    let named: Vec<(String, Tensor)> = f
        .iter()
        .filter_map(|(k, v)| {
            k.strip_prefix("seg.")
                .map(|k| (k.to_owned(), v.shallow_clone()))
        })
        .filter(|(k, _)| k.starts_with("lstm.") || k.starts_with("out."))
        .collect();
    Tensor::write_safetensors(&named, &w).unwrap();
    seg.load(&w).unwrap();
    seg
}

#[test]
fn bilstm_forward_matches_torch_nn_lstm() {
    let f = fixture();
    let seg = fixture_segmenter(&f);
    let y = tch::no_grad(|| seg.logits(&f["seg.input"])).unwrap();
    let e = max_err(&y, &f["seg.logits"]);
    assert!(e < 1e-5, "{e:e}");
}

#[test]
fn pose_loss_and_quaternion_canonicalisation_match_pytorch() {
    let f = fixture();
    let pred = f["pose.pred"].detach().copy().set_requires_grad(true);
    let loss = pose_loss(&pred, &f["pose.target"]).unwrap();
    assert!(max_err(&loss.reshape([1]), &f["pose.loss"]) < 1e-5);
    loss.backward();
    assert!(max_err(&pred.grad(), &f["pose.dpred"]) < 1e-5);
    let c = canonicalise(&f["quat.q"]).unwrap();
    assert!(max_err(&c, &f["quat.canonical"]) < 1e-6);
}

/// The online API against the stateless API over the windows the policy names.
#[test]
fn online_labels_equal_the_stateless_api_over_the_policy_windows() {
    let f = fixture();
    let seg = fixture_segmenter(&f);
    tch::manual_seed(3);
    let n = 150usize;
    let seq = Tensor::randn([n as i64, 32], (Kind::Float, Device::Cpu));
    for look_ahead in [0usize, 8, 63] {
        let got = label_online(&seg, &seq, look_ahead).unwrap();
        assert_eq!(got.len(), n, "L = {look_ahead}: every frame labelled once");
        for (t, l) in got.iter().enumerate() {
            assert_eq!(l.index, t);
            // the window of the last 64 frames ending at t + L (at the end: the last frame)
            let end = (t + look_ahead).min(n - 1);
            let start = (end + 1).saturating_sub(64);
            let w = seq.narrow(0, start as i64, (end - start + 1) as i64);
            let p = seg.window_probs(&w).unwrap().get((t - start) as i64);
            let want = p.argmax(0, false).int64_value(&[]) as usize;
            assert_eq!(l.class, want, "L = {look_ahead}, frame {t}");
            assert_eq!(l.future_frames, end - t);
            assert!((f64::from(l.confidence) - p.max().double_value(&[])).abs() < 1e-6);
        }
    }
    // a causal stream emits each label at once; with L = 8 the first appears at frame 8
    let mut on = Online::new(&seg, 8).unwrap();
    let e: Vec<f32> = Vec::<f32>::try_from(seq.get(0)).unwrap();
    for i in 0..8 {
        assert!(on.push(&e).unwrap().is_none(), "frame {i}");
    }
    assert_eq!(on.push(&e).unwrap().map(|l| l.index), Some(0));
    assert!(Online::new(&seg, 64).is_err());
    assert!(on.push(&[0.0; 31]).is_err());
    assert!(on.push(&[f32::NAN; 32]).is_err());
}

#[test]
fn offline_labels_read_the_centred_window() {
    let f = fixture();
    let seg = fixture_segmenter(&f);
    let n = 100usize;
    let seq = Tensor::randn([n as i64, 32], (Kind::Float, Device::Cpu));
    let got = label_offline(&seg, &seq).unwrap();
    assert_eq!(
        (
            offline_window(0, n, 64),
            offline_window(50, n, 64),
            offline_window(99, n, 64)
        ),
        ((0, 64), (18, 64), (36, 64))
    );
    assert_eq!(offline_window(5, 20, 64), (0, 20));
    for t in [0usize, 31, 50, 99] {
        let (s, len) = offline_window(t, n, 64);
        let p = seg
            .window_probs(&seq.narrow(0, s as i64, len as i64))
            .unwrap()
            .get((t - s) as i64);
        assert_eq!(
            got[t].class as i64,
            p.argmax(0, false).int64_value(&[]),
            "frame {t}"
        );
    }
}
