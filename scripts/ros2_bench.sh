#!/usr/bin/env bash
# Issue 31's figures: `lidartrack ros2` fed over DDS by Cyclone DDS (tests/py/ros2_node_check.py
# `bench`) at 10 Hz, inside a network namespace of its own (root, or user namespaces), on
# loopback. Latency is from the moment the publisher's write() returns to the arrival of that
# scan's TrackedObjects in a separate listener process (same machine, same monotonic clock);
# memory is the node's VmRSS every 10 s.
#   scripts/ros2_bench.sh [SECONDS] [OUT]     (SECONDS default 600, OUT default a temp folder)
# Env: LIDARTRACK_TEST_DATA (default ../shared/data), LIDARTRACK_PYTHON (a Python with
# cyclonedds and numpy; default .venv/bin/python), BIN (default target/release/lidartrack),
# SCANS ("hdl32e kitti", the default, or one of them).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
out=${2:-$(mktemp -d)}
data=${LIDARTRACK_TEST_DATA:-$(cd .. && pwd)/shared/data}
py=${LIDARTRACK_PYTHON:-.venv/bin/python}
bin=$(realpath "${BIN:-target/release/lidartrack}")
mkdir -p "$out"
netns() {
  unshare --net sh -c 'ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec "$@"' sh "$@"
}
for scans in ${SCANS:-hdl32e kitti}; do
  case $scans in
    hdl32e)
      "$bin" convert "$data/velodyne/hdl32e_drive.pcap" --out "$out/hdl32e-scans" > /dev/null
      src="$out/hdl32e-scans"; sensor=hdl32e ;;
    kitti)
      src="$data/kitti-tracking/velodyne/0000"; sensor=hdl64e ;;
  esac
  mkdir -p "$out/$scans"
  echo "== $scans ($seconds s at 10 Hz)"
  netns "$py" tests/py/ros2_node_check.py bench "$src" "$out/$scans" "$seconds" -- \
    "$bin" ros2 --points-reliable --sensor "$sensor" 2> "$out/$scans/node.log"
done
echo "bench.json per scan source in $out"
