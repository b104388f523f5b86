#!/usr/bin/env bash
# Walks the README's Quickstart as written: every line of its ```sh block, top to bottom,
# with /tmp/ replaced by a fresh directory, stopping at the first command that fails.
#
#   scripts/walk_quickstart.sh          # as written: ~1.5 h on 2 cores (synth 8 min, train 35 min,
#                                       # experiment table1 --quick 50 min)
#   scripts/walk_quickstart.sh --tiny   # the same commands on a tiny set (2 surgeons x 3 one-stitch
#                                       # trials at 64x48; train and experiment at their smallest)
#
# The `ln -s ... ~/.local/bin/m2v` line is run into the walk's own bin/ (put first on PATH),
# so nothing outside the walk's directory is touched.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tiny=0
[ "${1:-}" = --tiny ] && tiny=1
walk=$(mktemp -d /tmp/m2v-walk-XXXXXX)
mkdir -p "$walk/bin"
export PATH="$walk/bin:$PATH"
lines=$(awk '/^## Quickstart/{q=1} q&&/^```sh/{b=1;next} b&&/^```/{exit} b{print}' "$here/README.md")
[ -n "$lines" ] || { echo "walk: no \`\`\`sh block under ## Quickstart in README.md" >&2; exit 1; }
cd "$here"
n=0
while IFS= read -r line; do
  cmd=${line%%   #*}                       # the comment after the command
  cmd=${cmd//\/tmp\//$walk/}
  cmd=${cmd//\~\/.local\/bin/$walk/bin}
  if [ "$tiny" = 1 ]; then
    cmd=${cmd/m2v synth --out /m2v synth --surgeons 2 --trials 3 --stitches 1 --size 64x48 --out }
    cmd=${cmd/--size 320x240/--size 64x48}
    cmd=${cmd/m2v train --root $walk\/syn --out $walk\/run --quick/m2v train --root $walk/syn --out $walk/run --quick --epochs 1 --size 32x24}
    cmd=${cmd/m2v experiment table1 --root $walk\/syn --out $walk\/results --quick/m2v experiment table1 --root $walk/syn --out $walk/results --quick --quick-epochs 1 --rows ipca,m2v --columns knn,rnn}
  fi
  n=$((n + 1))
  t0=$(date +%s)
  printf '\n== walk %d: %s\n' "$n" "$cmd" >&2
  bash -o pipefail -c "$cmd" || { printf 'walk: step %d failed: %s\n' "$n" "$cmd" >&2; exit 1; }
  printf '== walk %d: ok in %ss\n' "$n" "$(( $(date +%s) - t0 ))" >&2
done <<< "$lines"
printf '\nwalk: all %d Quickstart commands ran (outputs in %s)\n' "$n" "$walk" >&2
