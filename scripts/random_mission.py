#!/usr/bin/env python3
"""Writes a randomised mission of drones on crossing paths in the paper's arena.

usage: random_mission.py SEED [DRONES 6] [D_SAFE_M 0.3] [MOCAP truth] > mission.yaml

Each drone starts on the ground near the arena's edge and flies through the middle to the far
side, by one waypoint near the centre, at a height of its own between 0.7 and 1.1 m (or all at
0.9 m with SAME_HEIGHT=1 in the environment). Starts and goals stay where the ceiling camera
sees a drone at that height (|x| <= 1.0 m, |y| <= 0.72 m); ARENA_SCALE=2.5 makes the arena that
much larger (room for 20 drones, beyond the camera's view: fly it on the truth).
"""
import math
import os
import random
import sys

seed = int(sys.argv[1])
drones = int(sys.argv[2]) if len(sys.argv) > 2 else 6
d_safe = float(sys.argv[3]) if len(sys.argv) > 3 else 0.3
mocap = sys.argv[4] if len(sys.argv) > 4 else "truth"
same_height = os.environ.get("SAME_HEIGHT") == "1"
rng = random.Random(seed)

scale = float(os.environ.get("ARENA_SCALE", "1"))
half_x, half_y = 1.0 * scale, 0.72 * scale
spacing = max(2.2 * 0.088, d_safe + 0.15)


def on_edge(angle):
    # The point of the arena's rectangle in direction `angle` from the centre.
    c, s = math.cos(angle), math.sin(angle)
    scale = min(half_x / max(abs(c), 1e-9), half_y / max(abs(s), 1e-9))
    return c * scale, s * scale


starts, goals = [], []
base = rng.uniform(0, 2 * math.pi)
for i in range(drones):
    for _ in range(1000):
        angle = base + 2 * math.pi * i / drones + rng.uniform(-0.3, 0.3)
        start = on_edge(angle)
        start = (start[0] * rng.uniform(0.85, 1.0), start[1] * rng.uniform(0.85, 1.0))
        if all(math.dist(start, s) > spacing for s in starts):
            break
    goal_angle = angle + math.pi + rng.uniform(-0.6, 0.6)
    for _ in range(1000):
        goal = on_edge(goal_angle)
        goal = (goal[0] * rng.uniform(0.8, 1.0), goal[1] * rng.uniform(0.8, 1.0))
        if all(math.dist(goal, g) > spacing for g in goals):
            break
        goal_angle += 0.1
    starts.append(start)
    goals.append(goal)

print(f"# Randomised mission {seed}: {drones} drones on crossing paths (scripts/random_mission.py).")
print(f"name: random-{drones}-{seed}")
print(f"seed: {seed}")
print(f"d_safe_m: {d_safe}")
print("corridor_half_width_m: 0.3")
print("max_speed_mps: 1.0")
print(f"mocap: {mocap}")
print("max_duration_s: 90")
print("drones:")
for i, (start, goal) in enumerate(zip(starts, goals)):
    height = 0.9 if same_height else round(rng.uniform(0.7, 1.1), 2)
    middle = (rng.uniform(-0.25, 0.25) * scale, rng.uniform(-0.2, 0.2) * scale)
    print(f"  - name: tello{i + 1}")
    print(f"    start_m: [{start[0]:.3f}, {start[1]:.3f}, 0.0]")
    print(f"    waypoints_m: [[{middle[0]:.3f}, {middle[1]:.3f}, {height}], "
          f"[{goal[0]:.3f}, {goal[1]:.3f}, {height}]]")
