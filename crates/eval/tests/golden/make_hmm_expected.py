#!/usr/bin/env python3
"""Expected values for `crates/eval/tests/hmm.rs` from hmmlearn's GaussianHMM
(covariance_type="full"): on fixed random parameters (K = 3 states, D = 2) and two
sequences sampled from them, the log-likelihood of each sequence (`score`), the Viterbi
path and log-probability (`decode`), and the parameters after one EM step (`fit` with
n_iter=1, init_params="", covars_prior=0, so the M-step is plain maximum likelihood).

Run: ~/.cache/motion2vec/venv-py/bin/python crates/eval/tests/golden/make_hmm_expected.py > crates/eval/tests/golden/hmm_expected.json
"""
import json
import warnings

import numpy as np
from hmmlearn.hmm import GaussianHMM

warnings.filterwarnings("ignore")
rng = np.random.default_rng(4)
K, D = 3, 2
start = rng.dirichlet(np.ones(K))
trans = rng.dirichlet(np.ones(K) * 2, size=K) + np.eye(K) * 2
trans /= trans.sum(1, keepdims=True)
means = rng.normal(0, 2, size=(K, D))
covars = []
for _ in range(K):
    a = rng.normal(size=(D, D))
    covars.append(a @ a.T * 0.5 + np.eye(D) * 0.2)
covars = np.array(covars)


def model(**kw):
    m = GaussianHMM(n_components=K, covariance_type="full", init_params="", **kw)
    m.startprob_, m.transmat_, m.means_, m.covars_ = start, trans, means, covars
    return m


gen = model()
seqs = [gen.sample(n, random_state=s)[0] for n, s in ((40, 1), (25, 2))]
m = model()
out = {
    "start": start.tolist(), "trans": trans.tolist(), "means": means.tolist(),
    "covars": covars.tolist(), "seqs": [s.tolist() for s in seqs],
    "score": [m.score(s) for s in seqs],
    "viterbi": [[float(lp), path.tolist()] for lp, path in (m.decode(s, algorithm="viterbi") for s in seqs)],
}
em = model(n_iter=1, params="stmc", covars_prior=0.0, tol=0.0)
em.fit(np.concatenate(seqs), lengths=[len(s) for s in seqs])
out["em"] = {"start": em.startprob_.tolist(), "trans": em.transmat_.tolist(),
             "means": em.means_.tolist(), "covars": em.covars_.tolist()}
print(json.dumps(out))
