//! Edit and F1@k equal a line-for-line Python port of MS-TCN's eval.py on 60 fixtures
//! (`golden/make_ms_tcn_expected.py` wrote `golden/ms_tcn_expected.json`): today's
//! eval.py by default, and the 2019 one through `EvalPy::Published2019`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use m2v_eval::metrics::{EvalPy, edit_score, f1_counts, f1_counts_as};

#[test]
fn edit_and_f1_equal_ms_tcn_eval_py() {
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/ms_tcn_expected.json");
    let cases: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(cases.len(), 60);
    let seq = |v: &serde_json::Value| -> Vec<u64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_u64().unwrap())
            .collect()
    };
    for (i, c) in cases.iter().enumerate() {
        let (truth, pred) = (seq(&c["truth"]), seq(&c["pred"]));
        let edit = edit_score(&pred, &truth);
        assert!(
            (edit - c["edit"].as_f64().unwrap()).abs() < 1e-9,
            "case {i}: edit {edit} vs {}",
            c["edit"]
        );
        for (k, o, ends) in [
            ("f1@10", 0.1, EvalPy::Current),
            ("f1@25", 0.25, EvalPy::Current),
            ("f1@50", 0.5, EvalPy::Current),
            ("f1_2019@10", 0.1, EvalPy::Published2019),
            ("f1_2019@25", 0.25, EvalPy::Published2019),
            ("f1_2019@50", 0.5, EvalPy::Published2019),
        ] {
            let got = if ends == EvalPy::Current {
                f1_counts(&pred, &truth, o)
            } else {
                f1_counts_as(&pred, &truth, o, ends)
            };
            let want: Vec<f64> = c[k]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            assert_eq!(
                [got.tp as f64, got.fp as f64, got.fn_ as f64],
                [want[0], want[1], want[2]],
                "case {i} {k}"
            );
        }
    }
}

#[test]
fn today_and_2019_differ_on_the_fixtures() {
    // the fixtures exercise the one line that changed: some case's counts differ
    let path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/ms_tcn_expected.json");
    let cases: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let differ = cases
        .iter()
        .filter(|c| c["f1@10"] != c["f1_2019@10"] || c["f1@50"] != c["f1_2019@50"])
        .count();
    assert!(differ > 0);
}
