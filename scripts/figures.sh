#!/usr/bin/env bash
# Draws the simulator pictures of README.md and docs/simulator.md into docs/images/.
# Usage: scripts/figures.sh   (after a release build; takes about half a minute)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
evmocap="$root/build/release/apps/evmocap/evmocap"
images="$root/docs/images"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$images"

"$evmocap" simulate "$root/scenarios/thesis-flip.yaml" --out "$work/flip"
frame() {  # frame EVENTS START WINDOW SCALE OUTPUT
  rm -rf "$work/frames"
  "$evmocap" render "$1" --out "$work/frames" --start "$2" --window "$3" --frames 1 --scale "$4" \
    > /dev/null
  cp "$work/frames/frame_00000.png" "$5"
}
frame "$work/flip/events.aedat" 0.5s 5ms 3 "$images/sim-thesis-flip-hover.png"
frame "$work/flip/events.aedat" 1.28s 5ms 3 "$images/sim-thesis-flip-mid.png"
"$evmocap" spectrum "$work/flip/events.aedat" --out "$work/spectrum.png" --max-hz 2000 \
  --marks 740,1030,1320,1610 > /dev/null
cp "$work/spectrum.png" "$images/sim-thesis-flip-spectrum.png"

"$evmocap" simulate "$root/scenarios/arena-6.yaml" --out "$work/arena" --duration 1.2
frame "$work/arena/events.raw" 1.0s 20ms 1 "$images/sim-arena-6.png"
echo "pictures written to $images"
