#!/usr/bin/env bash
# What a lag buys: the smoother run as a fixed-lag smoother would be, on a simulate-tracker
# flight with every fault. Every STEP seconds, `evmocap pose` solves the last 2 s of
# observations and LAG seconds more, and keeps its poses of those STEP seconds; scored against
# the truth like the whole-file smoother and the frame-by-frame filter (lag 0).
# Usage: scripts/pose_lag.sh [SEED] [DURATION_S] [LAGS_S]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
evmocap="${EVMOCAP:-$root/build/release/apps/evmocap/evmocap}"  # or the binary EVMOCAP names
seed="${1:-1}"
duration="${2:-30}"
lags="${3:-0.05 0.2 0.5}"
step=0.5
history=2.0
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$evmocap" simulate-tracker --out "$work/flight" --seed "$seed" --duration "$duration" --force > /dev/null
obs="$work/flight/observations.csv"
common=(--camera "$work/flight/camera.yaml" --markers "$work/flight/markers.yaml" --force)

score() {  # label tum
  "$evmocap" eval --est "$2" --ref "$work/flight/gt/ardrone_camera.tum" --align none \
    --out "$work/eval" --force > /dev/null
  python3 - "$1" "$work/eval/summary.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[2]))
print(f"| {sys.argv[1]} | {100 * s['translation_m']['mean']:.2f} | {s['tilt_deg']['mean']:.2f} | "
      f"{s['twist_deg']['mean']:.2f} | {s['poses']} |")
EOF
}

echo "| estimate | translation, cm | tilt, deg | twist, deg | poses |"
echo "|---|---|---|---|---|"
"$evmocap" pose --observations "$obs" "${common[@]}" --out "$work/filter" --estimator filter > /dev/null 2>&1
score "filter (live, no lag)" "$work/filter/ardrone.tum"
for lag in $lags; do
  : > "$work/lagged.tum"
  for start in $(python3 -c "import math; print(' '.join(f'{k * $step:.3f}' for k in range(int(math.ceil($duration / $step)))))"); do
    python3 - "$obs" "$work/window.csv" "$start" "$step" "$lag" "$history" <<'EOF'
import sys
src, dst, start, step, lag, history = sys.argv[1], sys.argv[2], *map(float, sys.argv[3:])
with open(src) as f, open(dst, "w") as out:
    out.write(f.readline())
    for line in f:
        t = float(line.split(",", 1)[0])
        if start - history <= t < start + step + lag:
            out.write(line)
EOF
    if "$evmocap" pose --observations "$work/window.csv" "${common[@]}" --out "$work/window" > /dev/null 2>&1; then
      awk -v a="$start" -v b="$(python3 -c "print($start + $step)")" \
        '!/^#/ && $1 >= a && $1 < b' "$work/window/ardrone.tum" >> "$work/lagged.tum"
    fi
  done
  score "smoother, lag $lag s" "$work/lagged.tum"
done
"$evmocap" pose --observations "$obs" "${common[@]}" --out "$work/whole" > /dev/null 2>&1
score "smoother, the whole file" "$work/whole/ardrone.tum"
