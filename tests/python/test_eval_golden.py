"""The committed golden values of the evaluation code are what the independent tools
compute today: MS-TCN's eval.py (ported), hmmlearn, scikit-learn's IncrementalPCA,
KNeighborsClassifier and exact t-SNE. The Rust tests compare against these files."""
import json
import subprocess
import sys

import pytest

from conftest import ROOT

SCRIPTS = [
    ("crates/eval/tests/golden/make_ms_tcn_expected.py", "crates/eval/tests/golden/ms_tcn_expected.json"),
    ("crates/eval/tests/golden/make_hmm_expected.py", "crates/eval/tests/golden/hmm_expected.json"),
    ("crates/eval/tests/golden/make_ipca_expected.py", "crates/eval/tests/golden/ipca_expected.json"),
    ("crates/train/tests/golden/make_knn_expected.py", "crates/train/tests/golden/knn_expected.json"),
    ("crates/eval/tests/golden/make_tsne_expected.py", "crates/eval/tests/golden/tsne_expected.json"),
]


def close(a, b, path="$"):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), path
        for k in a:
            close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            close(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert abs(a - b) <= 1e-9 * max(1.0, abs(b)), f"{path}: {a} vs {b}"
    else:
        assert a == b, f"{path}: {a} vs {b}"


@pytest.mark.parametrize("script,expected", SCRIPTS, ids=lambda s: s.rsplit("/", 1)[-1])
def test_golden_values_are_current(script, expected):
    out = subprocess.run([sys.executable, str(ROOT / script)], check=True,
                         capture_output=True, text=True).stdout
    close(json.loads(out), json.loads((ROOT / expected).read_text()))
