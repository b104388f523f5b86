#!/usr/bin/env python3
"""Expected edit scores and F1@{10,25,50} counts for `crates/eval/tests/ms_tcn.rs`,
from a port of MS-TCN's eval.py (yabufarha/ms-tcn, eval.py at commit
5b046e96736616d2560b8fd9f7d67ad9a778c1ea: get_labels_start_end_time, levenstein,
edit_score, f_score), kept line for line, with bg_class empty (IDLE is a class like any
other), on random label sequences with segment structure.

`f1@k` is today's eval.py: the last segment ends at `i + 1` (upstream PR #28,
2020-07-29). `f1_2019@k` is the eval.py first published in 2019, whose only difference
is `ends.append(i)` for the last segment (`m2v eval --f1-2019`). Nothing is fetched.

Run: python3 crates/eval/tests/golden/make_ms_tcn_expected.py > crates/eval/tests/golden/ms_tcn_expected.json
"""
import json
import random

import numpy as np


def get_labels_start_end_time(frame_wise_labels, bg_class=(), published_2019=False):
    labels = []
    starts = []
    ends = []
    last_label = frame_wise_labels[0]
    if frame_wise_labels[0] not in bg_class:
        labels.append(frame_wise_labels[0])
        starts.append(0)
    for i in range(len(frame_wise_labels)):
        if frame_wise_labels[i] != last_label:
            if frame_wise_labels[i] not in bg_class:
                labels.append(frame_wise_labels[i])
                starts.append(i)
            if last_label not in bg_class:
                ends.append(i)
            last_label = frame_wise_labels[i]
    if last_label not in bg_class:
        if published_2019:
            ends.append(i)  # the 2019 line
        else:
            ends.append(i + 1)  # today's line (PR #28)
    return labels, starts, ends


def levenstein(p, y, norm=False):
    m_row = len(p)
    n_col = len(y)
    D = np.zeros([m_row + 1, n_col + 1], np.float64)
    for i in range(m_row + 1):
        D[i, 0] = i
    for i in range(n_col + 1):
        D[0, i] = i
    for j in range(1, n_col + 1):
        for i in range(1, m_row + 1):
            if y[j - 1] == p[i - 1]:
                D[i, j] = D[i - 1, j - 1]
            else:
                D[i, j] = min(D[i - 1, j] + 1, D[i, j - 1] + 1, D[i - 1, j - 1] + 1)
    if norm:
        score = (1 - D[-1, -1] / max(m_row, n_col)) * 100
    else:
        score = D[-1, -1]
    return score


def edit_score(recognized, ground_truth, norm=True, bg_class=()):
    P, _, _ = get_labels_start_end_time(recognized, bg_class)
    Y, _, _ = get_labels_start_end_time(ground_truth, bg_class)
    return levenstein(P, Y, norm)


def f_score(recognized, ground_truth, overlap, bg_class=(), published_2019=False):
    p_label, p_start, p_end = get_labels_start_end_time(recognized, bg_class, published_2019)
    y_label, y_start, y_end = get_labels_start_end_time(ground_truth, bg_class, published_2019)
    tp = 0
    fp = 0
    hits = np.zeros(len(y_label))
    for j in range(len(p_label)):
        intersection = np.minimum(p_end[j], y_end) - np.maximum(p_start[j], y_start)
        union = np.maximum(p_end[j], y_end) - np.minimum(p_start[j], y_start)
        with np.errstate(invalid="ignore", divide="ignore"):
            IoU = (1.0 * intersection / union) * ([p_label[j] == y_label[x] for x in range(len(y_label))])
        idx = np.array(IoU).argmax()
        if IoU[idx] >= overlap and not hits[idx]:
            tp += 1
            hits[idx] = 1
        else:
            fp += 1
    fn = len(y_label) - sum(hits)
    return float(tp), float(fp), float(fn)


def sequence(rng, n, classes, mean_run):
    out = []
    while len(out) < n:
        out += [rng.randrange(classes)] * max(1, int(rng.expovariate(1 / mean_run)))
    return out[:n]


def main():
    rng = random.Random(10)
    cases = []
    for k in range(60):
        n = rng.randrange(2, 120)
        classes = rng.choice([2, 3, 5, 11])
        truth = sequence(rng, n, classes, rng.choice([2, 5, 12]))
        if k % 3 == 0:  # a noisy copy of the truth
            pred = [t if rng.random() > 0.15 else rng.randrange(classes) for t in truth]
        else:
            pred = sequence(rng, n, classes, rng.choice([1, 4, 10]))
        case = {"truth": truth, "pred": pred, "edit": edit_score(pred, truth)}
        for o in (0.1, 0.25, 0.5):
            case[f"f1@{int(o * 100)}"] = f_score(pred, truth, o)
            case[f"f1_2019@{int(o * 100)}"] = f_score(pred, truth, o, published_2019=True)
        cases.append(case)
    print(json.dumps(cases))


if __name__ == "__main__":
    main()
