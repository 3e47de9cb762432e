#!/usr/bin/env bash
# Makes the CNN detector's training data and trains the shipped model (not part of CI).
# Randomised scenes (scripts/detector_scenario.py): seeds 1..N to train on, N+1..N+WIDE with
# `wide` frames (rotor discs well apart) too, 9001-9004 to validate on, each simulated for
# DURATION seconds, two at a time (a scene already simulated in WORKDIR is kept); then
# `evmocap train-detector`.
# Usage: scripts/train_detector.sh [N (36)] [WIDE (30)] [DURATION_S (2)]
#        [WORKDIR (/tmp/evmocap-detector)] [MODEL (models/drone-detector-vga.model)]
#        [extra train-detector options...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
count="${1:-36}"
wide="${2:-30}"
duration="${3:-2}"
work="${4:-/tmp/evmocap-detector}"
model="${5:-$root/models/drone-detector-vga.model}"
shift $(($# < 5 ? $# : 5))
evmocap="${EVMOCAP:-$root/build/release/apps/evmocap/evmocap}"
mkdir -p "$work"
for seed in $(seq 1 "$count") 9001 9002 9003 9004; do
  python3 "$root/scripts/detector_scenario.py" "$seed" "$duration" > "$work/scene-$seed.yaml"
done
for seed in $(seq $((count + 1)) $((count + wide))); do
  python3 "$root/scripts/detector_scenario.py" "$seed" "$duration" wide > "$work/scene-$seed.yaml"
done
seeds="$(seq 1 $((count + wide)); printf "%s\n" 9001 9002 9003 9004)"
echo "$seeds" | xargs -P 2 -I{} sh -c \
  "[ -f '$work/sim-{}/gt/boxes.csv' ] || '$evmocap' simulate '$work/scene-{}.yaml' --out '$work/sim-{}' --force > '$work/sim-{}.log' 2>&1"
data=()
for seed in $(seq 1 $((count + wide))); do data+=("$work/sim-$seed"); done
validation=()
for seed in 9001 9002 9003 9004; do validation+=("$work/sim-$seed"); done
time "$evmocap" train-detector --data "${data[@]}" --validation "${validation[@]}" \
  --out "$model" --force "$@"
