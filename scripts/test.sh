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
# in the same target dir: the dependencies both builds share are built once (cargo keeps
# each feature set's artifacts apart); only target/debug/m2v is the torch-free one until
# the next `cargo build` links the full one there again
debug="${CARGO_TARGET_DIR:-$PWD/target}/debug"
cargo build -p m2v --no-default-features --quiet
# the output captured first, then matched: `ldd | grep -q` under pipefail fails whenever
# grep's early exit cuts ldd off (SIGPIPE), about 1 run in 10 on a loaded machine
linked=$(ldd "$debug/m2v")
if [[ "$linked" == *libtorch* ]]; then
  echo "the --no-default-features m2v links libtorch" >&2
  exit 1
fi
"$debug/m2v" msgs list >/dev/null
cargo build --workspace --quiet
linked=$(ldd "$debug/m2v")
if [[ "$linked" != *libtorch* ]]; then
  echo "cargo build --workspace left the torch-free m2v in $debug" >&2
  exit 1
fi
step "cargo test"
cargo test --workspace
step "python interop checks"
export M2V_BIN="${CARGO_TARGET_DIR:-$PWD/target}/debug/m2v"
"$cache/venv-py/bin/python" -m pytest -q -p no:cacheprovider tests/python
step "rclpy interop checks (ROS 2 Jazzy's rclpy over Fast DDS, loopback)"
[ -x "$cache/venv-ros/bin/python" ] || { echo "no rclpy venv in $cache/venv-ros (M2V_ROS=0?): scripts/setup.sh installs it" >&2; exit 1; }
"$cache/venv-ros/bin/python" -m pytest -q -p no:cacheprovider -W "ignore::DeprecationWarning:lark.utils" tests/rclpy
step "all tests done"
