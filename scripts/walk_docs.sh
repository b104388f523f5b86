#!/usr/bin/env bash
# Runs every command that docs/*.md shows, as written, file by file: the `$ ` lines of its
# text blocks and every line of its sh blocks, each file as one shell session (a command
# ending in `&` runs in the background, as a reader's shell would run it), /tmp/ replaced
# by a fresh directory. Lines that are templates (BAG, [--flag]), that need ROS 2, or that
# download gigabytes are listed as skipped, with the reason.
#
#   scripts/walk_docs.sh          # as written (synth 8 min, train 35 min, experiments hours)
#   scripts/walk_docs.sh --tiny   # the same commands on a one-stitch 64x48 set, smallest sizes
#   scripts/walk_docs.sh --dry-run  # only print what would run
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
tiny=0 dry=0 from="" walk=""
while [ $# -gt 0 ]; do
  case "$1" in
    --tiny) tiny=1 ;;
    --dry-run) dry=1 ;;
    --from) from=$2; shift ;;   # start at docs/<from>.md ...
    --dir) walk=$2; shift ;;    # ... in the directory of an earlier walk
    *) echo "usage: $0 [--tiny] [--dry-run] [--from FILE --dir WALKDIR]" >&2; exit 2 ;;
  esac
  shift
done
[ -n "$walk" ] || walk=$(mktemp -d /tmp/m2v-docwalk-XXXXXX)
mkdir -p "$walk/bin"
export PATH="$walk/bin:$PATH"
ln -sf "$here/scripts/m2v" "$walk/bin/m2v"
# dependency order: the set first, the setup last (it rewrites .cargo/config.toml)
files=(synthetic bags contracts kinematics training experiments suite testing setup)
skipped=()
ran=0
t_all=$(date +%s)
for f in "${files[@]}"; do
  if [ -n "$from" ]; then [ "$f" = "$from" ] && from="" || continue; fi
  md="$here/docs/$f.md"
  [ -f "$md" ] || continue
  script="$walk/$f.sh"
  # -e as a careful reader; no pipefail: `| head -4` ends the command before it (141)
  printf 'set -e\ncd %q\n' "$here" > "$script"
  n=0
  while IFS= read -r line; do
    cmd=${line#\$ }
    cmd=$(printf '%s' "$cmd" | sed -E 's/[[:space:]]+#[[:space:]].*$//; s/[[:space:]]+$//')
    [ -n "$cmd" ] || continue
    case "$cmd" in
      *"ros2 launch"*) skipped+=("$f.md: $cmd (needs ROS 2, which this machine cannot install)"); continue ;;
      *" BAG"*|*"[--"*) skipped+=("$f.md: $cmd (a template; docs/suite.md's own commands run it)"); continue ;;
      M2V_CUDA=1*|M2V_GOLDEN=1*) skipped+=("$f.md: $cmd (downloads gigabytes of wheels)"); continue ;;
      *"m2v learn bench"*) [ -x "${M2V_CACHE:-$HOME/.cache/motion2vec}/venv-golden/bin/python" ] || { skipped+=("$f.md: $cmd (needs M2V_GOLDEN=1 scripts/setup.sh first)"); continue; } ;;
      *"--root JIGSAWS"*) skipped+=("$f.md: $cmd (needs JIGSAWS, which a user brings)"); continue ;;
      *"export_torchvision.py --weights DEFAULT"*) skipped+=("$f.md: $cmd (downloads the ImageNet weights)"); continue ;;
      M2V_SCCACHE=0*) skipped+=("$f.md: $cmd (would leave this clone's cargo config without sccache)"); continue ;;
      *"~/.local/bin"*) cmd=${cmd//\~\/.local\/bin/@WALK@/bin2} ;;
    esac
    cmd=${cmd//\/tmp\//$walk/}
    cmd=${cmd//@WALK@/$walk}
    if [ "$tiny" = 1 ]; then
      cmd=${cmd/m2v synth --out /m2v synth --stitches 1 --size 64x48 --out }
      cmd=${cmd/--motion-from $walk\/syn --out/--motion-from $walk/syn --size 64x48 --out}
      cmd=${cmd/--size 320x240/--size 64x48}
      case "$cmd" in
        "m2v train "*--quick*) cmd="$cmd --epochs 1 --size 32x24" ;;
        # one --out holds the three: every run with the same settings (experiment.json)
        "m2v experiment table1 "*"--protocol louo"*) cmd="$cmd --quick-epochs 1 --rnn-steps 20" ;;
        "m2v experiment table1 "*) cmd="$cmd --quick-epochs 1 --rnn-steps 20 --rows ipca,m2v --columns knn,rnn" ;;
        "m2v experiment pose "*) cmd="$cmd --quick-epochs 1 --rnn-steps 20" ;;
        "m2v experiment labeled-fraction "*) cmd="$cmd --quick-epochs 1 --rnn-steps 20 --fractions 1,all" ;;
      esac
    fi
    n=$((n + 1))
    printf 'printf "\\n== %s.md %d: %%s\\n" %q >&2\nt0=$(date +%%s)\n%s\nprintf "== ok in %%ss\\n" $(( $(date +%%s) - t0 )) >&2\n' \
      "$f" "$n" "$cmd" "$cmd" >> "$script"
  done < <(awk '/^```/{ if (b) { b=0; next } b=1; sh=($0 ~ /^```(sh|bash)/); next }
                b && sh && !/^#/ { print; next }
                b && /^\$ / { print }' "$md")
  [ "$n" -gt 0 ] || continue
  printf 'wait\n' >> "$script"
  printf '\n##### docs/%s.md: %d commands\n' "$f" "$n" >&2
  if [ "$dry" = 1 ]; then grep -v '^printf\|^t0=' "$script" >&2; ran=$((ran + n)); continue; fi
  (cd "$here" && bash "$script") || { printf 'walk: docs/%s.md failed (script: %s)\n' "$f" "$script" >&2; exit 1; }
  ran=$((ran + n))
done
printf '\nwalk: %d commands of docs/*.md ran in %ss (outputs in %s)\n' "$ran" "$(( $(date +%s) - t_all ))" "$walk" >&2
for s in "${skipped[@]}"; do printf 'skipped: %s\n' "$s" >&2; done
