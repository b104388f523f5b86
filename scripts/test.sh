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
step "cargo build"
cargo build --workspace --quiet
debug="${CARGO_TARGET_DIR:-$PWD/target}/debug"
# the output captured first, then matched: `ldd | grep -q` under pipefail fails whenever
# grep's early exit cuts ldd off (SIGPIPE), about 1 run in 10 on a loaded machine
linked=$(ldd "$debug/m2v")
if [[ "$linked" != *libtorch* ]]; then
  echo "cargo build --workspace left an m2v without libtorch in $debug" >&2
  exit 1
fi
step "the tests, in two lanes side by side (scripts/test_lanes.py)"
# cargo builds every test binary; then the ones that join DDS run one at a time, then the
# Python interop checks, clippy and the torch-free check (dds lane; that build's dependency
# tree is checked in tests/tests/architecture.rs), beside every other binary and the doc
# tests (cpu lane): the DDS tests mostly wait, so the cores stay busy
[ -x "$cache/venv-ros/bin/python" ] || { echo "no rclpy venv in $cache/venv-ros (M2V_ROS=0?): scripts/setup.sh installs it" >&2; exit 1; }
export M2V_BIN="$debug/m2v"
"$cache/venv-py/bin/python" scripts/test_lanes.py \
  --dds-cmd "'$cache/venv-py/bin/python' -m pytest -q -p no:cacheprovider tests/python" \
  --dds-cmd "'$cache/venv-ros/bin/python' -m pytest -q -p no:cacheprovider -W 'ignore::DeprecationWarning:lark.utils' tests/rclpy" \
  --dds-cmd "cargo clippy --workspace --all-targets --quiet -- -D warnings" \
  --dds-cmd "cargo check -p m2v --no-default-features --quiet" \
  --cpu-cmd "cargo test --workspace --doc"
step "all tests done"
