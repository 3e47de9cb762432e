#!/usr/bin/env bash
# Every test on a fresh machine: install, build (release), run the whole ctest suite,
# including the 2 GB constant-memory test (label "large").
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" release
cd "$root"
ctest --preset release
# The main job, whole, as the README's first command runs it (its table is in the README).
demo_out="$(mktemp -d)"
trap 'rm -rf "$demo_out"' EXIT
"$root/build/release/apps/evmocap/evmocap" demo --scenario "$root/scenarios/thesis-flip.yaml" \
  --out "$demo_out/evmocap-demo"
