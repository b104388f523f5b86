"""Issue 24: the cross-fitted recipe's figures over its seeds, from the JSON files that
folds.sh, seeds.sh and control.sh wrote (copied here), beside the 24-epoch Table I cells
(../epochs24). Prints a markdown table; mean ± std is numpy's population std, as RESULTS.md's
other tables. Run: python results/hard/crossfit/summary.py [SEEDS...] (default 0 1 2 3)."""
import json
import os
import sys

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))


def load(*parts):
    p = os.path.join(here, *parts)
    return json.load(open(p)) if os.path.exists(p) else None


def fig(v):
    return "-" if v is None else f"{v['accuracy']:.3f} / {v['edit']:.1f}"


def mean_std(vs, bold=False):
    vs = [v for v in vs if v is not None]
    if not vs:
        return "-"
    a = np.array([v["accuracy"] for v in vs])
    e = np.array([v["edit"] for v in vs])
    b = "**" if bold else ""
    return f"{b}{a.mean():.3f} ± {a.std():.3f}{b} / {e.mean():.1f} (n={len(vs)})"


seeds = sys.argv[1:] or ["0", "1", "2", "3"]
cols = {k: [] for k in ["f1", "f2", "ens", "cell", "ens_on", "cell_on"]}
print("| seed | fold 1's model, `all` | fold 2's model, `all` | ensemble of the two | "
      "24-epoch cell | difference | ensemble, online causal | cell, online causal |")
print("|---|---|---|---|---|---|---|---|")
for s in seeds:
    f1 = load("K2", f"seed{s}", "fold1", "rnn-all.json")
    f2 = load("K2", f"seed{s}", "fold2", "rnn-all.json")
    ens = load("K2", f"seed{s}", "ens-all.json")
    cell = load("..", "epochs24", f"rnn_seed{s}.json")
    ens_on = load("K2", f"seed{s}", "ens-all-online.json")
    cell_on = load("..", "epochs24", f"online_causal_seed{s}.json")
    for k, v in zip(cols, [f1, f2, ens, cell, ens_on, cell_on]):
        cols[k].append(v)
    diff = f"{100 * (ens['accuracy'] - cell['accuracy']):+.1f}" if ens and cell else "-"
    print(f"| {s} | {fig(f1)} | {fig(f2)} | {fig(ens)}, F1@10 {ens['f1@10']:.3f} | {fig(cell)} "
          f"| {diff} | {fig(ens_on)} | {fig(cell_on)} |" if ens else f"| {s} | - |")
diffs = [100 * (e["accuracy"] - c["accuracy"]) for e, c in zip(cols["ens"], cols["cell"]) if e and c]
print(f"| mean ± std | {mean_std(cols['f1'])} | {mean_std(cols['f2'])} | {mean_std(cols['ens'], bold=True)} "
      f"| {mean_std(cols['cell'])} | {np.mean(diffs):+.1f} | {mean_std(cols['ens_on'])} "
      f"| {mean_std(cols['cell_on'])} |")
print()
print("At the same embedding work (two seeds' four half-set embeddings cost two full-set ones):")
print()
print("| seeds | cross-fit, half-set members | control, full-set members | "
      "cross-fit, online causal | control, online causal |")
print("|---|---|---|---|---|")
for pair in ["01", "23", "0123"]:
    print(f"| {'+'.join(pair)} ({2 * len(pair)} vs {len(pair)}) | {fig(load('seeds', f'ens-K2-s{pair}-all.json'))} "
          f"| {fig(load('control', f'ens-{pair}.json'))} "
          f"| {fig(load('seeds', f'ens-K2-s{pair}-all-online.json'))} "
          f"| {fig(load('control', f'ens-{pair}-online.json'))} |")
print()
print("Two biLSTMs per embedding (bilstms.sh: a second `seqmodel --seed S+10` on each), 1x the embedding work:")
print()
print("| seed | cross-fit: 2 embeddings x 1 biLSTM | 2 embeddings x 2 biLSTMs | "
      "control: 1 embedding x 1 biLSTM | 1 embedding x 2 biLSTMs |")
print("|---|---|---|---|---|")
b2 = {k: [] for k in ["ens", "ens_b2", "cell", "cell_b2"]}
for s in seeds:
    row = [load("K2", f"seed{s}", "ens-all.json"), load("K2", f"seed{s}", "ens-all-b2.json"),
           load("control", f"rnn-{s}.json"), load("control", f"ens-{s}-b2.json")]
    if row[1] is None:
        continue
    for k, v in zip(b2, row):
        b2[k].append(v)
    print(f"| {s} | " + " | ".join(fig(v) for v in row) + " |")
print("| mean ± std | " + " | ".join(mean_std(b2[k], bold=k == "ens_b2") for k in b2) + " |")
print()
print("The product (product.sh: `m2v train --crossfit 2`'s members, the segmenter stage's recipe; "
      "`m2v predict --model ENSEMBLE`):")
print()
print("| seed | member fold-1 (offline / online causal) | member fold-2 | "
      "ensemble, offline | ensemble, online causal |")
print("|---|---|---|---|---|")
pr = {k: [] for k in ["off", "on"]}
for s in seeds:
    off, on = load("product", f"pred-{s}-offline.json"), load("product", f"pred-{s}-online.json")
    if off is None:
        continue
    seg = [load("product", f"seed{s}", f"fold-{k}", "segmenter.json") for k in (1, 2)]
    pr["off"].append(off)
    pr["on"].append(on)
    m = [f"{g['test_accuracy']:.3f} / {g['test_accuracy_online_causal']:.3f}" if g else "-" for g in seg]
    print(f"| {s} | {m[0]} | {m[1]} | {fig(off)}, F1@10 {off['f1@10']:.3f} | {fig(on)} |")
print(f"| mean ± std | | | {mean_std(pr['off'], bold=True)} | {mean_std(pr['on'])} |")
