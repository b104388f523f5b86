#!/usr/bin/env python3
"""Gradient-boosting frame accuracy on the kinematics of a JIGSAWS-layout set: the
classifier figure of `m2v data stats`' table (real JIGSAWS Suturing: 0.908), computed
with scikit-learn, which our Rust does not reimplement.

Usage: scripts/stats_gb.py ROOT [--fps 3] [--json OUT]

Same definitions as `m2v data stats`: samples at 3 fps (every 10th 30 Hz row, from row
0), labels from the transcriptions (IDLE outside every interval), the paper's split
(each surgeon's highest-numbered trial is the test trial; the corrupt trial
Suturing_H002 excluded, as in m2v_data::layout). Features: the 76 kinematics columns,
plus each PSM's tool-tip position and gripper angle minus their values 1 s and 2 s
before and after (clamped at the trial's ends). Model: sklearn's
HistGradientBoostingClassifier(max_iter=200, learning_rate=0.1), seed 0.
Run it with the project's Python: ~/.cache/motion2vec/venv-py/bin/python.
"""
import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

CORRUPT = {"Suturing_H002"}  # crates/data/src/layout.rs CORRUPT_TRIALS
CLASSES = ["G1", "G2", "G3", "G4", "G5", "G6", "G8", "G9", "G10", "G11"]
# columns (0-based) of PSM-L / PSM-R position and gripper in the 76-column rows
PSM_POS = [(38, 39, 40), (57, 58, 59)]
PSM_GRIP = [56, 75]


def trial_series(root, name, step):
    kin = np.loadtxt(root / "Suturing/kinematics/AllGestures" / f"{name}.txt", ndmin=2)
    labels = np.zeros(len(kin), dtype=int)  # 0 = IDLE
    tr = root / "Suturing/transcriptions" / f"{name}.txt"
    for line in tr.read_text().split("\n"):
        parts = line.split()
        if len(parts) >= 3:
            a, b, g = int(parts[0]), int(parts[1]), parts[2]
            labels[a - 1:min(b, len(kin))] = CLASSES.index(g) + 1 if g in CLASSES else 0
    idx = np.arange(0, len(kin), step)
    return kin[idx], labels[idx]


def features(kin, fps):
    cols = [kin]
    base = [kin[:, list(p)] for p in PSM_POS] + [kin[:, [g]] for g in PSM_GRIP]
    n = len(kin)
    for secs in (1, 2):
        k = int(round(secs * fps))
        for sign in (-1, 1):
            j = np.clip(np.arange(n) + sign * k, 0, n - 1)
            cols.extend(b[j] - b for b in base)
    return np.hstack(cols)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("root", type=Path)
    ap.add_argument("--fps", type=float, default=3.0)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    from sklearn.ensemble import HistGradientBoostingClassifier

    names = sorted(p.stem for p in (a.root / "Suturing/transcriptions").glob("Suturing_*.txt")
                   if (a.root / "Suturing/kinematics/AllGestures" / p.name).is_file())
    names = [n for n in names if n not in CORRUPT]
    last = {}
    for n in names:
        m = re.match(r"Suturing_([A-Z])(\d+)$", n)
        last[m[1]] = max(last.get(m[1], 0), int(m[2]))
    step = int(round(30 / a.fps))
    X_tr, y_tr, X_te, y_te = [], [], [], []
    for n in names:
        kin, y = trial_series(a.root, n, step)
        X = features(kin, a.fps)
        m = re.match(r"Suturing_([A-Z])(\d+)$", n)
        if int(m[2]) == last[m[1]]:
            X_te.append(X), y_te.append(y)
        else:
            X_tr.append(X), y_tr.append(y)
    if not X_tr or not X_te:
        sys.exit("the paper split needs at least 2 trials per surgeon")
    X_tr, y_tr, X_te, y_te = map(np.concatenate, (X_tr, y_tr, X_te, y_te))
    clf = HistGradientBoostingClassifier(max_iter=200, learning_rate=0.1, random_state=0)
    clf.fit(X_tr, y_tr)
    acc = float((clf.predict(X_te) == y_te).mean())
    print(f"{a.root}: gradient boosting on kinematics + deltas at +-1 s, +-2 s: "
          f"frame accuracy {acc:.3f} ({len(y_te)} test frames; real JIGSAWS 0.908)")
    if a.json:
        a.json.write_text(json.dumps({"gradient_boosting_accuracy": acc, "test_frames": int(len(y_te))}))


if __name__ == "__main__":
    main()
