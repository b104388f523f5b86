"""How much cleaner the embedding is on the frames it trained on than on the test frames
(issue 24, RESULTS.md): 1-NN frame accuracy of each training trial against the other
training trials (leave one trial out), beside each test trial's against all training trials;
then the leave-one-out figure again with the Gaussian noise of the biLSTM's recipe
(`--rnn-noise`, std per dimension, seed 0) added to the held-out trial, to see whether that
noise makes the training trials look like the test trials.

    python gap.py ROOT EMBED_DIR RNN_JSON

EMBED_DIR is a cell's `embed/` (TRIAL.npy, TRIAL_frames.npy), RNN_JSON its rnn.json (its
per_trial keys name the test trials). The embeddings are unit-norm, so the dot product
is the cosine. Truth from ROOT's transcriptions (../truth.py).
"""
import sys, os, json
import numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
from truth import labels

root, emb, rnn = sys.argv[1:4]
test = sorted(json.load(open(rnn))['per_trial'])
trials = sorted(json.load(open(f'{emb}/embed.json'))['trials'])
X, Y, T = [], [], []
for t in trials:
    fr = np.load(f'{emb}/{t}_frames.npy').astype(int)
    X.append(np.load(f'{emb}/{t}.npy').astype(np.float32)); Y += labels(root, t, fr); T += [t] * len(fr)
X, Y, T = np.concatenate(X), np.array(Y), np.array(T)
train = ~np.isin(T, test)
rng = np.random.default_rng(0)
def nn_acc(q, ref, noise=0.0):
    x = X[q] + noise * rng.standard_normal((q.sum(), X.shape[1])).astype(np.float32)
    return (Y[ref][(x @ X[ref].T).argmax(1)] == Y[q]).mean()
def loo(noise=0.0):
    return round(float(np.mean([nn_acc(T == t, train & (T != t), noise)
                                for t in trials if t not in test])), 4)
print(json.dumps({'train_leave_one_trial_out_1nn': loo(),
                  'test_1nn': round(float(nn_acc(~train, train)), 4),
                  'train_leave_one_trial_out_1nn_with_noise': {z: loo(z) for z in (0.1, 0.15, 0.2)}}))
