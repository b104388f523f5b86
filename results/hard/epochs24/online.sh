# Issue 24: the online causal figure of the 24-epoch M2V cell's four embeddings, as
# results/hard/epochs12/online.sh does for the 12-epoch cell. W is the OUT of the
# 24-epoch table1 run (RESULTS.md), B the m2v binary, R the generated set.
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}
cd "${W:-/work/runs/ep24}"
for s in ${SEEDS:-0 1 2 3}; do
  [ -d online-w1-$s ] || "$B" seqmodel --kind rnn --embed cells/m2v/seed$s/embed --root "$R" --out online-w1-$s --rnn-causal-weight 1 --policy online --seed $s 2>&1 | tail -1
  echo "seed $s $("$B" eval --pred online-w1-$s --root "$R" --json online-w1-$s.json | sed -n 1p)"
done
