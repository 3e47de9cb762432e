# A generalisation case unlike the thesis rig: another sensor size and lens, five LEDs not in
# one plane (SQPnP, not IPPE), kilohertz frequencies three times the thesis' and 500 Hz apart.
name: davis-rig
description: DAVIS346 (with lens distortion) on the floor, a rig of five non-coplanar LEDs at 2.1-4.3 kHz flying a figure-8 at 1.3 m
seed: 11
duration_s: 3.0
render_rate_hz: 2000
sensor:
  preset: davis346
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
      - {id: 0, position_m: [ 0.12,  0.0, -0.02], frequency_hz: 2100, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 1, position_m: [ 0.0,  0.09, -0.05], frequency_hz: 2600, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 2, position_m: [-0.10, 0.0, -0.02], frequency_hz: 3100, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 3, position_m: [ 0.0, -0.11, -0.03], frequency_hz: 3700, half_angle_deg: 45, intensity_lux: 8000}
      - {id: 4, position_m: [ 0.03, 0.02, -0.09], frequency_hz: 4300, half_angle_deg: 45, intensity_lux: 8000}
    motion:
      type: figure8
      centre_m: [0.0, 0.0, 1.3]
      size_m: 0.35
      period_s: 3.0
