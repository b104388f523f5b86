//! Incremental PCA equals scikit-learn's IncrementalPCA.partial_fit over the same
//! batches (`golden/make_ipca_expected.py` wrote `golden/ipca_expected.json`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_eval::ipca::IncrementalPca;
use nalgebra::DMatrix;
use serde_json::Value;

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

#[test]
fn ipca_equals_scikit_learn() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/ipca_expected.json");
    let g: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let x = mat(&g["x"]);
    let mut p = IncrementalPca::new(3, 6);
    for b in g["batches"].as_array().unwrap() {
        let (a, e) = (
            b[0].as_u64().unwrap() as usize,
            b[1].as_u64().unwrap() as usize,
        );
        p.partial_fit(&x.rows(a, e - a).into_owned()).unwrap();
    }
    let close = |a: &DMatrix<f64>, b: &DMatrix<f64>, what: &str| {
        assert_eq!(a.shape(), b.shape(), "{what}");
        let err = (a - b).abs().max();
        assert!(err < 1e-8, "{what}: max error {err}");
    };
    close(&p.components, &mat(&g["components"]), "components");
    close(&p.transform(&x), &mat(&g["transform"]), "transform");
    let v = |k: &str| -> Vec<f64> { serde_json::from_value(g[k].clone()).unwrap() };
    for (a, b) in p.singular_values.iter().zip(v("singular_values")) {
        assert!((a - b).abs() < 1e-8, "singular values {a} vs {b}");
    }
    for (a, b) in p.explained_variance.iter().zip(v("explained_variance")) {
        assert!((a - b).abs() < 1e-8, "explained variance {a} vs {b}");
    }
    for (a, b) in p.mean.iter().zip(v("mean")) {
        assert!((a - b).abs() < 1e-10, "mean {a} vs {b}");
    }
    // too small a batch, or the wrong width, is refused
    assert!(p.partial_fit(&DMatrix::zeros(2, 6)).is_err());
    assert!(p.partial_fit(&DMatrix::zeros(5, 4)).is_err());
}
