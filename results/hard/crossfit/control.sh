#!/usr/bin/env bash
# Issue 24, the control of folds.sh: an ensemble of biLSTMs on several embeddings each
# trained on all 31 training trials (the 24-epoch Table I cell's, one per seed, in
# /work/runs/ep24), so twice folds.sh K=2's embedding work for two members. Each member is
# `m2v seqmodel --kind rnn --seed S` on seed S's embedding (Table I's recipe: it reproduces
# the cell's labels), now with probabilities; ../ensemble/ensemble.py averages them.
# ONLINE=1 adds the online causal members (`--rnn-causal-weight 1 --policy online`, as
# ../online.sh, now with probabilities: rnn-S-online) and their ensembles (ens-PAIR-online).
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}; E=${E:-/work/runs/ep24}; W=${W:-/work/runs/crossfit/control}
here=$(cd "$(dirname "$0")" && pwd)
py=${PY:-$HOME/.cache/motion2vec/venv-py/bin/python}
mkdir -p "$W"
# shellcheck source=score.sh
. "$here/score.sh"
variants=(""); [ "${ONLINE:-0}" = 1 ] && variants+=(-online)
for s in ${SEEDS:-0 1 2 3}; do
  for v in "${variants[@]}"; do
    p=$W/rnn-$s$v
    [ -d "$p" ] || "$B" seqmodel --kind rnn --embed "$E/cells/m2v/seed$s/embed" --root "$R" --out "$p" ${v:+--rnn-causal-weight 1 --policy online} --seed $s 2>&1 | tail -1 >&2
    echo "full-set embedding seed $s${v:+, online causal}: $(score "$p")"
  done
done
for pair in ${PAIRS:-01 23 0123}; do
  for v in "${variants[@]}"; do
    ens=$W/ens-$pair$v
    # shellcheck disable=SC2046 # the members' paths, one word each
    [ -d "$ens" ] || "$py" "$here/../ensemble/ensemble.py" "$ens" $(echo "$pair" | sed "s|.|$W/rnn-&$v |g")
    echo "ensemble of full-set embeddings $pair${v:+, online causal}: $(score "$ens")"
  done
done
