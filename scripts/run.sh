#!/usr/bin/env bash
# The main job: sets up what is missing, builds every binary it starts (m2v and the three
# node binaries, from this checkout's sources, into this clone's target/), and runs the
# suite's demo (`m2v demo`) on the shipped test bag and model.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
start=$(date +%s)
# what cargo needs first; the Python venvs (the tests' interop tools, rclpy) install in the
# background while cargo builds: a cold build is mostly one core busy, pip mostly waits
scripts/setup.sh --cargo
pylog=$(mktemp)
scripts/setup.sh --python >"$pylog" 2>&1 &
pyjob=$!
printf '[run] building m2v and the node binaries (embedder, segmenter, pose)\n' >&2
cargo build --quiet -p m2v -p m2v-nodes --bins
if ! wait "$pyjob"; then
  cat "$pylog" >&2
  printf '[run] scripts/setup.sh --python failed (its output above)\n' >&2
  exit 1
fi
cat "$pylog" >&2
rm -f "$pylog"
printf '[run] built in %ss\n' "$(( $(date +%s) - start ))" >&2
# m2v checks that the node binaries beside it were built from the same sources
exec "${CARGO_TARGET_DIR:-$PWD/target}/debug/m2v" demo "$@"
