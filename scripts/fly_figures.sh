#!/usr/bin/env bash
# Flies randomised missions (scripts/random_mission.py) and prints their figures together.
# usage: scripts/fly_figures.sh [N 50] [MOCAP truth] [D_SAFE_M 0.3] [DRONES 6] [WORKDIR]
# EVMOCAP picks the binary (default build/release/apps/evmocap/evmocap); SAME_HEIGHT=1 flies
# every drone at one height. Each mission's folder stays in WORKDIR.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
n="${1:-50}"
mocap="${2:-truth}"
d_safe="${3:-0.3}"
drones="${4:-6}"
work="${5:-/tmp/evmocap-fly-${mocap}-${drones}-${d_safe}}"
evmocap="${EVMOCAP:-$here/build/release/apps/evmocap/evmocap}"
mkdir -p "$work"
for seed in $(seq 1 "$n"); do
  python3 "$here/scripts/random_mission.py" "$seed" "$drones" "$d_safe" "$mocap" > "$work/mission-$seed.yaml"
  if ! "$evmocap" fly "$work/mission-$seed.yaml" --out "$work/flight-$seed" --force > "$work/flight-$seed.log" 2>&1; then
    echo "seed $seed: $(tail -1 "$work/flight-$seed.log")"
  fi
  printf '\r%d/%d' "$seed" "$n" >&2
done
echo >&2
python3 - "$work" "$n" <<'PY'
import json, statistics, sys
work, n = sys.argv[1], int(sys.argv[2])
rows = []
for seed in range(1, n + 1):
    try:
        rows.append(json.load(open(f"{work}/flight-{seed}/summary.json")))
    except OSError:
        pass
if not rows:
    sys.exit("no flights")
o = [r["boundary_violation_rate"] for r in rows]
t = [r["t_mission_s"] for r in rows if r["completed"]]
print(f"missions {len(rows)}, mocap {rows[0]['mocap']}, {rows[0]['drones']} drones, d_safe {rows[0]['d_safe_m']} m")
print(f"completed {sum(r['completed'] for r in rows)}; d_safe violations {sum(r['d_safe_violations'] for r in rows)}; "
      f"collisions {sum(r['collisions'] for r in rows)}; min separation {min(r['min_separation_m'] for r in rows):.3f} m")
print(f"O mean {statistics.mean(o):.4f}, median {statistics.median(o):.4f}, max {max(o):.4f}")
print(f"T_mission mean {statistics.mean(t):.2f} s, median {statistics.median(t):.2f}, max {max(t):.2f}")
print(f"replanning p99 per mission: median {statistics.median(r['replan_ms']['p99'] for r in rows):.2f} ms, "
      f"max {max(r['replan_ms']['p99'] for r in rows):.2f} ms; infeasible steps {sum(r['infeasible_steps'] for r in rows)}")
print(f"mocap error mean {statistics.mean(r['mocap_error_m']['mean'] for r in rows) * 100:.2f} cm; "
      f"mocap to command p99 {max(r['mocap_to_command_ms']['p99'] for r in rows):.2f} ms (worst mission)")
PY
