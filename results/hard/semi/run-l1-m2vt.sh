#!/bin/bash
# issue 24: 1 labelled trial, embedding by M2V-T (triplet on the labelled trial + svTCN on all 31)
export M2V_HOME=/work/main
B=/tmp/m2v-sci
. "$(dirname "$0")/semi-round.sh"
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
  semi_round $D || exit 1
  echo "DONE l1 s$S $(date)"
done
