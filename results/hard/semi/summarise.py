#!/usr/bin/env python3
"""Semi-supervised against supervised-only at 1, 4 and 8 labelled trials (issue 24).

Reads the per-seed files beside this script (l{L}-seed{S}-supervised-segmenter.json: the
biLSTM on the L labelled trials alone; l{L}-seed{S}-st1-all-c09-semi.json: one round of
self-training of the biLSTM on pseudo-labels over a 0.9 probability floor) and writes
semi_fraction.{json,md,png} beside them: per share, mean and sample standard deviation
over seeds, offline and online causal (look-ahead 0). At 1 labelled trial it also reads
the M2V-T runs (l1-seed{S}-m2vt-*: the embedding trained on the labelled trial's triplets
and, on the other half of each batch, svTCN's time-contrastive triplets of all 31 training
videos, so the unlabelled videos shape the embedding too), with and without the round.

    ~/.cache/motion2vec/venv-py/bin/python results/hard/semi/summarise.py
"""
import json
import re
import statistics
import sys
from pathlib import Path

here = Path(__file__).resolve().parent


def load(p):
    return json.loads(p.read_text())


def spread(xs):
    return {
        "mean": statistics.mean(xs),
        "std": statistics.stdev(xs) if len(xs) > 1 else 0.0,
        "per_seed": xs,
    }


shares = {}
for p in sorted(here.glob("l*-seed*-st1-all-c09-semi.json")):
    m = re.fullmatch(r"l(\d+)-seed(\d+)-st1-all-c09-semi\.json", p.name)
    if not m:
        continue
    labelled, seed = int(m[1]), int(m[2])
    sup = load(here / f"l{labelled}-seed{seed}-supervised-segmenter.json")
    semi = load(p)
    if abs(sup["test_accuracy"] - semi["supervised_test_accuracy"]) > 1e-9:
        sys.exit(f"{p.name}: its supervised figure is not the segmenter's")
    shares.setdefault(labelled, []).append(
        {
            "seed": seed,
            "supervised": sup["test_accuracy"],
            "semi": semi["final_test_accuracy"],
            "supervised_online_causal": sup["test_accuracy_online_causal"],
            "semi_online_causal": semi.get("final_test_accuracy_online_causal"),
            "pseudo_agreement": semi["rounds"][0]["pseudo_agreement"],
            "kept_frames": semi["rounds"][0]["kept_frames"],
            "kept_agreement": semi["rounds"][0]["kept_agreement"],
        }
    )

m2vt = []
for p in sorted(here.glob("l1-seed*-m2vt-st1-all-c09-semi.json")):
    seed = int(re.fullmatch(r"l1-seed(\d+)-m2vt-st1-all-c09-semi\.json", p.name)[1])
    base = load(here / f"l1-seed{seed}-m2vt-supervised-segmenter.json")
    semi = load(p)
    if abs(base["test_accuracy"] - semi["supervised_test_accuracy"]) > 1e-9:
        sys.exit(f"{p.name}: its first figure is not the segmenter's")
    m2vt.append(
        {
            "seed": seed,
            "embedding_1nn": load(here / f"l1-seed{seed}-m2vt-embed_eval.json")["knn1_accuracy"],
            "before_round": base["test_accuracy"],
            "after_round": semi["final_test_accuracy"],
            "before_round_online_causal": base["test_accuracy_online_causal"],
            "after_round_online_causal": semi["final_test_accuracy_online_causal"],
            "pseudo_agreement": semi["rounds"][0]["pseudo_agreement"],
            "kept_frames": semi["rounds"][0]["kept_frames"],
            "kept_agreement": semi["rounds"][0]["kept_agreement"],
        }
    )

out = {"recipe": "[semi] max_rounds = 1, epochs = 0, segmenter_pseudo = true, "
       "top_k = 1000000, min_confidence = 0.9", "shares": {}}
md = [
    "| labelled trials | seeds | supervised | semi-supervised | change (points) | seeds up "
    "| online causal, supervised -> semi |",
    "|---|---|---|---|---|---|---|",
]
for labelled in sorted(shares):
    rows = sorted(shares[labelled], key=lambda r: r["seed"])
    sup = [r["supervised"] for r in rows]
    semi = [r["semi"] for r in rows]
    gain = [100 * (b - a) for a, b in zip(sup, semi)]
    on = [(r["supervised_online_causal"], r["semi_online_causal"]) for r in rows]
    on = [x for x in on if x[1] is not None]
    s = {
        "seeds": [r["seed"] for r in rows],
        "supervised": spread(sup),
        "semi": spread(semi),
        "change_points": spread(gain),
        "seeds_up": sum(g > 0 for g in gain),
        "online_causal_seeds": [r["seed"] for r in rows if r["semi_online_causal"] is not None],
        "rows": rows,
    }
    if on:
        s["supervised_online_causal"] = spread([a for a, _ in on])
        s["semi_online_causal"] = spread([b for _, b in on])
    out["shares"][str(labelled)] = s
    online = (
        f"{s['supervised_online_causal']['mean']:.3f} -> {s['semi_online_causal']['mean']:.3f}"
        f" ({len(on)} of {len(rows)} seeds)" if on else "-"
    )
    md.append(
        f"| {labelled} | {len(rows)} | {s['supervised']['mean']:.3f} ± {s['supervised']['std']:.3f} "
        f"| {s['semi']['mean']:.3f} ± {s['semi']['std']:.3f} "
        f"| {s['change_points']['mean']:+.1f} ± {s['change_points']['std']:.1f} "
        f"| {s['seeds_up']} of {len(rows)} | {online} |"
    )

