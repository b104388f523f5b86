#!/usr/bin/env bash
# The main job: sets up what is missing, builds every binary it starts (m2v and the three
# node binaries, from this checkout's sources, into this clone's target/), and runs the
# suite's demo (`m2v demo`) on the shipped test bag and model.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
start=$(date +%s)
scripts/setup.sh
printf '[run] building m2v and the node binaries (embedder, segmenter, pose)\n' >&2
cargo build --quiet -p m2v -p m2v-nodes --bins
printf '[run] built in %ss\n' "$(( $(date +%s) - start ))" >&2
# m2v checks that the node binaries beside it were built from the same sources
exec "${CARGO_TARGET_DIR:-$PWD/target}/debug/m2v" demo "$@"
