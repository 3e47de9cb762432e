#!/usr/bin/env bash
# The AddressSanitizer + UBSan build (clang): every test except "large", the accuracy runs
# (label pose_accuracy and the end-to-end accuracy tests the asan test preset in
# CMakePresets.json names: under ASan each takes half a minute to four; the release pass runs
# them) and the whole demo (two minutes; its simulation, tracking, evaluation and rendering run
# in their own tests), then a short run of each libFuzzer target from generated seeds.
# Usage: scripts/sanitize.sh [seconds per fuzz target]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-15}"
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh" asan
cd "$root"
ctest --preset asan

build="$root/build/asan/fuzz"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
"$build/evmocap_fuzz_seeds" "$work/seeds"
# Two targets at a time (one per core); each writes its own log and result, reported in order.
fuzz_one() {
  local name="$1"
  mkdir -p "$work/corpus/$name"
  if "$build/$name" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
       -artifact_prefix="$work/$name-" -print_final_stats=1 \
       "$work/corpus/$name" "$work/seeds/$name" > "$work/$name.log" 2>&1; then
    echo ok > "$work/$name.result"
  else
    echo failed > "$work/$name.result"
  fi
}
jobs_at_once="$(nproc)"
for target in "$work"/seeds/*; do
  fuzz_one "$(basename "$target")" &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs_at_once" ]; do wait -n || true; done
done
wait
failed=0
for target in "$work"/seeds/*; do
  name="$(basename "$target")"
  if [ "$(cat "$work/$name.result" 2>/dev/null)" = ok ]; then
    runs="$(grep -m1 'stat::number_of_executed_units' "$work/$name.log" | awk '{print $2}')"
    echo "fuzz $name: ${runs:-?} runs in ${seconds} s, no failure"
  else
    echo "fuzz $name: FAILED" >&2
    grep -E "ERROR|SUMMARY|runtime error" "$work/$name.log" | head -5 >&2
    cp "$work/$name"-* "$root/build/asan/" 2>/dev/null || true
    failed=1
  fi
done
exit "$failed"
