#!/usr/bin/env bash
# Grid sweep of `lidartrack kitti` tracking parameters on the KITTI tracking training split
# (the only split there is here). One line per setting: the setting and the "all" row
# (MOTA MOTP IDF1 IDSW Frag FP FN HOTA DetA AssA). It scores the sequences it tunes on, so its
# figures are training-split figures: it chose the superseded presets (docs/evaluation.md).
# Presets are now chosen by cross-validation: `lidartrack kitti --cv` (scripts/kitti_cv.sh).
#
#   scripts/kitti_sweep.sh CLASS [DATA]        # e.g. scripts/kitti_sweep.sh Car
#
# The grid is given by environment variables (space-separated values; defaults = one value):
#   Q (process_noise_psd_m2_s3) R (measurement_noise_m2) GATE (gate_chi2) M N (confirm hits/window)
#   COAST (max_coast_s; occluded_max_coast_s = COAST) MODE (enhanced|conventional)
#   S (--min-score) SB (--birth-min-score) CONF (--min-confidence) OUTC (--output-coasting-frames)
#   CR (--confidence online|track) BF (--backfill true|false) IP (--interpolate-frames)
#   LAG (--lag-frames)
set -euo pipefail
CLASS=${1:?class}
DATA=${2:-/work/shared/data/kitti-tracking}
BIN=${BIN:-target/release/lidartrack}
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
for q in ${Q:-1.0}; do for r in ${R:-0.02}; do for g in ${GATE:-9.21}; do
for m in ${M:-2}; do for n in ${N:-3}; do for c in ${COAST:-2.0}; do for mode in ${MODE:-enhanced}; do
for s in ${S:-0}; do for sb in ${SB:-none}; do for conf in ${CONF:-none}; do for oc in ${OUTC:-none}; do
for cr in ${CR:-none}; do for bf in ${BF:-none}; do for ip in ${IP:-none}; do for lag in ${LAG:-none}; do
  [ "$m" -le "$n" ] || continue
  cat >"$TMP/c.toml" <<T
[tracking]
association = "$mode"
process_noise_psd_m2_s3 = $q
measurement_noise_m2 = $r
gate_chi2 = $g
confirm_hits = $m
confirm_window = $n
max_coast_s = $c
occluded_max_coast_s = $c
T
  extra=()
  [ "$sb" = none ] || extra+=(--birth-min-score "$sb")
  [ "$conf" = none ] || extra+=(--min-confidence "$conf")
  [ "$oc" = none ] || extra+=(--output-coasting-frames "$oc")
  [ "$cr" = none ] || extra+=(--confidence "$cr")
  [ "$bf" = none ] || extra+=(--backfill "$bf")
  [ "$ip" = none ] || extra+=(--interpolate-frames "$ip")
  [ "$lag" = none ] || extra+=(--lag-frames "$lag")
  row=$("$BIN" kitti --data "$DATA" --seq all --class "$CLASS" --min-score "$s" \
        --config "$TMP/c.toml" "${extra[@]}" --out "$TMP/out" | awk '$1=="all"')
  echo "q=$q r=$r gate=$g M/N=$m/$n coast=$c $mode S=$s SB=$sb conf=$conf outc=$oc cr=$cr bf=$bf ip=$ip lag=$lag | ${row#all}"
done; done; done; done; done; done; done; done; done; done; done; done; done; done; done
