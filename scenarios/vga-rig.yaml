# A generalisation case unlike the thesis rig: a VGA sensor 1.3 m from five LEDs not in one
# plane, blinking slower than the thesis' (410-880 Hz, periods up to 2.4 ms, longer than the
# 1 ms weight window).
name: vga-rig
description: Prophesee VGA on the floor, a rig of five non-coplanar LEDs at 410-880 Hz flying a figure-8 at 1.3 m
seed: 11
duration_s: 3.0
render_rate_hz: 2000
sensor:
  preset: prophesee-gen3-vga
  pose:
    position_m: [0.0, 0.0, 0.0]
    look_at_m: [0.0, 0.0, 1.0]
    up: [0.0, 1.0, 0.0]
lighting:
  ambient_lux: 300
background:
  plane_z_m: 3.0
  texture: noise
  albedo: 0.6
  contrast: 0.3
  tile_m: 0.25
bodies:
  - name: rig
    frame:
      arm_length_m: 0.12
      arm_width_m: 0.02
      hub_radius_m: 0.05
      propeller_radius_m: 0.07
      propeller_height_m: 0.03
      blades: 3
      rotor_hz: 120
      blade_albedo: 0.4
    leds:
      - {id: 0, position_m: [ 0.12,  0.0, -0.02], frequency_hz: 410, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 1, position_m: [ 0.0,  0.09, -0.05], frequency_hz: 520, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 2, position_m: [-0.10, 0.0, -0.02], frequency_hz: 630, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 3, position_m: [ 0.0, -0.11, -0.03], frequency_hz: 750, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 4, position_m: [ 0.03, 0.02, -0.09], frequency_hz: 880, half_angle_deg: 45, intensity_lux: 8000}
    motion:
      type: figure8
      centre_m: [0.0, 0.0, 1.3]
      size_m: 0.35
      period_s: 3.0
