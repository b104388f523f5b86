#!/usr/bin/env python3
"""Expected values for `crates/eval/tests/tsne.rs`: scikit-learn's exact t-SNE on a
fixed 45 x 5 fixture of three clusters: the squared distances as its
`_joint_probabilities` sees them (cast to float32), the joint probabilities P, the KL
divergence and gradient of a fixed 2-D layout (`_kl_divergence`, one degree of freedom),
and the final KL divergence of `TSNE(method="exact", perplexity=10, init="random")`.

Run: ~/.cache/motion2vec/venv-py/bin/python crates/eval/tests/golden/make_tsne_expected.py > crates/eval/tests/golden/tsne_expected.json
"""
import json

import numpy as np
from scipy.spatial.distance import squareform
from sklearn.manifold import TSNE
from sklearn.manifold._t_sne import _joint_probabilities, _kl_divergence
from sklearn.metrics import pairwise_distances

rng = np.random.default_rng(11)
centres = rng.normal(size=(3, 5)) * 4
X = np.concatenate([c + rng.normal(size=(15, 5)) for c in centres])
D = pairwise_distances(X, squared=True).astype(np.float32).astype(np.float64)
P = _joint_probabilities(D, 10.0, 0)
Y = rng.normal(size=(45, 2))
kl, grad = _kl_divergence(Y.ravel(), P, 1, 45, 2)
fit = TSNE(n_components=2, perplexity=10.0, method="exact", init="random",
           learning_rate="auto", random_state=0).fit(X)
print(json.dumps({
    "x": X.tolist(), "distances": D.tolist(), "perplexity": 10.0,
    "p": squareform(P).tolist(), "y": Y.tolist(), "kl": float(kl),
    "grad": grad.reshape(45, 2).tolist(), "fitted_kl": float(fit.kl_divergence_),
}))
