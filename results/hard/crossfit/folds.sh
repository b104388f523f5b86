#!/usr/bin/env bash
# Issue 24: does the biLSTM gain when it trains on embeddings of trials the embedding
# never saw (the gap of ../epochs24/gap.py: training trials' 1-NN ~0.89, test ~0.76)?
# Cross-fitting on the paper split's 31 training trials, folds by trial number:
#   K=2: fold 1 = each surgeon's 002 and 004 (15 trials), fold 2 = 001 and 003 (16);
#   K=4: fold k = each surgeon's 00k (8 trials; 7 in fold 2, H002 being out of the split).
# For each fold k an embedding trains on the other folds' trials only (`m2v train --stage
# embed` with CFG, the 24-epoch Table I cell's config; EPOCHS overrides its epochs) on a
# root of symlinks into R (the frame cache is R's), embeds every trial, and `m2v seqmodel
# --kind rnn` (Table I's recipe, seed S) trains on
#   held:  fold k's trials (unseen by this embedding, as noisy as the test trials'),
#   seen:  the other folds' trials (the ones the embedding trained on, like Table I's cell),
#   all:   both,
# each scoring the same 8 test trials (WHICH picks them, default all three); `ens-held`
# and `ens-all` average the K biLSTMs' probabilities (../ensemble/ensemble.py), each
# member reading its own embedding. ONLINE=1 adds the online causal figure of the `all`
# biLSTMs (`--rnn-causal-weight 1 --policy online`, as results/hard/online.sh) and their
# ensemble `ens-all-online` (a frame's mean of causal posteriors is causal too).
# Run as K=2|4 SEEDS="0 ..." folds.sh; B the m2v binary, R the set, W the work dir.
set -euo pipefail
B=${B:-/tmp/m2v-sci}; R=${R:-/work/syn2}; K=${K:?K=2 or K=4}
W=${W:-/work/runs/crossfit}/K$K${EPOCHS:+-e$EPOCHS}
CFG=${CFG:-/work/runs/ep24/cells/m2v/seed0/model/config.toml}
C=${C:-$HOME/.cache/motion2vec/frames/syn2-c511af8d8a066dc4}
here=$(cd "$(dirname "$0")" && pwd)
py=${PY:-$HOME/.cache/motion2vec/venv-py/bin/python}
case $K in 2) folds=("002 004" "001 003");; 4) folds=(001 002 003 004);; *) echo "K=$K: 2 or 4" >&2; exit 2;; esac
tests=Suturing_B005,Suturing_C005,Suturing_D005,Suturing_E005,Suturing_F005,Suturing_G005,Suturing_H005,Suturing_I005
trials() { # trial numbers -> comma list of those training trials in R
  local out=() n u
  for n in $1; do
    for u in B C D E F G H I; do
      [ -f "$R/Suturing/kinematics/AllGestures/Suturing_$u$n.txt" ] && [ "$u$n" != H002 ] && out+=("Suturing_$u$n")
    done
  done
  (IFS=,; echo "${out[*]}")
}
mkroot() { # dir, comma list -> a root with those trials and the test trials
  local d=$1 t
  [ -d "$d" ] && return
  mkdir -p "$d.tmp/Suturing/video" "$d.tmp/Suturing/transcriptions" "$d.tmp/Suturing/kinematics/AllGestures"
  ln -s "$R/Experimental_setup" "$d.tmp/Experimental_setup"
  for t in $(echo "$2,$tests" | tr , ' '); do
    ln -s "$R/Suturing/video/${t}_capture1.avi" "$R/Suturing/video/${t}_capture2.avi" "$d.tmp/Suturing/video/"
    ln -s "$R/Suturing/transcriptions/$t.txt" "$d.tmp/Suturing/transcriptions/"
    ln -s "$R/Suturing/kinematics/AllGestures/$t.txt" "$d.tmp/Suturing/kinematics/AllGestures/"
    grep "^$t\b" "$R/Suturing/meta_file_Suturing.txt" >> "$d.tmp/Suturing/meta_file_Suturing.txt" || true
  done
  mv "$d.tmp" "$d"
}
# shellcheck source=score.sh
. "$here/score.sh"
cfg=$W/config.toml
mkdir -p "$W"
if [ -n "${EPOCHS:-}" ]; then sed "s/^epochs = .*/epochs = $EPOCHS/" "$CFG" > "$cfg"; else cp "$CFG" "$cfg"; fi
for s in ${SEEDS:-0}; do
  declare -A members=()
  for k in $(seq 1 $K); do
    held=$(trials "${folds[$((k-1))]}")
    rest=$(for j in $(seq 1 $K); do [ $j = $k ] || echo -n "${folds[$((j-1))]} "; done)
    seen=$(trials "$rest")
    root=$W/root-$k; mkroot "$root" "$seen"
    f=$W/seed$s/fold$k; m=$f/model
    if [ ! -f "$f/model.done" ]; then
      rm -rf "$m"; mkdir -p "$f"
      "$B" train --root "$root" --out "$m" --config "$cfg" --stage embed --seed $s --cache "$C" 2>&1 | tail -1
      touch "$f/model.done"
    fi
    [ -d "$f/embed" ] || "$B" embed --model "$m" --root "$R" --trials all --out "$f/embed" --cache "$C" 2>&1 | tail -1
    for which in ${WHICH:-held seen all}; do
      case $which in held) tr=$held;; seen) tr=$seen;; all) tr=$held,$seen;; esac
      e=$f/embed-$which
      if [ ! -d "$e" ]; then # the chosen training trials' and the test trials' .npy
        mkdir -p "$e.tmp"; cp "$f/embed/embed.json" "$e.tmp/"
        for t in $(echo "$tr,$tests" | tr , ' '); do ln -s "$f/embed/$t.npy" "$f/embed/${t}_frames.npy" "$e.tmp/"; done
        mv "$e.tmp" "$e"
      fi
      p=$f/rnn-$which
      [ -d "$p" ] || "$B" seqmodel --kind rnn --embed "$e" --root "$R" --out "$p" --seed $s 2>&1 | tail -1 >&2
      echo "K=$K seed $s fold $k biLSTM on $which trials: $(score "$p")"
      members[$which]+="$p "
    done
    if [ "${ONLINE:-0}" = 1 ]; then
      p=$f/rnn-all-online
      [ -d "$p" ] || "$B" seqmodel --kind rnn --embed "$f/embed-all" --root "$R" --out "$p" --rnn-causal-weight 1 --policy online --seed $s 2>&1 | tail -1 >&2
      echo "K=$K seed $s fold $k biLSTM on all trials, online causal: $(score "$p")"
      members[all-online]+="$p "
    fi
  done
  for which in "${!members[@]}"; do
    [ "$which" = seen ] && continue
    ens=$W/seed$s/ens-$which
    # shellcheck disable=SC2086 # the members' paths, one word each
    [ -d "$ens" ] || "$py" "$here/../ensemble/ensemble.py" "$ens" ${members[$which]}
    echo "K=$K seed $s ensemble of the $K biLSTMs on $which trials: $(score "$ens")"
  done
done
