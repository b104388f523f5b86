"""How many test frames every biLSTM of the ensemble gets wrong (issue 24, RESULTS.md):

    python overlap.py ROOT PRED-0 PRED-1 ...

Truth from ROOT's transcriptions (../truth.py), read at each CSV row's source frame;
`m2v eval` is the reference scorer, this is a check of how the members' errors overlap.
"""
import sys, os, glob, csv
import numpy as np
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
from truth import labels

root, preds = sys.argv[1], sys.argv[2:]
wrong = []
for p in preds:
    w = []
    for f in sorted(glob.glob(p + '/*.csv')):
        t = os.path.basename(f)[:-4]
        rows = list(csv.reader(open(f)))
        gi = rows[0].index('gesture')
        y = labels(root, t, [int(r[0]) for r in rows[1:]])
        w += [r[gi] != g for r, g in zip(rows[1:], y)]
    wrong.append(np.array(w))
W = np.array(wrong)
print('wrong, each:', W.mean(1).round(3), 'wrong under all:', W.all(0).mean().round(3),
      'under any:', W.any(0).mean().round(3))
