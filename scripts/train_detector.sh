#!/usr/bin/env bash
# Makes the CNN detector's training data and trains the shipped model (not part of CI).
# Randomised scenes (scripts/detector_scenario.py): seeds 1..N to train on, 9001-9004 to
# validate on, each simulated for DURATION seconds, two at a time; then `evmocap train-detector`.
# Usage: scripts/train_detector.sh [N (36)] [DURATION_S (2)] [WORKDIR (/tmp/evmocap-detector)]
#        [MODEL (models/drone-detector-vga.model)] [extra train-detector options...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
count="${1:-36}"
duration="${2:-2}"
work="${3:-/tmp/evmocap-detector}"
model="${4:-$root/models/drone-detector-vga.model}"
shift $(( $# < 4 ? $# : 4 ))
evmocap="${EVMOCAP:-$root/build/release/apps/evmocap/evmocap}"
mkdir -p "$work"
seeds=$( (seq 1 "$count"; seq 9001 9004) )
for seed in $seeds; do
  python3 "$root/scripts/detector_scenario.py" "$seed" "$duration" > "$work/scene-$seed.yaml"
done
echo "$seeds" | xargs -P 2 -I{} sh -c \
  "[ -f '$work/sim-{}/gt/boxes.csv' ] || '$evmocap' simulate '$work/scene-{}.yaml' --out '$work/sim-{}' --force > '$work/sim-{}.log' 2>&1"
data=()
for seed in $(seq 1 "$count"); do data+=("$work/sim-$seed"); done
validation=()
for seed in 9001 9002 9003 9004; do validation+=("$work/sim-$seed"); done
time "$evmocap" train-detector --data "${data[@]}" --validation "${validation[@]}" \
  --out "$model" --force "$@"
