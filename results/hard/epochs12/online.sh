# Issue 24: the online causal figure of the 12-epoch M2V cell's four embeddings; paths are this machine's.
set -e
cd ${W:-/work/runs/ep12}   # the OUT of the 12-epoch table1 run (RESULTS.md)
for s in 0 1 2 3; do
  [ -d online-w1-$s ] || /tmp/m2v-sci seqmodel --kind rnn --embed cells/m2v/seed$s/embed --root /work/syn2 --out online-w1-$s --rnn-causal-weight 1 --policy online --seed $s 2>&1 | tail -1
  /tmp/m2v-sci eval --pred online-w1-$s --root /work/syn2 --json online-w1-$s.json | sed -n 1p
done
