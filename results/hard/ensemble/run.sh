#!/usr/bin/env bash
# Issue 24: does an ensemble of biLSTMs on one embedding buy accuracy?
# The shipped model's embedding, its segmenter (seed 0) and three more trained by
# `m2v train --stage segmenter` on copies whose model.toml records seeds 1-3 (the
# segmenter's seed is the model's training seed); each labels the test trials
# (`m2v predict`, offline and online causal), ensemble.py averages their probabilities.
# Paths are this machine's (see ../semi/README.md).
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}; W=${W:-/work/runs/ens}
here=$(cd "$(dirname "$0")" && pwd); repo=$(cd "$here/../../.." && pwd)
py=${PY:-$HOME/.cache/motion2vec/venv-py/bin/python}
mkdir -p "$W"
for s in ${SEEDS:-0 1 2 3}; do
  d=$W/seed$s
  if [ ! -f "$d/segmenter.done" ]; then
    rm -rf "$d"; cp -r "$repo/models/suturing-quick" "$d"
    if [ "$s" != 0 ]; then
      sed -i "s/^seed = 0$/seed = $s/" "$d/model.toml"
      "$B" train --root "$R" --out "$d" --config "$d/config.toml" --stage segmenter 2>&1 | tail -3
    fi
    touch "$d/segmenter.done"
  fi
  [ -d "$W/pred-off-$s" ] || "$B" predict --model "$d" --root "$R" --out "$W/pred-off-$s" --no-pose | tail -1
  [ -d "$W/pred-on-$s" ] || "$B" predict --model "$d" --root "$R" --out "$W/pred-on-$s" --no-pose --policy online --look-ahead 0 | tail -1
done
cd "$W"
for pol in off on; do
  [ -d "ens-$pol-01" ] || "$py" "$here/ensemble.py" "ens-$pol-01" "pred-$pol-0" "pred-$pol-1"
  [ -d "ens-$pol-0123" ] || "$py" "$here/ensemble.py" "ens-$pol-0123" pred-$pol-{0,1,2,3}
  for d in pred-$pol-{0,1,2,3} ens-$pol-01 ens-$pol-0123; do
    echo "$d $("$B" eval --pred "$d" --root "$R" --json "$d.json" | sed -n 1p)"
  done
done
"$py" "$here/overlap.py" "$R" pred-off-{0,1,2,3}
