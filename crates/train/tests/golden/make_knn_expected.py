#!/usr/bin/env python3
"""Expected labels for `crates/train/tests/train/knn.rs`: scikit-learn's KNeighborsClassifier
(brute force, Euclidean, uniform weights) on a fixed random reference set of two
classes (odd k: no vote ties, where sklearn takes the smallest label and we the
nearer neighbour's) for k = 1, 3, 5, 7.

Run: ~/.cache/motion2vec/venv-py/bin/python crates/train/tests/golden/make_knn_expected.py > crates/train/tests/golden/knn_expected.json
"""
import json

import numpy as np
from sklearn.neighbors import KNeighborsClassifier

rng = np.random.default_rng(11)
ref = rng.normal(size=(40, 4)).astype(np.float32)
labels = (ref[:, 0] + 0.5 * rng.normal(size=40) > 0).astype(int)
query = rng.normal(size=(25, 4)).astype(np.float32)
out = {"reference": ref.tolist(), "labels": labels.tolist(), "query": query.tolist(), "expected": {}}
for k in (1, 3, 5, 7):
    clf = KNeighborsClassifier(n_neighbors=k, algorithm="brute").fit(ref, labels)
    out["expected"][str(k)] = clf.predict(query).tolist()
print(json.dumps(out))
