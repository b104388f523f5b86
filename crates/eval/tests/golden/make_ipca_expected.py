#!/usr/bin/env python3
"""Expected values for `crates/eval/tests/ipca.rs`: scikit-learn's IncrementalPCA
(n_components=3) fed four batches of a fixed random 46 x 6 matrix with partial_fit:
components, singular values, explained variance, mean, and the transform of the data.

Run: ~/.cache/motion2vec/venv-py/bin/python crates/eval/tests/golden/make_ipca_expected.py > crates/eval/tests/golden/ipca_expected.json
"""
import json

import numpy as np
from sklearn.decomposition import IncrementalPCA

rng = np.random.default_rng(3)
X = rng.normal(size=(46, 6)) @ rng.normal(size=(6, 6)) + rng.normal(size=6) * 3
batches = [(0, 10), (10, 25), (25, 30), (30, 46)]
p = IncrementalPCA(n_components=3)
for a, b in batches:
    p.partial_fit(X[a:b])
print(json.dumps({
    "x": X.tolist(), "batches": batches,
    "components": p.components_.tolist(), "singular_values": p.singular_values_.tolist(),
    "explained_variance": p.explained_variance_.tolist(), "mean": p.mean_.tolist(),
    "transform": p.transform(X).tolist(),
}))
