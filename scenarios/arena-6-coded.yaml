# The paper's setup: a Prophesee Gen3 VGA camera on the ceiling, 2.8 m above an arena of
# 183 x 183 cm covered in white foam mats; 6 Tello-class drones
# at 0.5 m and up in 25 cm steps (the paper flies them at 80 cm; distinct heights keep
# their crossing paths apart) flying its Figure 4 patterns (square, circle, lawnmower, cubic spline).
# Each carries four LEDs on top of its motors, facing up. Unlike arena-6, every LED blinks on
# one 4 kHz carrier and is named by a blink code of 10 carrier periods (2.5 ms), each bit saying
# whether the LED flashes in that period. The 24 codes are distinct cyclic words of 4 to 6 set
# bits, so no code reads as another after a phase shift, and none is dark for more than two
# periods in a row, so that every 1 ms window sees each LED.
name: arena-6-coded
description: VGA on the ceiling, six drones whose 24 LEDs share one 4 kHz carrier and are told apart by 10-bit blink codes
seed: 6
duration_s: 10.0
render_rate_hz: 1000

sensor:
  preset: prophesee-gen3-vga
  pose:
    position_m: [0.0, 0.0, 2.8]
    look_at_m: [0.0, 0.0, 0.0]
    up: [0.0, 1.0, 0.0]

lighting:
  ambient_lux: 652

background:            # foam mats, 61 cm tiles
  plane_z_m: 0.0
  texture: checker
  albedo: 0.8
  contrast: 0.05
  tile_m: 0.61

ground_truth:
  box_rate_hz: 50

bodies:
  - name: tello1
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010010111", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010011011", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010011101", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010100111", intensity_lux: 60000, half_angle_deg: 50}
    motion:                   # a 1.2 m square from the corner opposite tello3's start
      type: polyline
      points_m: [[0.6, 0.6, 0.50], [-0.6, 0.6, 0.50], [-0.6, -0.6, 0.50], [0.6, -0.6, 0.50]]
      loop: true
      speed_mps: 0.5
  - name: tello2
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010101011", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010101101", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010110011", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010110101", intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: circle
      centre_m: [0.0, 0.0, 0.75]
      radius_m: 0.45
      period_s: 6.0
  - name: tello3
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011001101", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011010101", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010010011", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010010101", intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: lawnmower
      centre_m: [0.0, 0.0, 1.00]
      width_m: 1.2
      length_m: 1.2
      lanes: 4
      speed_mps: 0.6
      loop: true
  - name: tello4
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010011111", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010101111", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010110111", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010111011", intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: spline
      waypoints_m: [[0.7, -0.7, 1.25], [-0.2, 0.5, 1.25], [0.4, -0.3, 1.25], [0.7, 0.6, 1.25], [0.0, 0.7, 1.25]]
      speed_mps: 0.4
  - name: tello5
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0010111101", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011001111", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011010111", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011011011", intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: circle
      centre_m: [0.2, -0.1, 1.50]
      radius_m: 0.6
      period_s: -8.0
      phase_deg: 90
  - name: tello6
    frame:                    # a Tello-class quadrotor
      arm_length_m: 0.05
      arm_width_m: 0.012
      hub_radius_m: 0.035
      propeller_radius_m: 0.038
      propeller_height_m: 0.012
      blades: 2
      rotor_hz: 250
      frame_albedo: 0.3
      blade_albedo: 0.35
    leds:
      - {id: 0, position_m: [0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011011101", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 1, position_m: [-0.035, 0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011101011", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 2, position_m: [-0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011101101", intensity_lux: 60000, half_angle_deg: 50}
      - {id: 3, position_m: [0.035, -0.035, 0.016], direction: [0, 0, 1], frequency_hz: 4000, code: "0011110101", intensity_lux: 60000, half_angle_deg: 50}
    motion:
      type: figure8
      centre_m: [-0.1, 0.1, 1.75]
      size_m: 1.0
      period_s: 9.0
