"""Prototype (not built into the suite): a causal HMM forward filter over the online-causal
biLSTM posteriors, transitions counted on the training trials' labels at 3 fps.
Usage: python hmm_filter_prototype.py ROOT PRED, PRED from
`m2v predict --model models/suturing-quick --root ROOT --trials all --policy online --look-ahead 0 --no-pose --out PRED`.
Prints frame accuracy on the training and test trials, raw and filtered (RESULTS.md)."""
import csv, sys, re
from pathlib import Path
import numpy as np

root = Path(sys.argv[1]); pred = Path(sys.argv[2])
CL = ["IDLE","G1","G2","G3","G4","G5","G6","G8","G9","G10","G11"]
def gt(trial, frames):
    segs = []
    for ln in (root/"Suturing"/"transcriptions"/f"{trial}.txt").read_text().split("\n"):
        p = ln.split()
        if len(p) >= 3: segs.append((int(p[0]), int(p[1]), p[2]))
    out = []
    for f in frames:
        # transcriptions are 1-based frames; frame column 0-based
        lab = "IDLE"
        for s,e,g in segs:
            if s <= f+1 <= e: lab = g; break
        out.append(CL.index(lab))
    return np.array(out)
def load(trial):
    rows = list(csv.DictReader(open(pred/f"{trial}.csv")))
    frames = [int(r["frame"]) for r in rows]
    P = np.array([[float(r[f"p_{c}"]) for c in CL] for r in rows])
    return frames, P
trials = sorted(p.stem for p in pred.glob("*.csv"))
test = {f"Suturing_{s}005" for s in "BCDEFGHI"}
data = {t: (lambda fr_P: (fr_P[1], gt(t, fr_P[0])))(load(t)) for t in trials}
train = [t for t in trials if t not in test and t != "Suturing_H002"]
K = len(CL)
def trans(ts, pc=1.0):
    C = np.full((K,K), pc); s0 = np.full(K, pc)
    for t in ts:
        y = data[t][1]; s0[y[0]] += 1
        for a,b in zip(y[:-1], y[1:]): C[a,b] += 1
    return C/C.sum(1,keepdims=True), s0/s0.sum()
def prior(ts):
    c = np.ones(K)
    for t in ts: c += np.bincount(data[t][1], minlength=K)
    return c/c.sum()
def filt(P, A, s0, kappa=1.0, pri=None, beta=1.0):
    E = P**kappa
    if pri is not None: E = E/pri**beta
    a = s0*E[0]; a/=a.sum(); out=[a.argmax()]
    for t in range(1,len(P)):
        a = (a@A)*E[t]; a/=a.sum(); out.append(a.argmax())
    return np.array(out)
def acc(ts, fn):
    c=n=0
    for t in ts:
        P,y = data[t]; yh = fn(P); c+=(yh==y).sum(); n+=len(y)
    return c/n
A,s0 = trans(train); pri = prior(train)
print("raw  train %.4f test %.4f" % (acc(train, lambda P: P.argmax(1)), acc(sorted(test), lambda P: P.argmax(1))))
for kappa in [0.5,1.0,2.0]:
  for beta in [0.0,0.5,1.0]:
    f = lambda P: filt(P,A,s0,kappa,pri if beta else None,beta)
    print("k=%.1f b=%.1f train %.4f test %.4f" % (kappa,beta,acc(train,f),acc(sorted(test),f)))
