#!/usr/bin/env bash
# The main job on a fresh machine: install, build, then `evmocap demo`: simulate the thesis'
# flipping quadrotor, track its LEDs, evaluate the poses against the ground truth and print the
# accuracy beside the thesis' figures. Writes ./evmocap-demo/ (report.html, plots, a clip).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" release
exec "$root/build/release/apps/evmocap/evmocap" demo --scenario "$root/scenarios/thesis-flip.yaml"
