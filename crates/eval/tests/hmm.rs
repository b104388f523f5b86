//! The Gaussian HMM equals hmmlearn's GaussianHMM(covariance_type="full") to 1e-6 on the
//! same parameters and data (`golden/make_hmm_expected.py` wrote
//! `golden/hmm_expected.json`): log-likelihood, Viterbi path and log-probability, and
//! the parameters after one EM step.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_eval::hmm::GaussianHmm;
use nalgebra::{DMatrix, DVector};
use serde_json::Value;

fn mat(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-6 * b.abs().max(1.0),
        "{what}: {a} vs {b}"
    );
}

#[test]
fn the_hmm_equals_hmmlearn() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/hmm_expected.json");
    let g: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let vec = |v: &Value| -> Vec<f64> { serde_json::from_value(v.clone()).unwrap() };
    let model = |g: &Value| GaussianHmm {
        start: vec(&g["start"]),
        trans: mat(&g["trans"]),
        means: g["means"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| DVector::from_vec(vec(m)))
            .collect(),
        covs: g["covars"].as_array().unwrap().iter().map(mat).collect(),
        reg: 0.0,
    };
    let h = model(&g);
    let seqs: Vec<DMatrix<f64>> = g["seqs"].as_array().unwrap().iter().map(mat).collect();
    for (i, s) in seqs.iter().enumerate() {
        close(
            h.score(s),
            g["score"][i].as_f64().unwrap(),
            &format!("score {i}"),
        );
        let (lp, p) = h.viterbi(s);
        close(
            lp,
            g["viterbi"][i][0].as_f64().unwrap(),
            &format!("viterbi logprob {i}"),
        );
        let want: Vec<usize> = serde_json::from_value(g["viterbi"][i][1].clone()).unwrap();
        assert_eq!(p, want, "viterbi path {i}");
    }
    let mut em = h;
    em.em_step(&seqs);
    let want = model(&g["em"]);
    for k in 0..3 {
        close(em.start[k], want.start[k], "start");
        for j in 0..3 {
            close(em.trans[(k, j)], want.trans[(k, j)], "trans");
        }
        for d in 0..2 {
            close(em.means[k][d], want.means[k][d], "means");
            for e in 0..2 {
                close(em.covs[k][(d, e)], want.covs[k][(d, e)], "covars");
            }
        }
    }
}
