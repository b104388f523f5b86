#!/bin/bash
# issue 24: 1 labelled trial, embedding by M2V-T (triplet on the labelled trial + svTCN on all 31)
export M2V_HOME=/work/main
B=/tmp/m2v-sci
R=/work/runs/m2vt
for S in 1 2 3 0; do
  D=$R/l1s$S
  if [ ! -f $D/segmenter.json ]; then
    mkdir -p $R/cfg
    sed -e 's/^kind = "triplet"/kind = "m2v-t"/' -e "s/^seed = [0-9]*/seed = $S/" /work/runs/semi/l1s1/config.toml > $R/cfg/l1s$S.toml
    rm -rf $D
    $B train --root /work/syn2 --out $D --config $R/cfg/l1s$S.toml --stage embed || exit 1
    $B train --root /work/syn2 --out $D --config $R/cfg/l1s$S.toml --stage segmenter || exit 1
  fi
  E=$D-st1-all-c09
  if [ ! -f $E/semi.json ]; then
    rm -rf $E; cp -r $D $E
    awk '/^\[semi\]/{skip=1; next} /^\[/{skip=0} !skip' $D/config.toml > $E/semi-config.toml
    printf '\n[semi]\nmax_rounds = 1\nepochs = 0\nsegmenter_pseudo = true\ntop_k = 1000000\nmin_confidence = 0.9\n' >> $E/semi-config.toml
    $B train --root /work/syn2 --out $E --config $E/semi-config.toml --stage semi || exit 1
  fi
  echo "DONE l1 s$S $(date)"
done
