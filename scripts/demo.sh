#!/usr/bin/env bash
# The main job on a fresh machine: install, build, then simulate the thesis' flip scenario, draw
# it, track its LEDs into poses, and run evmocap on a real recording. Writes ./evmocap-demo/.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" release
evmocap="$root/build/release/apps/evmocap/evmocap"
data="$root/../shared/data/real"
out="$PWD/evmocap-demo"
mkdir -p "$out"

echo "== evmocap simulate scenarios/thesis-flip.yaml (DVS128, LED-marked quadrotor, six flips)"
"$evmocap" simulate "$root/scenarios/thesis-flip.yaml" --out "$out/thesis-flip" --force
"$evmocap" info "$out/thesis-flip/events.aedat"
"$evmocap" render "$out/thesis-flip/events.aedat" --out "$out/thesis-flip/frames" --window 5ms \
  --every 100ms --frames 80 --scale 3
"$evmocap" spectrum "$out/thesis-flip/events.aedat" --out "$out/thesis-flip/spectrum.png" \
  --max-hz 2000 --marks 740,1030,1320,1610
echo
echo "== evmocap track: LED markers to poses (ground truth in $out/thesis-flip/gt/)"
"$evmocap" track "$out/thesis-flip/events.aedat" --camera "$out/thesis-flip/camera.yaml" \
  --markers "$out/thesis-flip/markers.yaml" --out "$out/thesis-flip-track" --force
echo

recording="$data/prophesee-gen3-sparklers.evt2.raw"
echo "== evmocap info $recording"
"$evmocap" info "$recording"
echo
echo "== evmocap convert: EVT 2.0 -> AEDAT 4 (LZ4) -> EVT 3.0, then compare"
"$evmocap" convert "$recording" "$out/sparklers.aedat4"
"$evmocap" convert "$out/sparklers.aedat4" "$out/sparklers.evt3.raw"
a="$("$evmocap" info "$recording" --json)"
b="$("$evmocap" info "$out/sparklers.evt3.raw" --json)"
echo "original:   $a"
echo "round trip: $b"
if [ "${a#*\"width\"}" = "${b#*\"width\"}" ]; then
  echo "identical figures after two conversions"
else
  echo "the round trip changed the figures" >&2
  exit 1
fi
