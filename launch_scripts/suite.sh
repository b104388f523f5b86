#!/usr/bin/env bash
# The online suite without ROS 2: starts the embedder, segmenter and pose nodes, plays BAG
# over DDS (loopback; ROS_DOMAIN_ID is honoured), echoes /motion2vec/segment_name, records
# the outputs if asked, and exits when the bag has played and the last label is out.
#
#   launch_scripts/suite.sh BAG [--rate R] [--record OUT] [--look-ahead L] [m2v suite flags]
#
# It runs `m2v suite --params-file launch_scripts/suite_params.yaml "$@"` (`m2v suite --help`
# lists every flag), building the workspace first if the binaries are missing.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[ $# -ge 1 ] || { sed -n '2,9p' "$0" >&2; exit 2; }
cache=${M2V_CACHE:-$HOME/.cache/motion2vec}
m2v=${M2V:-}
if [ -z "$m2v" ]; then
  for c in "$here/target/debug/m2v" "$cache/target/debug/m2v"; do
    if [ -x "$c" ] && [ -x "$(dirname "$c")/embedder" ]; then m2v=$c; break; fi
  done
fi
if [ -z "$m2v" ]; then
  echo "suite.sh: building the suite (cargo build --workspace)" >&2
  "$here/scripts/setup.sh"
  (cd "$here" && cargo build --workspace --quiet)
  m2v="$cache/target/debug/m2v"
  [ -x "$m2v" ] || m2v="$here/target/debug/m2v"
fi
exec "$m2v" suite --params-file "$here/launch_scripts/suite_params.yaml" "$@"
