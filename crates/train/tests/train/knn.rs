//! k-NN in an embedding space equals scikit-learn's KNeighborsClassifier on a fixture
//! (`golden/make_knn_expected.py` wrote `golden/knn_expected.json`).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_train::knn::knn_predict;
use serde_json::Value;
use tch::Tensor;

fn tensor(v: &Value) -> Tensor {
    let rows: Vec<Vec<f32>> = serde_json::from_value(v.clone()).unwrap();
    let (n, d) = (rows.len() as i64, rows[0].len() as i64);
    Tensor::from_slice(&rows.concat()).reshape([n, d])
}

#[test]
fn knn_equals_scikit_learn() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/knn_expected.json");
    let g: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let labels: Vec<usize> = serde_json::from_value(g["labels"].clone()).unwrap();
    let (r, q) = (tensor(&g["reference"]), tensor(&g["query"]));
    for k in [1usize, 3, 5, 7] {
        let want: Vec<usize> =
            serde_json::from_value(g["expected"][k.to_string()].clone()).unwrap();
        assert_eq!(knn_predict(&r, &labels, &q, k).unwrap(), want, "k = {k}");
    }
}
