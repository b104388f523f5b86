#!/usr/bin/env bash
# Issue 24: two biLSTMs per embedding, on both sides of the comparison. folds.sh K=2's
# recipe trains one biLSTM (`m2v seqmodel --kind rnn --seed S`) per half-set embedding;
# here each of those embeddings gets a second one (`--seed S+10`, the same trials), and
# `ens-all-b2` averages the four; control.sh's full-set embedding of seed S gets a second
# one likewise (`ens-S-b2`, two biLSTMs). The embedding work stays 1x on each side (a
# biLSTM costs 2-2.5 min here, an embedding 24-47 min). ONLINE=1 does the same for the
# online causal biLSTMs (`--rnn-causal-weight 1 --policy online`). Run after folds.sh
# (K=2, WHICH=all) and control.sh for SEEDS.
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}; E=${E:-/work/runs/ep24}; W=${W:-/work/runs/crossfit}
here=$(cd "$(dirname "$0")" && pwd)
py=${PY:-$HOME/.cache/motion2vec/venv-py/bin/python}
# shellcheck source=score.sh
. "$here/score.sh"
variants=(""); [ "${ONLINE:-0}" = 1 ] && variants+=(-online)
rnn() { # embed dir, out dir, seed, variant
  [ -d "$2" ] || "$B" seqmodel --kind rnn --embed "$1" --root "$R" --out "$2" ${4:+--rnn-causal-weight 1 --policy online} --seed "$3" 2>&1 | tail -1 >&2
}
for s in ${SEEDS:-0 1 2 3}; do
  t=$((s + 10))
  for v in "${variants[@]}"; do
    d=$W/K2/seed$s
    for k in 1 2; do
      rnn "$d/fold$k/embed-all" "$d/fold$k/rnn-all$v-s$t" $t "$v"
      echo "K=2 seed $s fold $k, second biLSTM (seed $t)${v:+, online causal}: $(score "$d/fold$k/rnn-all$v-s$t")"
    done
    ens=$d/ens-all$v-b2
    [ -d "$ens" ] || "$py" "$here/../ensemble/ensemble.py" "$ens" "$d"/fold{1,2}/rnn-all$v "$d"/fold{1,2}/rnn-all$v-s$t
    echo "K=2 seed $s, 2 embeddings x 2 biLSTMs${v:+, online causal}: $(score "$ens")"
    c=$W/control
    rnn "$E/cells/m2v/seed$s/embed" "$c/rnn-$s$v-s$t" $t "$v"
    echo "full-set embedding seed $s, second biLSTM (seed $t)${v:+, online causal}: $(score "$c/rnn-$s$v-s$t")"
    ens=$c/ens-$s$v-b2
    [ -d "$ens" ] || "$py" "$here/../ensemble/ensemble.py" "$ens" "$c/rnn-$s$v" "$c/rnn-$s$v-s$t"
    echo "full-set embedding seed $s, 1 embedding x 2 biLSTMs${v:+, online causal}: $(score "$ens")"
  done
done
