#!/usr/bin/env python3
"""How often the default generator meets every bound of `m2v data stats` on seeds that no
constant was tuned on (issue 46): the honest rate of the realism claim.

The constants of `m2v_synth::grammar::scatter` were tuned on seeds 2020 and 777 (and
looked at on 1-6); FRESH_SEEDS were drawn afterwards and used for nothing else. For each
seed: `m2v synth --no-video --seed S` (kinematics, transcriptions and splits only, about
2 s) and `m2v data stats --json` (the 38 statistics beside real JIGSAWS Suturing, with
the gradient-boosting classifier through the project's Python). Prints a markdown table
(seed, bounds met, the two classifiers, the statistics out of bounds) and writes
OUT/fresh_seeds.json.

    scripts/realism_fresh_seeds.py --out results/realism [--m2v target/debug/m2v]
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

# drawn once (python -c "import random; print(random.Random(46).sample(range(10**4, 10**5), 8))")
# after the constants were fixed; never used to tune anything
FRESH_SEEDS = [20011, 62428, 15237, 87151, 86926, 39955, 93168, 77596]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--m2v", default=os.environ.get("M2V_BIN", "target/debug/m2v"))
    ap.add_argument("--seeds", type=int, nargs="*", default=FRESH_SEEDS)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    target = args.out / "fresh_seeds.json"
    if target.exists():
        sys.exit(f"{target} exists (nothing is overwritten): move it first")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            root = Path(tmp) / f"k{seed}"
            subprocess.run([args.m2v, "synth", "--out", root, "--seed", str(seed), "--no-video"],
                           check=True, stdout=subprocess.DEVNULL)
            out = subprocess.run([args.m2v, "data", "stats", "--root", root, "--json"],
                                 check=True, stdout=subprocess.PIPE, text=True).stdout
            v = json.loads(out)
            checks = v["checks"]
            bad = [c for c in checks if c["ok"] is not True]
            rows.append({
                "seed": seed,
                "met": len(checks) - len(bad),
                "checks": len(checks),
                "knn1_accuracy": v["stats"].get("knn_accuracy"),
                "gradient_boosting_accuracy": v["stats"].get("gradient_boosting_accuracy"),
                "out_of_bounds": bad,
            })
            print(f"[realism] seed {seed}: {rows[-1]['met']} of {len(checks)} within bounds",
                  file=sys.stderr, flush=True)
    every = sum(1 for r in rows if not r["out_of_bounds"])
    target.write_text(json.dumps({"seeds": rows, "meet_every_bound": every,
                                  "of": len(rows)}, indent=2))
    print(f"{every} of {len(rows)} fresh seeds meet every bound of `m2v data stats`.\n")
    print("| seed | bounds met | 1-NN | gradient boosting | out of bounds |")
    print("|---|---|---|---|---|")
    for r in rows:
        oob = "; ".join(f"{c['name']} {c['ours']:.3f} (real {c['real']:.3f}, {c['bound']})"
                        for c in r["out_of_bounds"]) or "none"
        fmt = lambda x: "-" if x is None else f"{x:.3f}"  # noqa: E731
        print(f"| {r['seed']} | {r['met']} of {r['checks']} | {fmt(r['knn1_accuracy'])} "
              f"| {fmt(r['gradient_boosting_accuracy'])} | {oob} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
