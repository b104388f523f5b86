//! Exact t-SNE equals scikit-learn's (`golden/make_tsne_expected.py` wrote
//! `golden/tsne_expected.json`): the joint probabilities P of the same distances, the KL
//! divergence and its gradient at the same layout, and a fitted layout's final KL
//! divergence close to scikit-learn's on the same data.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_eval::tsne::{TsneOptions, joint_probabilities, kl_divergence, squared_distances, tsne};
use nalgebra::DMatrix;
use serde_json::Value;

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn tsne_equals_scikit_learn() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/tsne_expected.json");
    let g: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let x = mat(&g["x"]);
    let d = mat(&g["distances"]);
    // our distances are scikit-learn's before its float32 cast
    let ours = squared_distances(&x);
    assert!((&ours - &d).abs().max() < 1e-4 * d.max());
    let p = joint_probabilities(&d, g["perplexity"].as_f64().unwrap());
    let want = mat(&g["p"]);
    let err = (&p - &want).abs().max();
    assert!(
        err < 1e-7,
        "P: max error {err} (largest entry {})",
        want.max()
    );
    // the divergence and gradient at a fixed layout, with scikit-learn's P
    let y = mat(&g["y"]);
    let (kl, grad) = kl_divergence(&want, &y);
    let kl_want = g["kl"].as_f64().unwrap();
    assert!((kl - kl_want).abs() < 1e-9, "KL {kl} vs {kl_want}");
    let gerr = (&grad - mat(&g["grad"])).abs().max();
    assert!(gerr < 1e-9, "gradient: max error {gerr}");
    // a fitted layout: its own random start, the same optimiser; final KL within 25 %
    let fitted = tsne(
        &x,
        &TsneOptions {
            perplexity: 10.0,
            ..TsneOptions::default()
        },
    );
    let sk = g["fitted_kl"].as_f64().unwrap();
    assert!(
        (fitted.kl_divergence - sk).abs() < 0.25 * sk + 0.02,
        "fitted KL {} vs scikit-learn's {sk}",
        fitted.kl_divergence
    );
}
