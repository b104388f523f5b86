"""numpy biLSTM (torch.nn.LSTM layout) and offline labelling variants: see run_variants.py."""
import json, struct, os, csv
import numpy as np

def load_st(path):
    b = open(path, 'rb').read()
    n = struct.unpack('<Q', b[:8])[0]
    h = json.loads(b[8:8 + n])
    out = {}
    for k, v in h.items():
        if k == '__metadata__':
            continue
        s, e = v['data_offsets']
        assert v['dtype'] == 'F32'
        out[k] = np.frombuffer(b[8 + n + s:8 + n + e], dtype=np.float32).reshape(v['shape'])
    return out

def sig(x):
    return 1 / (1 + np.exp(-x))

def lstm_dir(x, wih, whh, bih, bhh, reverse):
    B, T, _ = x.shape
    H = whh.shape[1]
    h = np.zeros((B, H), np.float32); c = np.zeros((B, H), np.float32)
    xs = x @ wih.T + bih + bhh
    out = np.zeros((B, T, H), np.float32)
    rng = range(T - 1, -1, -1) if reverse else range(T)
    for t in rng:
        g = xs[:, t] + h @ whh.T
        i, f, gg, o = np.split(g, 4, axis=1)
        c = sig(f) * c + sig(i) * np.tanh(gg)
        h = sig(o) * np.tanh(c)
        out[:, t] = h
    return out

def probs(W, x):
    fw = lstm_dir(x, W['lstm.weight_ih_l0'], W['lstm.weight_hh_l0'], W['lstm.bias_ih_l0'], W['lstm.bias_hh_l0'], False)
    bw = lstm_dir(x, W['lstm.weight_ih_l0_reverse'], W['lstm.weight_hh_l0_reverse'], W['lstm.bias_ih_l0_reverse'], W['lstm.bias_hh_l0_reverse'], True)
    h = np.concatenate([fw, bw], -1)
    l = h @ W['out.weight'].T + W['out.bias']
    l = l - l.max(-1, keepdims=True)
    e = np.exp(l)
    return e / e.sum(-1, keepdims=True)

def centred(W, X, w=64):
    n = len(X); L = min(w, n)
    starts = [min(max(t - w // 2, 0), n - L) for t in range(n)]
    ds = sorted(set(starts))
    P = probs(W, np.stack([X[s:s + L] for s in ds]))
    pm = {s: P[k] for k, s in enumerate(ds)}
    return np.stack([pm[starts[t]][t - starts[t]] for t in range(n)])

def mean_windows(W, X, w=64, stride=1):
    n = len(X); L = min(w, n)
    ss = list(range(0, n - L + 1, stride))
    if ss[-1] != n - L:
        ss.append(n - L)
    acc = np.zeros((n, W['out.bias'].shape[0]), np.float64); cnt = np.zeros((n, 1))
    for k in range(0, len(ss), 256):
        chunk = ss[k:k + 256]
        P = probs(W, np.stack([X[s:s + L] for s in chunk]))
        for j, s in enumerate(chunk):
            acc[s:s + L] += P[j]; cnt[s:s + L] += 1
    return acc / cnt

def whole(W, X):
    return probs(W, X[None])[0]

def write(pred_dir, trial, rows, P):
    """`m2v predict`'s CSV `rows` (header first) with its labels and probabilities replaced by P's."""
    os.makedirs(pred_dir, exist_ok=True)
    head = rows[0]
    pc = [i for i, h in enumerate(head) if h.startswith('p_')]
    names = [head[i][2:] for i in pc]
    gi = head.index('gesture'); si = head.index('surgeme'); ci = head.index('confidence')
    assert len(rows) - 1 == len(P), (len(rows), len(P))
    with open(os.path.join(pred_dir, trial + '.csv'), 'w', newline='') as f:
        wr = csv.writer(f); wr.writerow(head)
        for r, p in zip((list(r) for r in rows[1:]), P):
            k = int(np.argmax(p))
            r[gi] = names[k]; r[si] = names[k]; r[ci] = '%.6f' % p[k]
            for j, i in enumerate(pc):
                r[i] = '%.6f' % p[j]
            wr.writerow(r)
