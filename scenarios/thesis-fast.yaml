# The thesis rig (see thesis-flip.yaml) with the drone flying a figure-8 over the camera at
# up to 1.4 m/s, tilting into its turns: fast translation for a 128 x 128 sensor.
name: thesis-fast
description: DVS128 on the floor, one quadrotor with four LEDs flying a fast figure-8 at 1 m
seed: 1
duration_s: 5.0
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
      type: figure8
      centre_m: [0.0, 0.0, 1.1]
      size_m: 0.8
      period_s: 1.8
      yaw_deg: 10
