//! Golden tests against PyTorch 2.13 (the libtorch tch links) and torchvision 0.28:
//! `golden/make_fixtures.py` wrote the fixtures; see its docstring to regenerate them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_model::config::{Backbone, ModelConfig};
use m2v_model::nets::{
    EmbeddingNet, NetSpec, head::l2_normalise, spatial_softmax::spatial_softmax,
};
use m2v_train::losses::{Triplets, npairs, tcc, triplet};
use std::collections::BTreeMap;
use std::path::Path;
use tch::{Device, Kind, Tensor};

fn fixture(name: &str) -> BTreeMap<String, Tensor> {
    let p = Path::new(
        &std::env::var("CARGO_MANIFEST_DIR")
            .unwrap_or_else(|_| env!("CARGO_MANIFEST_DIR").to_owned()),
    )
    .join("tests/golden")
    .join(name);
    Tensor::read_safetensors(&p).unwrap().into_iter().collect()
}

/// Max |a - b| / max(1, |b|) elementwise.
fn rel_err(a: &Tensor, b: &Tensor) -> f64 {
    assert_eq!(a.size(), b.size());
    let a = a.to_kind(Kind::Double);
    let b = b.to_kind(Kind::Double);
    let d = (&a - &b).abs() / b.abs().clamp_min(1.0);
    d.max().double_value(&[])
}

fn close(what: &str, a: &Tensor, b: &Tensor, tol: f64) {
    let e = rel_err(a, b);
    assert!(e <= tol, "{what}: error {e:e} > {tol:e}");
}

fn leaf(t: &Tensor) -> Tensor {
    t.detach().copy().set_requires_grad(true)
}

fn idx(t: &Tensor) -> Vec<i64> {
    Vec::<i64>::try_from(t).unwrap()
}

#[test]
fn spatial_softmax_and_its_gradients_match_pytorch() {
    let f = fixture("losses.safetensors");
    let x = leaf(&f["ss.x"]);
    let t = leaf(&f["ss.temperature"]);
    let y = spatial_softmax(&x, &t).unwrap();
    close("spatial softmax", &y, &f["ss.y"], 1e-5);
    (&y * &f["ss.upstream"]).sum(Kind::Float).backward();
    close("d/dx", &x.grad(), &f["ss.dx"], 1e-5);
    close("d/dtemperature", &t.grad(), &f["ss.dtemperature"], 1e-5);
}

#[test]
fn triplet_loss_and_gradient_match_pytorch() {
    let f = fixture("losses.safetensors");
    let raw = leaf(&f["triplet.raw"]);
    let t = Triplets {
        anchor: idx(&f["triplet.a"]),
        positive: idx(&f["triplet.p"]),
        negative: idx(&f["triplet.n"]),
    };
    let loss = triplet::triplet_loss(&l2_normalise(&raw).unwrap(), &t, 0.2).unwrap();
    close("triplet loss", &loss.reshape([1]), &f["triplet.loss"], 1e-5);
    loss.backward();
    close("triplet d/draw", &raw.grad(), &f["triplet.draw"], 1e-5);
}

#[test]
fn npairs_loss_and_gradients_match_pytorch() {
    let f = fixture("losses.safetensors");
    let (a, p) = (leaf(&f["npairs.a"]), leaf(&f["npairs.p"]));
    let labels = idx(&f["npairs.labels"]);
    let loss = npairs::npairs_loss(
        &l2_normalise(&a).unwrap(),
        &l2_normalise(&p).unwrap(),
        &labels,
    )
    .unwrap();
    close("npairs loss", &loss.reshape([1]), &f["npairs.loss"], 1e-5);
    loss.backward();
    close("npairs d/da", &a.grad(), &f["npairs.da"], 1e-5);
    close("npairs d/dp", &p.grad(), &f["npairs.dp"], 1e-5);
}

#[test]
fn tcc_loss_and_gradients_match_pytorch() {
    let f = fixture("losses.safetensors");
    let (u, v) = (leaf(&f["tcc.u"]), leaf(&f["tcc.v"]));
    let loss = tcc::tcc_loss(
        &l2_normalise(&u).unwrap(),
        &l2_normalise(&v).unwrap(),
        &f["tcc.su"],
        &f["tcc.sv"],
        0.1,
        0.001,
    )
    .unwrap();
    close("tcc loss", &loss.reshape([1]), &f["tcc.loss"], 1e-5);
    loss.backward();
    close("tcc d/du", &u.grad(), &f["tcc.du"], 1e-5);
    close("tcc d/dv", &v.grad(), &f["tcc.dv"], 1e-5);
}

fn write_prefixed(f: &BTreeMap<String, Tensor>, prefix: &str, path: &Path) {
    let named: Vec<(String, Tensor)> = f
        .iter()
        .filter_map(|(k, v)| {
            k.strip_prefix(prefix)
                .map(|k| (k.to_owned(), v.shallow_clone()))
        })
        .collect();
    Tensor::write_safetensors(&named, path).unwrap();
}

#[test]
fn small_embedding_net_matches_pytorch_end_to_end() {
    let f = fixture("small_net.safetensors");
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("w.safetensors");
    write_prefixed(&f, "net.", &w);
    let mut cfg = ModelConfig::default();
    (cfg.small_channels, cfg.head_channels, cfg.head_fc) = ([4, 6, 6, 8, 8], 8, 16);
    cfg.size = "32x24".parse().unwrap();
    let mut net = EmbeddingNet::new(&NetSpec::from_config(&cfg), Device::Cpu).unwrap();
    net.load(&w).unwrap();
    let y = tch::no_grad(|| net.forward_t(&f["input"], false)).unwrap();
    close("embedding", &y, &f["output"], 1e-5);
}

#[test]
fn inception_trunk_matches_torchvision_to_mixed_5d() {
    let f = fixture("inception.safetensors");
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("inception.safetensors");
    write_prefixed(&f, "weights.", &w);
    let mut cfg = ModelConfig {
        backbone: Backbone::InceptionV3,
        ..ModelConfig::default()
    };
    cfg.size = "128x96".parse().unwrap();
    let mut net = EmbeddingNet::new(&NetSpec::from_config(&cfg), Device::Cpu).unwrap();
    let n = net.load_backbone(&w).unwrap();
    assert_eq!(
        n,
        5 * 5 + 3 * 7 * 5,
        "every trunk tensor loaded by torchvision name"
    );
    let y = tch::no_grad(|| net.features_t(&f["input"], false));
    close("Mixed_5d", &y, &f["output"], 1e-4);
}

#[test]
fn weights_of_another_backbone_fail_naming_the_tensor() {
    let f = fixture("small_net.safetensors");
    let dir = tempfile::tempdir().unwrap();
    let w = dir.path().join("small.safetensors");
    write_prefixed(&f, "net.backbone.", &w);
    let cfg = ModelConfig {
        backbone: Backbone::InceptionV3,
        size: "128x96".parse().unwrap(),
        ..ModelConfig::default()
    };
    let mut net = EmbeddingNet::new(&NetSpec::from_config(&cfg), Device::Cpu).unwrap();
    let e = net.load_backbone(&w).unwrap_err().to_string();
    assert!(e.contains("tensor Conv2d_1a_3x3.bn.bias is missing"), "{e}");
}
