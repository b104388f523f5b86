"""How many test frames every biLSTM of the ensemble gets wrong (issue 24, RESULTS.md):

    python overlap.py ROOT PRED-0 PRED-1 ...

Truth from ROOT's transcriptions (`start end gesture` in source frames, IDLE outside),
read at each CSV row's source frame; `m2v eval` is the reference scorer, this is a
check of how the members' errors overlap.
"""
import sys, os, glob, csv
import numpy as np

root, preds = sys.argv[1], sys.argv[2:]
wrong = []
for p in preds:
    w = []
    for f in sorted(glob.glob(p + '/*.csv')):
        t = os.path.basename(f)[:-4]
        seg = [l.split() for l in open(f'{root}/Suturing/transcriptions/{t}.txt') if l.strip()]
        def truth(fr):
            return next((g for a, b, g in seg if int(a) <= fr <= int(b)), 'IDLE')
        rows = list(csv.reader(open(f)))
        gi = rows[0].index('gesture')
        w += [r[gi] != truth(int(r[0])) for r in rows[1:]]
    wrong.append(np.array(w))
W = np.array(wrong)
print('wrong, each:', W.mean(1).round(3), 'wrong under all:', W.all(0).mean().round(3),
      'under any:', W.any(0).mean().round(3))
