#!/usr/bin/env bash
# Behaviour fingerprint: runs the commands whose output a refactoring must not move and prints
# one sha256 line per output file. Compare two builds with
#   scripts/fingerprint.sh OLD_BINARY > old.txt; scripts/fingerprint.sh NEW_BINARY > new.txt; diff old.txt new.txt
# Needs the shared data (LIDARTRACK_TEST_DATA, default ../shared/data). Timing lines are not
# part of any hashed file.
set -euo pipefail
bin=${1:-target/release/lidartrack}
bin=$(realpath "$bin")
data=${LIDARTRACK_TEST_DATA:-$(cd "$(dirname "$0")/../.." && pwd)/shared/data}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# demo: metrics and tracks of both modes (seed 1, whole scenario)
"$bin" demo --out "$work/demo" >/dev/null
# KITTI tracking on PointRCNN detections, both classes, default and online presets
for class in Car Pedestrian; do
  "$bin" kitti --data "$data/kitti-tracking" --seq all --class $class --out "$work/kitti-$class" >/dev/null
  "$bin" kitti --data "$data/kitti-tracking" --seq all --class $class --online --out "$work/kitti-$class-online" >/dev/null
done
# detection labels on real scans (whole pipeline and clustering only)
for f in pcd/hdl32e/251370668.pcd pcd/hdl32e/251371071.pcd; do
  n=$(basename "$f" .pcd)
  "$bin" detect --input "$data/$f" --out "$work/det-$n" --labels "$work/det-$n/labels.i32" >/dev/null 2>&1
  "$bin" detect --input "$data/$f" --clusters-only --labels "$work/clusters-$n.i32" >/dev/null 2>&1
done
for f in pcd/kitti-drive/0000000000.pcd pcd/kitti-drive/0000000005.pcd; do
  n=kitti-$(basename "$f" .pcd)
  "$bin" detect --input "$data/$f" --sensor hdl64e --out "$work/det-$n" --labels "$work/det-$n/labels.i32" >/dev/null 2>&1
done
# Velodyne captures to scans
"$bin" convert "$data/velodyne/hdl32e_drive.pcap" --out "$work/conv-hdl32e-pcd" >/dev/null 2>&1
"$bin" convert "$data/velodyne/hdl32e_drive.pcap" --format kitti --out "$work/conv-hdl32e-kitti" >/dev/null 2>&1
"$bin" convert "$data/velodyne/vlp16_indoor.pcap" --out "$work/conv-vlp16-pcd" >/dev/null 2>&1
# a capture through the whole pipeline
"$bin" run --input "$data/velodyne/hdl32e_drive.pcap" --out "$work/run-hdl32e" >/dev/null 2>&1
# ROS 2 bags of raw packets through the whole pipeline
for b in vlp16 vlp32; do
  "$bin" run --input "$data/ros2bag/$b/$(ls "$data/ros2bag/$b" | grep -v pcd)" --out "$work/run-bag-$b" >/dev/null 2>&1
done
# the seed method on KITTI 0000's raw scans: both modes' rows, detection report, every variant
"$bin" kitti --data "$data/kitti-tracking" --seq 0000 --detector segments --detection-report \
  --out "$work/kitti-seg" 2>/dev/null | grep -v 'frames/s' > "$work/kitti-seg.stdout"
"$bin" kitti --data "$data/kitti-tracking" --seq 0000 --detector segments --variant all \
  --out "$work/kitti-seg-variants" 2>/dev/null | grep -v 'frames/s' > "$work/kitti-seg-variants.stdout"
# the scenario suite (both modes, 2 seeds) and the recorded-motion experiment (2 windows a scene)
"$bin" compare --seeds 2 --json "$work/compare.json" > "$work/compare.stdout" 2>/dev/null
"$bin" compare --trajectories "$data/trajectories/eth.csv" --trajectories "$data/trajectories/zara1.csv" \
  --max-windows 2 --resamples 200 > "$work/compare-real.stdout" 2>/dev/null
# simulation, scoring and feature statistics
"$bin" simulate --frames 30 --out "$work/sim" >/dev/null 2>&1
"$bin" run --input "$work/sim" --out "$work/run-sim" >/dev/null 2>&1
"$bin" eval --gt "$work/demo/ground_truth.csv" --tracks "$work/demo/tracks_enhanced.csv" --json > "$work/eval.json"
"$bin" features separation --segments "$data/objects/lidarnet" --unit-m 0.2 > "$work/features.stdout" 2>/dev/null

cd "$work"
find . -type f | LC_ALL=C sort | xargs sha256sum
