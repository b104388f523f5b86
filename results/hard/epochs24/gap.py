"""How much cleaner the embedding is on the frames it trained on than on the test frames
(issue 24, RESULTS.md): 1-NN frame accuracy of each training trial against the other
training trials (leave one trial out), beside each test trial's against all training trials.

    python gap.py ROOT EMBED_DIR RNN_JSON

EMBED_DIR is a cell's `embed/` (TRIAL.npy, TRIAL_frames.npy), RNN_JSON its rnn.json (its
per_trial keys name the test trials). The embeddings are unit-norm, so the dot product
is the cosine. Truth from ROOT's transcriptions, IDLE outside.
"""
import sys, json
import numpy as np

root, emb, rnn = sys.argv[1:4]
test = sorted(json.load(open(rnn))['per_trial'])
trials = sorted(json.load(open(f'{emb}/embed.json'))['trials'])
X, Y, T = [], [], []
for t in trials:
    seg = [l.split() for l in open(f'{root}/Suturing/transcriptions/{t}.txt') if l.strip()]
    fr = np.load(f'{emb}/{t}_frames.npy').astype(int)
    y = [next((g for a, b, g in seg if int(a) <= f <= int(b)), 'IDLE') for f in fr]
    X.append(np.load(f'{emb}/{t}.npy').astype(np.float32)); Y += y; T += [t] * len(fr)
X, Y, T = np.concatenate(X), np.array(Y), np.array(T)
train = ~np.isin(T, test)
def nn_acc(q, ref):
    s = X[q] @ X[ref].T
    return (Y[ref][s.argmax(1)] == Y[q]).mean()
loo = [nn_acc(T == t, train & (T != t)) for t in trials if t not in test]
tst = nn_acc(~train, train)
print(json.dumps({'train_leave_one_trial_out_1nn': round(float(np.mean(loo)), 4),
                  'test_1nn': round(float(tst), 4)}))
