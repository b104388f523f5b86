"""Offline labelling variants of one biLSTM on saved embeddings (issue 24).

Reproduces the library's offline policy (the window centred on each frame) in numpy
to 2e-6 of `m2v predict`'s probabilities, then writes prediction CSVs for the
variants, which `m2v eval` scores:

    m2v embed --model models/suturing-quick --root /work/syn2 --trials all --camera left --out emb-left
    (the same with --camera right into emb-right, and without --camera into emb-fused)
    m2v predict --model models/suturing-quick --root /work/syn2 --out pred-base --no-pose
    python run_variants.py models/suturing-quick/segmenter.safetensors pred-base OUT EMBDIR
    m2v eval --pred OUT/<variant> --root /work/syn2 --json <variant>.json

Variants: centred (the library's), mean1 / mean8 (every window holding the frame,
stride 1 / 8, probabilities averaged), whole (one pass over the whole trial), lr
(centred, left and right cameras averaged), lrf (left, right, fused), lrf_mean8.
"""
import sys, os, glob, csv
import numpy as np
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from proto import load_st, centred, mean_windows, whole, write

seg, base, out = sys.argv[1], sys.argv[2], sys.argv[3]
emb = sys.argv[4] if len(sys.argv) > 4 else '.'
W = load_st(seg)
for f in sorted(glob.glob(base + '/*.csv')):
    t = os.path.basename(f)[:-4]
    X = {v: np.load(f'{emb}/emb-{v}/{t}.npy').astype(np.float32) for v in ['left', 'right', 'fused']}
    rows = list(csv.reader(open(f)))
    head = rows[0]
    pcols = [i for i, h in enumerate(head) if h.startswith('p_')]
    pb = np.array([[float(r[i]) for i in pcols] for r in rows[1:]])
    pc = centred(W, X['fused'])
    print(t, 'max |numpy centred - m2v predict|', np.abs(pc - pb).max(), file=sys.stderr)
    var = {
        'centred': pc,
        'mean1': mean_windows(W, X['fused'], stride=1),
        'mean8': mean_windows(W, X['fused'], stride=8),
        'whole': whole(W, X['fused']),
        'lr': (centred(W, X['left']) + centred(W, X['right'])) / 2,
        'lrf': (centred(W, X['left']) + centred(W, X['right']) + pc) / 3,
        'lrf_mean8': (mean_windows(W, X['left'], stride=8) + mean_windows(W, X['right'], stride=8)
                      + mean_windows(W, X['fused'], stride=8)) / 3,
    }
    for k, P in var.items():
        write(f'{out}/{k}', t, rows, P)
