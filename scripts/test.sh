#!/usr/bin/env bash
# Every test on a fresh machine: install, build (release), run the whole ctest suite,
# including the 2 GB constant-memory test (label "large").
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" release
cd "$root"
ctest --preset release
