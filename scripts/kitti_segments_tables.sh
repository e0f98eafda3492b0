#!/usr/bin/env bash
# The tracking table of docs/evaluation.md "KITTI tracking 0000: the seed method on raw scans":
# both detectors (segments at 3 and 8 rings, PointRCNN merged) in both association modes on
# sequence 0000, scored by the class-agnostic rule, printed as the Markdown rows of the table,
# then the two long-moving objects of each run.
#
#   scripts/kitti_segments_tables.sh [LIDARTRACK_BINARY] [KITTI_TRACKING_DIR] [OUT_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
bin=${1:-$here/target/release/lidartrack}
data=${2:-$here/../shared/data/kitti-tracking}
out=${3:-$(mktemp -d)}
runs=(
  "segments|segments|"
  "segments, HDL-64E profile|segments|--config $here/config/kitti-hdl64e.toml"
  "PointRCNN merged|pointrcnn-merged|"
)
mkdir -p "$out"
objects=""
i=0
for run in "${runs[@]}"; do
  i=$((i + 1))
  IFS='|' read -r label detector extra <<<"$run"
  for mode in enhanced conventional; do
    dir="$out/run$i-$detector-$mode"
    # shellcheck disable=SC2086
    "$bin" kitti --data "$data" --seq 0000 --detector "$detector" --mode "$mode" $extra \
      --out "$dir" >"$dir.txt"
    awk -v label="$label" -v mode="$mode" '
      $1 == "people" || $1 == "vehicles" {
        printf "| %s | %s | %s | %s | %.1f | %.1f | %.1f | %d | %d | %d | %d |\n",
          label, mode, $1, $2, $3, $4, $5, $6, $7, $8, $9
      }' "$dir.txt" | sed 's/| -/| −/g'
    objects+=$(awk -v label="$label" -v mode="$mode" '
      /^  (Van 0|Cyclist 1):/ { printf "%s, %s: %s %s matched, %s switches\n", label, mode, $1" "$2, $8, $10 }' "$dir.txt")
    objects+=$'\n'
  done
done
printf '\n%s' "$objects"
