# Issue 24: the online causal figure of a Table I M2V cell's embeddings, one per seed
# (`seqmodel --policy online --rnn-causal-weight 1`, then `m2v eval`). W is the OUT of the
# table1 run (RESULTS.md: /work/runs/ep12 for the 12-epoch cell, /work/runs/ep24 for the
# 24-epoch one), B the m2v binary, R the generated set; each seed writes online-w1-S.json.
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}
cd "${W:?the OUT of the table1 run}"
for s in ${SEEDS:-0 1 2 3}; do
  [ -d online-w1-$s ] || "$B" seqmodel --kind rnn --embed cells/m2v/seed$s/embed --root "$R" --out online-w1-$s --rnn-causal-weight 1 --policy online --seed $s 2>&1 | tail -1
  echo "seed $s $("$B" eval --pred online-w1-$s --root "$R" --json online-w1-$s.json | sed -n 1p)"
done
