#!/bin/bash
# After run-l18.sh: the semi rounds again where the old binary ran them, for semi.json's online causal figures
export M2V_HOME=/work/main
B=/tmp/m2v-sci
R=/work/runs/semi
while pgrep -f run-l18.sh >/dev/null; do sleep 20; done
for D in l1s0 l4s0 l4s1 l4s2 l4s3; do
  E=$R/$D-st1-all-c09-online
  if [ ! -f $E/semi.json ]; then
    rm -rf $E; cp -r $R/$D $E
    awk '/^\[semi\]/{skip=1; next} /^\[/{skip=0} !skip' $R/$D/config.toml > $E/semi-config.toml
    printf '\n[semi]\nmax_rounds = 1\nepochs = 0\nsegmenter_pseudo = true\ntop_k = 1000000\nmin_confidence = 0.9\n' >> $E/semi-config.toml
    $B train --root /work/syn2 --out $E --config $E/semi-config.toml --stage semi || exit 1
  fi
  echo "DONE $D $(date)"
done
