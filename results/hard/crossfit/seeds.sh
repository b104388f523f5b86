#!/usr/bin/env bash
# Issue 24: cross-fitted members of several seeds in one ensemble, against control.sh's
# ensembles of full-set embeddings at the same embedding work. Two seeds of folds.sh K=2
# (four half-set embeddings, 24 epochs of ~80 steps each) cost what two full-set
# embeddings (24 epochs of ~158 steps) cost, so `ens-K2-s01` (seeds 0 and 1's four `all`
# biLSTMs) stands beside control.sh's `ens-01`. Offline and online causal (ONLINE=1 in
# folds.sh). Run after folds.sh for the seeds of PAIRS (default "01 23").
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}; W=${W:-/work/runs/crossfit}
here=$(cd "$(dirname "$0")" && pwd)
py=${PY:-$HOME/.cache/motion2vec/venv-py/bin/python}
# shellcheck source=score.sh
. "$here/score.sh"
mkdir -p "$W/seeds"
for pair in ${PAIRS:-01 23}; do
  for which in all all-online; do
    ens=$W/seeds/ens-K2-s$pair-$which
    members=$(echo "$pair" | sed "s|.|$W/K2/seed&/fold1/rnn-$which $W/K2/seed&/fold2/rnn-$which |g")
    # shellcheck disable=SC2086 # the members' paths, one word each
    [ -d "$ens" ] || "$py" "$here/../ensemble/ensemble.py" "$ens" $members
    echo "K=2 seeds $pair, the $(echo $members | wc -w) biLSTMs on $which trials: $(score "$ens")"
  done
done
