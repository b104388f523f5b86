# Sourced by the run scripts here: one self-training round on a copy of a base model.
# semi_round D: D-st1-all-c09 = D with its [semi] table replaced by the recipe below,
# then `m2v train --stage semi` in it (skipped when its semi.json exists). Needs $B.
semi_round() {
  local D=$1 E=$1-st1-all-c09
  [ -f $E/semi.json ] && return 0
  rm -rf $E; cp -r $D $E
  awk '/^\[semi\]/{skip=1; next} /^\[/{skip=0} !skip' $D/config.toml > $E/semi-config.toml
  printf '\n[semi]\nmax_rounds = 1\nepochs = 0\nsegmenter_pseudo = true\ntop_k = 1000000\nmin_confidence = 0.9\n' >> $E/semi-config.toml
  $B train --root /work/syn2 --out $E --config $E/semi-config.toml --stage semi
}
