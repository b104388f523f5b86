"""Averages the class probabilities of several `m2v predict` runs (one per biLSTM) and
writes the ensemble's CSVs, which `m2v eval` scores (issue 24; run.sh makes the inputs):

    python ensemble.py OUT PRED-0 PRED-1 ...
    m2v eval --pred OUT --root /work/syn2 --json OUT.json
"""
import sys, os, glob, csv
import numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'pooling'))
from proto import write

out, preds = sys.argv[1], sys.argv[2:]
for f in sorted(glob.glob(preds[0] + '/*.csv')):
    t = os.path.basename(f)
    runs = [list(csv.reader(open(os.path.join(p, t)))) for p in preds]
    head = runs[0][0]
    pc = [i for i, h in enumerate(head) if h.startswith('p_')]
    P = np.mean([[[float(r[i]) for i in pc] for r in rows[1:]] for rows in runs], axis=0)
    write(out, t[:-4], runs[0], P)
