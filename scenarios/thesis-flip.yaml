# The thesis experiment: a DVS128 on the floor looking up at an AR.Drone 2.0 about 1 m
# above it. Four infrared LEDs face down, one under each rotor, on a 20 cm square, blinking at
# 740, 1030, 1320 and 1610 Hz (50 % duty). The drone hovers, then flips sideways six times
# (0.56 s each, the thesis' mean). The LEDs' narrow emission cone hides them for part of
# each flip, as it did in the thesis.
name: thesis-flip
description: DVS128 on the floor, one quadrotor with four LEDs at 1 m, hover then six flips
seed: 1
duration_s: 8.5
render_rate_hz: 2000

sensor:
  preset: dvs128
  pose:
    position_m: [0.0, 0.0, 0.05]
    look_at_m: [0.0, 0.0, 1.0]
    up: [0.0, 1.0, 0.0]

lighting:
  ambient_lux: 400

background:            # the lab ceiling
  plane_z_m: 3.0
  texture: noise
  albedo: 0.6
  contrast: 0.35
  tile_m: 0.25

bodies:
  - name: ardrone
    frame:
      arm_length_m: 0.1414      # rotor axes on the LEDs' 20 cm square
      arm_width_m: 0.02
      hub_radius_m: 0.06
      propeller_radius_m: 0.09
      propeller_height_m: 0.03
      blades: 2
      rotor_hz: 55
      blade_albedo: 0.4
    leds:
      - {id: 0, position_m: [ 0.1,  0.1, -0.02], frequency_hz: 740,  half_angle_deg: 30, intensity_lux: 8000, spot_sigma_px: 0.55}
      - {id: 1, position_m: [-0.1,  0.1, -0.02], frequency_hz: 1030, half_angle_deg: 30, intensity_lux: 8000, spot_sigma_px: 0.55}
      - {id: 2, position_m: [-0.1, -0.1, -0.02], frequency_hz: 1320, half_angle_deg: 30, intensity_lux: 8000, spot_sigma_px: 0.55}
      - {id: 3, position_m: [ 0.1, -0.1, -0.02], frequency_hz: 1610, half_angle_deg: 30, intensity_lux: 8000, spot_sigma_px: 0.55}
    motion:
      type: hover
      position_m: [0.0, 0.0, 1.1]
      drift_m: 0.03
      drift_hz: 0.4
      yaw_deg: 10
      flips:
        first_s: 1.0
        interval_s: 1.2
        count: 6
        duration_s: 0.56
        axis: [1, 0, 0]
        drop_m: 0.15
