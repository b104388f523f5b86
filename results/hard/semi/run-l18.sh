#!/bin/bash
# Self-training at 1 and 8 labelled trials, seeds 0-3 (issue 24, session 20)
export M2V_HOME=/work/main
B=/tmp/m2v-sci
R=/work/runs/semi
for S in 0 1 2 3; do for L in 1 8; do
  D=$R/l${L}s$S
  if [ ! -f $D/segmenter.json ]; then
    $B train --root /work/syn2 --out $D --quick --epochs 2 --labelled $L --seed $S --steps-per-epoch 158 --stage embed || exit 1
    $B train --root /work/syn2 --out $D --quick --epochs 2 --labelled $L --seed $S --steps-per-epoch 158 --stage segmenter || exit 1
  fi
  E=$D-st1-all-c09
  if [ ! -f $E/semi.json ]; then
    rm -rf $E; cp -r $D $E
    awk '/^\[semi\]/{skip=1; next} /^\[/{skip=0} !skip' $D/config.toml > $E/semi-config.toml
    printf '\n[semi]\nmax_rounds = 1\nepochs = 0\nsegmenter_pseudo = true\ntop_k = 1000000\nmin_confidence = 0.9\n' >> $E/semi-config.toml
    $B train --root /work/syn2 --out $E --config $E/semi-config.toml --stage semi || exit 1
  fi
  echo "DONE l$L s$S $(date)"
done; done
