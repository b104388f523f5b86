"""Issue 24: does averaging the embedding over the frames between two 3 fps frames buy
accuracy? Reads an `m2v embed` directory at 3 fps (REF) and one of the same model at a
higher rate (HI), writes OUT in REF's layout where each 3 fps row is the mean of HI's rows
whose source frame lies within half a 3 fps period of it (renormalised to unit length,
as the fused embedding is), then `m2v seqmodel --embed OUT` reads it:

    python pool.py REF HI OUT
"""
import sys, os, glob, shutil
import numpy as np

ref, hi, out = sys.argv[1:4]
os.makedirs(out)
shutil.copy(os.path.join(ref, 'embed.json'), out)
for f in sorted(glob.glob(ref + '/*_frames.npy')):
    t = os.path.basename(f)[:-len('_frames.npy')]
    fr = np.load(f)
    hx, hf = np.load(f'{hi}/{t}.npy'), np.load(f'{hi}/{t}_frames.npy')
    step = np.median(np.diff(fr))
    rows, pooled = [], []
    for s in fr:
        d = np.abs(hf - s)
        m = d <= step / 2 - 1e-9
        if not m.any():
            m = d == d.min()
        v = hx[m].mean(0)
        rows.append(v / max(np.linalg.norm(v), 1e-12))
        pooled.append(m.sum())
    np.save(f'{out}/{t}.npy', np.asarray(rows, dtype=np.float32))
    np.save(f'{out}/{t}_frames.npy', fr)
    print(t, len(fr), 'rows, mean', float(np.mean(pooled)), 'high-rate rows each', file=sys.stderr)
