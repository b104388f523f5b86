#!/usr/bin/env bash
# `cargo build -p m2v --no-default-features` (bag, kin, msgs, data, synth, eval without
# libtorch) stays possible: m2v checks without its `learn` feature, and nothing in that
# build's dependency tree is tch or torch-sys. A check, not a build, so that the full
# target/debug/m2v the other tests run is left in place.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo check -p m2v --no-default-features --quiet
# the output captured first, then matched (no `| grep -q` under pipefail: SIGPIPE race)
tree=$(cargo tree -p m2v --no-default-features -e normal,build --prefix none --format '{p}')
torch=$(printf '%s\n' "$tree" | awk '$1 == "tch" || $1 == "torch-sys"' | sort -u)
if [[ -n "$torch" ]]; then
  printf 'm2v --no-default-features still depends on libtorch through:\n%s\n' "$torch" >&2
  exit 1
fi
printf 'm2v --no-default-features: checks, and its tree (%s crates) has no tch or torch-sys\n' \
  "$(printf '%s\n' "$tree" | sort -u | wc -l)"
