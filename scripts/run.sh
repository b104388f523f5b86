#!/usr/bin/env bash
# The main job: sets up what is missing, builds, and runs the suite's demo.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
scripts/setup.sh
cargo run --quiet -p m2v -- demo "$@"
