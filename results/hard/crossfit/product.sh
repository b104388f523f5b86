#!/usr/bin/env bash
# Issue 24: the cross-fitted recipe as the product runs it, `m2v train --crossfit 2`
# (members fold-1, fold-2 in one ensemble directory, each its whole `m2v train`
# pipeline: embedding outside its fold, then `--stage segmenter` under the config's
# [segmenter] recipe, the one the shipped model has) and `m2v predict --model ENSEMBLE`
# (the members' probabilities averaged), on the 24-epoch cell's config, for SEEDS.
#
# The embeddings are not retrained here: `m2v train --crossfit 2` member k trains the
# same embedding as folds.sh K=2 did for the fold holding the other trial numbers
# (member fold-1, outside 001/003/005, is folds.sh's fold2; fold-2 is its fold1): the
# same trials in the same order, the same seed, bit for bit (CHECK=1 shows it: one
# epoch of `m2v train --crossfit 2` against folds.sh's first line of metrics.jsonl).
# So each member starts from a copy of that embedding stage, its model.toml saying what
# `m2v train --crossfit 2` would have written (the root, every training trial as trained
# and labelled, data.crossfit = "k/2"), and runs the later stages as `m2v train` would.
# The pose stage is left out (--no-pose): it does not touch the labels.
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}; W=${W:-/work/runs/crossfit}
E=${E:-/work/runs/ep24}; CFG=${CFG:-$E/cells/m2v/seed0/model/config.toml}
C=${C:-$HOME/.cache/motion2vec/frames/syn2-c511af8d8a066dc4}
here=$(cd "$(dirname "$0")" && pwd)
py=${PY:-$HOME/.cache/motion2vec/venv-py/bin/python}
# shellcheck source=score.sh
. "$here/score.sh"
if [ "${CHECK:-0}" = 1 ]; then
  d=$W/product/check-seed0
  [ -d "$d" ] || "$B" train --root "$R" --out "$d" --config "$CFG" --seed 0 --cache "$C" --crossfit 2 --stop-after-epochs 1 2>&1 | grep -v "^\[" | tail -3
  for k in 1 2; do
    j=$((3 - k))
    echo "member fold-$k, epoch 1:  $(head -1 "$d/fold-$k/metrics.jsonl")"
    echo "folds.sh fold$j, epoch 1: $(head -1 "$W/K2/seed0/fold$j/model/metrics.jsonl")"
  done
  exit 0
fi
full=$E/cells/m2v/seed0/model/model.toml # every training trial, trained and labelled
for s in ${SEEDS:-0 1 2 3}; do
  ens=$W/product/seed$s
  mkdir -p "$ens"
  for k in 1 2; do
    m=$ens/fold-$k; src=$W/K2/seed$s/fold$((3 - k))/model
    if [ ! -f "$m/segmenter.json" ]; then
      rm -rf "$m"; mkdir -p "$m"
      cp "$src"/{model.toml,embed.safetensors,embed_eval.json,metrics.jsonl} "$m/"
      sed "s|^crossfit = .*||; s|^\[data\]$|[data]\ncrossfit = \"$k/2\"|" "$CFG" > "$m/config.toml"
      "$py" - "$m/model.toml" "$full" "$R" "$k/2" <<'EOF'
import re, sys
path, full, root, fold = sys.argv[1:]
text, ref = open(path).read(), open(full).read()
for key in ("train_trials", "labelled_trials"):
    line = re.search(rf"^{key} = .*$", ref, re.M).group(0)
    text = re.sub(rf"^{key} = .*$", lambda _: line, text, count=1, flags=re.M)
text = re.sub(r'^root = .*$', lambda _: f'root = "{root}"', text, count=1, flags=re.M)
text = text.replace("[training.config.data]\n", f'[training.config.data]\ncrossfit = "{fold}"\n', 1)
open(path, "w").write(text)
EOF
      "$B" train --root "$R" --out "$m" --config "$m/config.toml" --cache "$C" --stage segmenter 2>&1 | tail -1
    fi
  done
  [ -f "$ens/ensemble.toml" ] || printf 'format = 1\nkind = "crossfit"\nmembers = ["fold-1", "fold-2"]\n' > "$ens/ensemble.toml"
  for v in offline online; do
    p=$W/product/pred-$s-$v; flags=(--policy "$v"); [ "$v" = online ] && flags+=(--look-ahead 0)
    [ -d "$p" ] || "$B" predict --model "$ens" --root "$R" --out "$p" --cache "$C" --no-pose "${flags[@]}" | tail -1
    echo "m2v train --crossfit 2, seed $s, $v${flags[2]:+ causal}: $(score "$p")"
  done
done
