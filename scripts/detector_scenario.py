#!/usr/bin/env python3
# A randomised marker-less scenario for training and testing the CNN detector (domain
# randomisation): a Prophesee VGA sensor 2-3.6 m above the floor, tilted up to about 10 deg and
# turned any way, its focal length 0.8-1.3 times the preset's, sometimes with barrel distortion;
# 15-1500 lux, sometimes 100 Hz mains flicker; a noise, checker, hard-edged blobs or uniform floor
# of any albedo and contrast; more or less sensor noise (up to 5 Hz a pixel) and hot pixels
# blinking at 150-1500 Hz; a shaking mount (1-14 Hz) in a third of them; 1-10 drones of random
# size (arms 4-12 cm, propellers 0.55-0.9 arm lengths; with `wide`, arms 3-14 cm and propellers
# 0.35-0.9 arm lengths, their discs well apart; 2 or 3 blades at 80-320 rev/s; a fifth of them
# hexacopters, a few octocopters) and brightness at distinct heights, flying circles, figure-8s,
# polylines, lawnmowers, splines or hovering; in a third of the scenarios every drone also carries
# four blinking LEDs.
# Usage: detector_scenario.py SEED [DURATION_S (3)] [wide] > scenario.yaml
# Standard library only.
import random
import sys


def main():
    seed = int(sys.argv[1])
    duration = float(sys.argv[2]) if len(sys.argv) > 2 else 3.0
    wide = len(sys.argv) > 3 and sys.argv[3] == "wide"
    r = random.Random(seed)
    u = r.uniform

    def log_uniform(a, b):
        return a * (b / a) ** r.random()

    def vec(v):
        return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"

    height = u(2.0, 3.6)
    tilt = u(0.0, 0.18) * height
    out = []
    w = out.append
    w(f"name: detector-random-{seed}")
    w("description: a randomised marker-less scene (scripts/detector_scenario.py)")
    w(f"seed: {seed}")
    w(f"duration_s: {duration}")
    w("render_rate_hz: 1000")
    w("sensor:")
    w("  preset: prophesee-gen3-vga")
    focal = 533.3 * u(0.8, 1.3)
    w("  camera:")
    w(f"    fx_px: {focal:.1f}")
    w(f"    fy_px: {focal * u(0.98, 1.02):.1f}")
    w(f"    cx_px: {320 + u(-12, 12):.1f}")
    w(f"    cy_px: {240 + u(-12, 12):.1f}")
    if r.random() < 0.3:
        w("    distortion_model: plumb_bob")
        w(f"    distortion_coefficients: [{u(-0.25, 0.0):.3f}, {u(0.0, 0.05):.3f}, 0.0, 0.0, 0.0]")
    angle = u(0, 6.2832)
    import math
    w("  pose:")
    w(f"    position_m: {vec([u(-0.2, 0.2), u(-0.2, 0.2), height])}")
    w(f"    look_at_m: {vec([tilt * math.cos(angle), tilt * math.sin(angle), 0.0])}")
    turn = u(0, 6.2832)
    w(f"    up: {vec([math.cos(turn), math.sin(turn), 0.0])}")
    if r.random() < 0.33:
        w("  motion:")
        w(f"    amplitude_deg: {u(0.1, 0.6):.2f}")
        w(f"    amplitude_m: {u(0.0, 0.004):.4f}")
        w(f"    frequency_hz: {u(1.0, 14.0):.2f}")
    w("  noise:")
    w(f"    leak_hz: {log_uniform(0.05, 4.0):.3f}")
    w(f"    shot_hz: {log_uniform(0.05, 1.0):.3f}")
    w(f"    hot_pixels: {r.choice([0, 0, 5, 20, 60, 150])}")
    w(f"    hot_pixel_hz: {log_uniform(150, 1500):.0f}")
    w("lighting:")
    w(f"  ambient_lux: {log_uniform(15, 1500):.1f}")
    if r.random() < 0.15:
        w("  flicker_hz: 100")
        w(f"  flicker_depth: {u(0.03, 0.12):.3f}")
    w("background:")
    w("  plane_z_m: 0.0")
    texture = r.choice(['noise', 'checker', 'blobs', 'blobs', 'uniform'])
    w(f"  texture: {texture}")
    w(f"  albedo: {u(0.15, 0.9):.2f}")
    w(f"  contrast: {u(0.0, 0.6 if texture == 'blobs' else 0.4):.2f}")
    w(f"  tile_m: {log_uniform(0.03, 0.8):.3f}")
    w("ground_truth:")
    w("  box_rate_hz: 50")
    w("bodies:")
    drones = r.choice([1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 8, 10])
    heights = sorted(r.sample(range(0, 12), drones))
    leds = r.random() < 0.33
    frequency = 500
    reach = 0.3 * height  # the floor's half-width in view, about
    for i, level in enumerate(heights):
        z = 0.3 + level * (height - 1.3) / 11.0  # 0.3 m up to 1 m below the camera
        arm = u(0.03, 0.14) if wide else u(0.04, 0.12)
        w(f"  - name: drone{i + 1}")
        w("    frame:")
        w(f"      rotors: {r.choice([4] * 15 + [6] * 4 + [8])}")
        w(f"      arm_length_m: {arm:.3f}")
        w(f"      arm_width_m: {u(0.008, 0.02):.3f}")
        w(f"      hub_radius_m: {u(0.5, 0.9) * arm:.3f}")
        # Wide: rotor discs touching or well apart.
        w(f"      propeller_radius_m: {u(0.35 if wide else 0.55, 0.9) * arm:.3f}")
        w(f"      propeller_height_m: {u(0.008, 0.02):.3f}")
        w(f"      blades: {r.choice([2, 2, 3])}")
        w(f"      rotor_hz: {u(80, 320):.0f}")
        w(f"      frame_albedo: {u(0.05, 0.7):.2f}")
        w(f"      blade_albedo: {u(0.1, 0.7):.2f}")
        if leds:
            w("    leds:")
            for k, (x, y) in enumerate([(1, 1), (-1, 1), (-1, -1), (1, -1)]):
                w(f"      - id: {k}")
                w(f"        position_m: {vec([x * arm * 0.7, y * arm * 0.7, 0.01])}")
                w("        direction: [0.0, 0.0, 1.0]")
                w(f"        frequency_hz: {frequency}")
                frequency += 137
        kind = r.choice(["circle", "circle", "figure8", "polyline", "lawnmower", "spline",
                         "hover"])
        centre = [u(-0.5, 0.5) * reach, u(-0.5, 0.5) * reach, z]
        w("    motion:")
        w(f"      type: {kind}")
        if kind == "circle":
            w(f"      centre_m: {vec(centre)}")
            w(f"      radius_m: {u(0.15, 0.9) * reach:.3f}")
            w(f"      period_s: {r.choice([-1, 1]) * u(3.0, 12.0):.2f}")
            w(f"      phase_deg: {u(0, 360):.0f}")
        elif kind == "figure8":
            w(f"      centre_m: {vec(centre)}")
            w(f"      size_m: {u(0.3, 1.2) * reach:.3f}")
            w(f"      period_s: {u(5.0, 14.0):.2f}")
            w(f"      phase_deg: {u(0, 360):.0f}")
        elif kind == "lawnmower":
            w(f"      centre_m: {vec(centre)}")
            w(f"      width_m: {u(0.4, 1.2) * reach:.3f}")
            w(f"      length_m: {u(0.4, 1.2) * reach:.3f}")
            w(f"      lanes: {r.randint(2, 5)}")
            w(f"      speed_mps: {u(0.2, 1.0):.2f}")
            w("      loop: true")
        elif kind in ("polyline", "spline"):
            points = [[u(-0.9, 0.9) * reach, u(-0.9, 0.9) * reach, z] for _ in range(r.randint(3, 5))]
            w(f"      {'points_m' if kind == 'polyline' else 'waypoints_m'}: [" +
              ", ".join(vec(p) for p in points) + "]")
            w(f"      speed_mps: {u(0.2, 1.2):.2f}")
            if kind == "polyline":
                w("      loop: true")
        else:
            w(f"      position_m: {vec(centre)}")
            w(f"      drift_m: {u(0.005, 0.05):.3f}")
    print("\n".join(out))


if __name__ == "__main__":
    main()