if m2vt:
    sup1 = {r["seed"]: r for r in shares.get(1, [])}
    paired = [r for r in m2vt if r["seed"] in sup1]
    seeds = [r["seed"] for r in paired]
    sup = [sup1[k]["supervised"] for k in seeds]
    before = [r["before_round"] for r in paired]
    after = [r["after_round"] for r in paired]
    m = {
        "loss": "m2v-t (triplet on the labelled trial + svTCN on all 31 training videos)",
        "seeds": seeds,
        "supervised_triplet": spread(sup),
        "m2vt_before_round": spread(before),
        "m2vt_after_round": spread(after),
        "change_points_vs_supervised": spread([100 * (b - a) for a, b in zip(sup, after)]),
        "seeds_up_vs_supervised": sum(b > a for a, b in zip(sup, after)),
        "supervised_online_causal": spread([sup1[k]["supervised_online_causal"] for k in seeds]),
        "m2vt_after_round_online_causal": spread([r["after_round_online_causal"] for r in paired]),
        "rows": paired,
    }
    out["m2vt_1"] = m
    md += [
        "",
        "| 1 labelled trial | seeds | supervised (triplet) | M2V-T embedding | ... + one round "
        "| change vs supervised (points) | seeds up | online causal, supervised -> M2V-T + round |",
        "|---|---|---|---|---|---|---|---|",
        f"| | {len(seeds)} | {m['supervised_triplet']['mean']:.3f} ± {m['supervised_triplet']['std']:.3f} "
        f"| {m['m2vt_before_round']['mean']:.3f} ± {m['m2vt_before_round']['std']:.3f} "
        f"| {m['m2vt_after_round']['mean']:.3f} ± {m['m2vt_after_round']['std']:.3f} "
        f"| {m['change_points_vs_supervised']['mean']:+.1f} ± {m['change_points_vs_supervised']['std']:.1f} "
        f"| {m['seeds_up_vs_supervised']} of {len(seeds)} "
        f"| {m['supervised_online_causal']['mean']:.3f} -> {m['m2vt_after_round_online_causal']['mean']:.3f} |",
    ]

(here / "semi_fraction.json").write_text(json.dumps(out, indent=2) + "\n")
(here / "semi_fraction.md").write_text("\n".join(md) + "\n")
print("\n".join(md))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

xs = sorted(shares)
fig, ax = plt.subplots(figsize=(5.5, 4))
for key, label, off in [("supervised", "supervised only (triplet-rnn)", -0.08),
                        ("semi", "one round of self-training (triplet-rnn-ss)", 0.08)]:
    ms = [out["shares"][str(x)][key]["mean"] for x in xs]
    sd = [out["shares"][str(x)][key]["std"] for x in xs]
    ax.errorbar([x + off for x in xs], ms, yerr=sd, marker="o", capsize=4, label=label)
    for x in xs:
        ax.scatter([x + off] * len(out["shares"][str(x)][key]["per_seed"]),
                   out["shares"][str(x)][key]["per_seed"], s=8, alpha=0.4, color="grey")
if m2vt:
    mm = out["m2vt_1"]["m2vt_after_round"]
    ax.errorbar([1.0], [mm["mean"]], yerr=[mm["std"]], marker="s", capsize=4, color="C2",
                label="M2V-T embedding (unlabelled videos) + self-training")
    ax.scatter([1.0] * len(mm["per_seed"]), mm["per_seed"], s=8, alpha=0.4, color="grey")
ax.set_xscale("log", base=2)
ax.set_xticks(xs, [str(x) for x in xs])
ax.set_xlabel("labelled training trials (of 31)")
ax.set_ylabel("test frame accuracy (offline, fused)")
ax.set_title("Semi-supervised vs supervised, harder set (mean ± std over seeds)")
ax.title.set_fontsize(9)
ax.legend(fontsize=8, loc="lower right")
ax.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(here / "semi_fraction.png", dpi=120)
