#!/usr/bin/env bash
# Issue 24: the shipped model's embedding at 3 fps and at 15 fps (a copy of the model
# whose model.toml says fps = 15.0; the network does not depend on the rate), the 15 fps
# rows averaged into each 3 fps frame (pool.py), then the library's biLSTM recipe with
# the causal weight (`m2v seqmodel --kind rnn --rnn-causal-weight 1`), seeds 0 and 1, on
# both; `m2v eval` scores them (scores.json). Paths are this machine's.
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}; W=${W:-/work/runs/fps}
here=$(cd "$(dirname "$0")" && pwd); repo=$(cd "$here/../../.." && pwd)
py=${PY:-$HOME/.cache/motion2vec/venv-py/bin/python}
mkdir -p "$W"; cd "$W"
[ -d m15 ] || { cp -r "$repo/models/suturing-quick" m15; sed -i 's/^fps = 3.0$/fps = 15.0/' m15/model.toml; }
[ -d emb3 ] || "$B" embed --model "$repo/models/suturing-quick" --root "$R" --trials all --out emb3
[ -d emb15 ] || "$B" embed --model m15 --root "$R" --trials all --out emb15
[ -d emb3p ] || "$py" "$here/pool.py" emb3 emb15 emb3p
for s in 0 1; do for e in emb3 emb3p; do
  [ -d "off-$e-$s" ] || "$B" seqmodel --kind rnn --embed "$e" --root "$R" --out "off-$e-$s" --rnn-causal-weight 1 --seed "$s"
  "$B" eval --pred "off-$e-$s" --root "$R" --json "off-$e-$s.json" | sed -n 1p
done; done
