#!/usr/bin/env python3
"""The shipped model on colour-shifted copies of its test trials (issue 46's benchmark row).

For each shift (white balance warmer and cooler, dimmer and brighter light, paler colour,
and the greyer-bluer cast of the trial that collapsed on a fresh draw), ffmpeg re-encodes
the test trials' videos of ROOT through that filter into OUT/<shift>/ (the other files of
the JIGSAWS layout linked, not copied); the "none" copy goes through the same re-encoding
with no filter, so that only the shift differs. Then `m2v predict --trials test` and
`m2v eval --bootstrap` score each copy, and the table gives each shift's accuracy with
its 95 % interval, its paired difference against "none" (the same trials resampled), and
its worst trial. The shift is applied by ffmpeg, not by our code.

    scripts/bench_colour_shift.py --model models/suturing-quick --root /work/syn --out /tmp/shift

Writes OUT/colour_shift.json and prints a markdown table on stdout (progress on stderr).
"""

import argparse
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

# name -> ffmpeg filter (None: the same re-encoding with no filter)
SHIFTS = {
    "none": None,
    "warm (R x1.12, B x0.88)": "colorchannelmixer=rr=1.12:gg=1.0:bb=0.88",
    "cool (R x0.88, B x1.12)": "colorchannelmixer=rr=0.88:gg=1.0:bb=1.12",
    "dim (x0.75)": "colorchannelmixer=rr=0.75:gg=0.75:bb=0.75",
    "bright (x1.25)": "colorchannelmixer=rr=1.25:gg=1.25:bb=1.25",
    "pale (saturation x0.6)": "eq=saturation=0.6",
    "grey-blue (saturation x0.7, R x0.9, B x1.1)": "eq=saturation=0.7,colorchannelmixer=rr=0.9:bb=1.1",
}


def say(msg: str) -> None:
    print(f"[colour-shift] {msg}", file=sys.stderr, flush=True)


def run(cmd, **kw) -> str:
    p = subprocess.run([str(c) for c in cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       text=True, **kw)
    if p.returncode != 0:
        sys.exit(f"`{' '.join(map(str, cmd))}` failed (exit {p.returncode}):\n{p.stderr}")
    return p.stdout


def shifted_root(root: Path, out: Path, test: list, vf) -> None:
    """OUT: ROOT's layout, links everywhere but the test trials' videos, re-encoded."""
    for top in root.iterdir():
        if top.name != "Suturing":
            (out / top.name).symlink_to(top.resolve())
    src = root / "Suturing"
    dst = out / "Suturing"
    dst.mkdir(parents=True)
    for entry in src.iterdir():
        if entry.name != "video":
            (dst / entry.name).symlink_to(entry.resolve())
    (dst / "video").mkdir()
    for video in sorted((src / "video").iterdir()):
        target = dst / "video" / video.name
        if not any(video.name.startswith(t + "_") for t in test):
            target.symlink_to(video.resolve())
            continue
        # lossless-enough MJPEG at the source size and rate; the same for every copy
        cmd = ["ffmpeg", "-nostdin", "-loglevel", "error", "-i", video]
        if vf:
            cmd += ["-vf", vf]
        cmd += ["-c:v", "mjpeg", "-q:v", "2", "-an", target]
        run(cmd)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, type=Path)
    ap.add_argument("--root", required=True, type=Path, help="a JIGSAWS-layout root")
    ap.add_argument("--out", required=True, type=Path, help="a new directory")
    ap.add_argument("--m2v", default=os.environ.get("M2V_BIN", "target/debug/m2v"))
    ap.add_argument("--policy", default="online", help="m2v predict --policy (default online)")
    ap.add_argument("--bootstrap", type=int, default=2000)
    args = ap.parse_args()
    if args.out.exists():
        sys.exit(f"{args.out} exists: name a new directory (nothing is overwritten)")
    model = tomllib.loads((args.model / "model.toml").read_text())
    test = model["training"]["test_trials"]
    args.out.mkdir(parents=True)
    results = {}
    for i, (name, vf) in enumerate(SHIFTS.items()):
        d = args.out / f"shift{i}"
        say(f"{name}: re-encoding {len(test)} test trials' videos into {d}")
        shifted_root(args.root, d / "root", test, vf)
        pred = d / "pred"
        run([args.m2v, "predict", "--model", args.model, "--root", d / "root", "--trials", "test",
             "--policy", args.policy, "--out", pred, "--cache", d / "cache"])
        cmd = [args.m2v, "eval", "--pred", pred, "--root", d / "root", "--json", d / "eval.json",
               "--bootstrap", args.bootstrap, "--seed", "0"]
        if i > 0:
            cmd += ["--baseline", args.out / "shift0" / "pred"]
        run(cmd)
        ev = json.loads((d / "eval.json").read_text())
        worst = min(ev["per_trial"].items(), key=lambda kv: kv[1]["accuracy"])
        results[name] = {
            "filter": vf,
            "accuracy": ev["bootstrap"]["accuracy"],
            "edit": ev["bootstrap"]["edit"],
            "difference_from_none": ev.get("paired_difference", {}).get("accuracy"),
            "worst_trial": {"trial": worst[0], "accuracy": worst[1]["accuracy"]},
            "per_trial": {t: s["accuracy"] for t, s in ev["per_trial"].items()},
        }
        say(f"{name}: accuracy {ev['accuracy']:.3f}, worst {worst[0]} {worst[1]['accuracy']:.3f}")
    summary = {"model": str(args.model), "model_id": model.get("id"), "root": str(args.root),
               "policy": args.policy, "bootstrap": args.bootstrap, "shifts": results}
    (args.out / "colour_shift.json").write_text(json.dumps(summary, indent=2))
    print(f"| shift ({args.policy} policy, {len(test)} test trials) | accuracy [95 % CI] "
          f"| minus none, paired [95 % CI] | worst trial |")
    print("|---|---|---|---|")
    for name, r in results.items():
        a, d = r["accuracy"], r["difference_from_none"]
        diff = "" if d is None else f"{d['value']:+.3f} [{d['lo']:+.3f}, {d['hi']:+.3f}]"
        w = r["worst_trial"]
        print(f"| {name} | {a['value']:.3f} [{a['lo']:.3f}, {a['hi']:.3f}] | {diff} "
              f"| {w['trial']} {w['accuracy']:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
