#!/usr/bin/env bash
# The io benchmarks, as docs/performance.md reports them: each benchmark 9 times per run, 3 runs,
# the median of the three run medians; then the peak memory of `evmocap info` on a 2.1 GB file.
# Usage: scripts/bench.sh [filter regex]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/scripts/build.sh" release > /dev/null
bench="$root/build/release/bench/bench_io"
filter="${1:-.}"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
for run in 1 2 3; do
  "$bench" --benchmark_filter="$filter" --benchmark_repetitions=9 --benchmark_report_aggregates_only=true \
    --benchmark_min_time=0.3 2>/dev/null | grep '_median' > "$out/run$run.txt"
done
echo "| benchmark | M events/s (median of 3 runs of 9) |"
echo "|---|---|"
cat "$out"/run*.txt | awk '{
    name = $1; sub(/_median$/, "", name)
    for (i = 1; i <= NF; ++i) if ($i ~ /^items_per_second=/) { v = $i; sub(/items_per_second=/, "", v) }
    scale = 1
    if (v ~ /G\/s$/) scale = 1000; else if (v ~ /k\/s$/) scale = 0.001
    sub(/[kMG]?\/s$/, "", v)
    values[name] = values[name] " " v * scale
  } END {
    for (name in values) {
      n = split(substr(values[name], 2), a, " ")
      for (i = 1; i <= n; ++i) for (j = i + 1; j <= n; ++j) if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }
      printf "| %s | %.1f |\n", name, a[int((n + 1) / 2)]
    }
  }' | sort
if [ "$filter" = "." ]; then
  echo
  echo "peak memory of evmocap info on a 2.1 GB EVT 3.0 file:"
  "$root/build/release/tests/integration/evmocap_large_file_test" 2>/dev/null | grep '\[ info \]'
fi
