#!/usr/bin/env bash
# Replays BAG over DDS (loopback) and records what arrives to OUT, without ROS 2.
#   launch_scripts/replay_and_record.sh bags/suturing_B001_3fps.mcap /tmp/replayed.mcap
set -euo pipefail
bag=${1:?usage: replay_and_record.sh BAG OUT}
out=${2:?usage: replay_and_record.sh BAG OUT}
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
m2v=${M2V:-}
if [ -z "$m2v" ]; then
  [ -f "$here/.cargo/config.toml" ] || "$here/scripts/setup.sh"
  (cd "$here" && cargo build --quiet -p m2v)
  m2v="${CARGO_TARGET_DIR:-$here/target}/debug/m2v"
fi
topics=(/stereo/left/image_raw /stereo/right/image_raw /jigsaws/gesture /PSM1/measured_cp /PSM2/measured_cp)
"$m2v" bag record -o "$out" "${topics[@]}" &
rec=$!
trap 'kill -INT $rec 2>/dev/null || true' EXIT
"$m2v" bag play "$bag" --topics "${topics[@]}" --wait-for-subscribers 15
sleep 2
kill -INT $rec
wait $rec
trap - EXIT
"$m2v" bag info "$out"
