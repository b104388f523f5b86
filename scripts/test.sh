#!/usr/bin/env bash
# Every test of the project: formatting, lints, the Rust suites, the Python interop checks.
# Sets up whatever a fresh machine lacks first (scripts/setup.sh), so it runs on a clean clone.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
start=$(date +%s)
scripts/setup.sh
cache=${M2V_CACHE:-$HOME/.cache/motion2vec}
step() { printf '\n== %s (%ss)\n' "$*" "$(( $(date +%s) - start ))" >&2; }

step "cargo fmt --check"
cargo fmt --all -- --check
step "cargo clippy -D warnings"
cargo clippy --workspace --all-targets --quiet -- -D warnings
step "cargo build"
cargo build --workspace --quiet
step "cargo build -p m2v --no-default-features (bag, kin, msgs, data, synth, eval without libtorch)"
cargo build -p m2v --no-default-features --quiet --target-dir "${CARGO_TARGET_DIR:-$PWD/target}/no-torch"
if ldd "${CARGO_TARGET_DIR:-$PWD/target}/no-torch/debug/m2v" | grep -q 'libtorch'; then
  echo "the --no-default-features m2v links libtorch" >&2
  exit 1
fi
"${CARGO_TARGET_DIR:-$PWD/target}/no-torch/debug/m2v" msgs list >/dev/null
step "cargo test"
cargo test --workspace
step "python interop checks"
export M2V_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/m2v"
"$cache/venv-py/bin/python" -m pytest -q -p no:cacheprovider tests/python
step "all tests done"
