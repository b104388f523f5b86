#!/bin/bash
# Self-training at 1 and 8 labelled trials, seeds 0-3 (issue 24, session 20)
export M2V_HOME=/work/main
B=/tmp/m2v-sci
. "$(dirname "$0")/semi-round.sh"
R=/work/runs/semi
for S in 0 1 2 3; do for L in 1 8; do
  D=$R/l${L}s$S
  if [ ! -f $D/segmenter.json ]; then
    $B train --root /work/syn2 --out $D --quick --epochs 2 --labelled $L --seed $S --steps-per-epoch 158 --stage embed || exit 1
    $B train --root /work/syn2 --out $D --quick --epochs 2 --labelled $L --seed $S --steps-per-epoch 158 --stage segmenter || exit 1
  fi
  semi_round $D || exit 1
  echo "DONE l$L s$S $(date)"
done; done
