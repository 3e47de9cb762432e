#!/usr/bin/env bash
# The marker-less figures: for each scenario, simulate DURATION_S seconds, detect with the rotor
# detector (20 ms windows), track with the Kalman tracker and with IDTrack, and score both
# against the simulator's true boxes. Prints one Markdown row per scenario. DETECTOR=cnn runs
# the CNN detector (the shipped model, or MODEL=FILE) instead of the rotor detector.
# Usage: scripts/markerless_figures.sh [DURATION_S] [SCENARIOS]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
evmocap="${EVMOCAP:-$root/build/release/apps/evmocap/evmocap}"  # or the binary EVMOCAP names
duration="${1:-4}"
scenarios="${2:-arena-6-markerless arena-3-markerless arena-3-markerless-lowlight arena-3-markerless-shaky arena-3-markerless-hover}"
detector=(--detector "${DETECTOR:-rotor}")
if [ -n "${MODEL:-}" ]; then detector+=(--model "$MODEL"); fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "| scenario | detection P / R / F1 | kalman MOTA / IDF1 / switches / ids | idtrack MOTA / IDF1 / switches / ids | drones |"
echo "|---|---|---|---|---|"
for scenario in $scenarios; do
  # A shipped scenario's name, or a scenario file.
  path="$root/scenarios/$scenario.yaml"
  if [[ "$scenario" == *.yaml ]]; then path="$scenario"; fi
  name="$(basename "$scenario" .yaml)"
  sim="$work/$name"
  "$evmocap" simulate "$path" --out "$sim" --duration "$duration" > /dev/null
  events="$(ls "$sim"/events.* | head -1)"
  "$evmocap" detect "$events" --camera "$sim/camera.yaml" "${detector[@]}" --out "$sim/detect" \
    > /dev/null
  "$evmocap" eval-detections --detections "$sim/detect/detections.csv" --gt "$sim/gt/boxes.csv" \
    --out "$sim/eval-detect" > /dev/null
  for tracker in kalman idtrack; do
    "$evmocap" mot --detections "$sim/detect/detections.csv" --camera "$sim/camera.yaml" \
      --tracker "$tracker" --out "$sim/mot-$tracker" > /dev/null
    "$evmocap" eval-tracks --tracks "$sim/mot-$tracker/tracks.csv" --gt "$sim/gt/boxes.csv" \
      --out "$sim/eval-$tracker" > /dev/null
  done
  python3 - "$name" "$sim" <<'PY'
import json, sys
name, sim = sys.argv[1], sys.argv[2]
d = json.load(open(f"{sim}/eval-detect/summary.json"))
row = [name, f"{d['precision']:.3f} / {d['recall']:.3f} / {d['f1']:.3f}"]
for tracker in ("kalman", "idtrack"):
    t = json.load(open(f"{sim}/eval-{tracker}/summary.json"))
    row.append(f"{t['mota']:.3f} / {t['idf1']:.3f} / {t['id_switches']} / {t['track_ids']}")
row.append(str(len(t["bodies"])))
print("| " + " | ".join(row) + " |")
PY
done
