#!/usr/bin/env bash
# The online suite without ROS 2: starts the embedder, segmenter and pose nodes, plays BAG
# over DDS (loopback; ROS_DOMAIN_ID is honoured), echoes /motion2vec/segment_name, records
# the outputs if asked, and exits when the bag has played and the last label is out.
#
#   launch_scripts/suite.sh BAG [--rate R] [--record OUT] [--look-ahead L] [m2v suite flags]
#
# It runs `m2v suite --params-file launch_scripts/suite_params.yaml "$@"` (`m2v suite --help`
# lists every flag), building m2v and the node binaries first (cargo, this clone's target/).
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[ $# -ge 1 ] || { sed -n '2,9p' "$0" >&2; exit 2; }
m2v=${M2V:-}
if [ -z "$m2v" ]; then
  # the binaries this script starts, built from this checkout (quick when they are current)
  [ -f "$here/.cargo/config.toml" ] || "$here/scripts/setup.sh"
  (cd "$here" && cargo build --quiet -p m2v -p m2v-nodes --bins)
  m2v="${CARGO_TARGET_DIR:-$here/target}/debug/m2v"
fi
exec "$m2v" suite --params-file "$here/launch_scripts/suite_params.yaml" "$@"
