# The thesis' flip in a hostile room: the lamps flicker with the mains (the lit ceiling blinks
# at 100 Hz, 8 % deep), 300 pixels are hot, and background noise is ten times the preset's.
# What must not change: the LEDs are found, the poses stay within the flip targets. (At 12 %
# depth the flicker alone outruns the DVS128's read-out, which then drops a fifth of the
# events and delays the rest by up to 5 ms; LED periods cannot be measured through that.)
name: thesis-hostile
description: thesis-flip under flickering mains light with 300 hot pixels and ten times the background noise
seed: 1
duration_s: 8.5
render_rate_hz: 2000

sensor:
  preset: dvs128
  noise:
    leak_hz: 1.0          # ten times the preset's background activity
    shot_hz: 1.0
    hot_pixels: 300       # 1.8 % of the sensor fires on its own, 300 times a second each
  pose:
    position_m: [0.0, 0.0, 0.05]
    look_at_m: [0.0, 0.0, 1.0]
    up: [0.0, 1.0, 0.0]

lighting:
  ambient_lux: 400
  flicker_hz: 100         # 50 Hz mains: every pixel of the lit scene blinks at 100 Hz
  flicker_depth: 0.08    # about 100 k events/s of flicker; deeper saturates the read-out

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
