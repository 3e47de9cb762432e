#!/usr/bin/env bash
# The pose stage on a real tracker's kind of observations, as docs/pose.md reports it: flights
# of `evmocap simulate-tracker` (seeds 1-5, 60 s each) with the tracker's noise alone and with
# every fault, posed by the smoother (and by the frame-by-frame filter), with the true camera
# and with one whose focal length is 10 % off, and with gravity given (`--gravity`, as the
# camera's mounting would tell it); scored by `evmocap eval --align none` in the camera frame. Prints one table row per case: translation and tilt and twist means, the share of
# poses beyond 10 cm or 20 degrees, and the share of observation times with a pose within 20 ms.
# Usage: scripts/pose_real_tracker.sh [SEEDS] [DURATION_S]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
evmocap="${EVMOCAP:-$root/build/release/apps/evmocap/evmocap}"  # or the binary EVMOCAP names
seeds="${1:-1 2 3 4 5}"
duration="${2:-60}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

score() {  # label observations camera markers truth [pose options]
  local label=$1 obs=$2 cam=$3 markers=$4 truth=$5
  shift 5
  "$evmocap" pose --observations "$obs" --camera "$cam" --markers "$markers" --out "$work/pose" \
    --force "$@" > /dev/null 2>&1
  "$evmocap" eval --est "$work/pose/ardrone.tum" --ref "$truth" --align none --out "$work/eval" \
    --force > /dev/null
  python3 - "$label" "$work/eval/summary.json" "$work/eval/errors.csv" "$work/pose/summary.json" <<'EOF'
import csv, json, sys
label, summary, errors, pose = sys.argv[1:5]
s = json.load(open(summary))
rows = list(csv.DictReader(open(errors)))
bad = sum(1 for r in rows if float(r["translation_m"]) > 0.10 or float(r["rotation_deg"]) > 20.0)
coverage = list(json.load(open(pose))["coverage"].values())[0]
print(f"| {label} | {100 * s['translation_m']['mean']:.2f} | {s['tilt_deg']['mean']:.2f} | "
      f"{s['twist_deg']['mean']:.2f} | {100 * bad / max(len(rows), 1):.2f} | {100 * coverage:.1f} |")
EOF
}

echo "| case | translation, cm | tilt, deg | twist (yaw), deg | beyond 10 cm or 20 deg, % | coverage, % |"
echo "|---|---|---|---|---|---|"
for seed in $seeds; do
  for faults in noise thesis; do
    "$evmocap" simulate-tracker --out "$work/$faults" --seed "$seed" --duration "$duration" \
      --faults "$faults" --force > /dev/null
  done
  d="$work/thesis"
  gravity="$(python3 -c 'import json, sys; print(",".join(map(str, json.load(open(sys.argv[1]))["gravity_camera"])))' "$d/summary.json")"
  for faults in noise thesis; do
    o="$work/$faults/observations.csv"
    score "seed $seed, $faults, smoother" "$o" "$d/camera.yaml" "$d/markers.yaml" "$d/gt/ardrone_camera.tum"
    score "seed $seed, $faults, filter" "$o" "$d/camera.yaml" "$d/markers.yaml" "$d/gt/ardrone_camera.tum" \
      --estimator filter
    score "seed $seed, $faults, smoother, f 10 % off" "$o" "$d/camera_wrong.yaml" "$d/markers.yaml" \
      "$d/gt/ardrone_camera.tum"
    score "seed $seed, $faults, smoother, gravity given" "$o" "$d/camera.yaml" "$d/markers.yaml" \
      "$d/gt/ardrone_camera.tum" --gravity "$gravity"
  done
done
