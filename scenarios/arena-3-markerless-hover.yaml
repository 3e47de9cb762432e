# arena-3-markerless with the drones hovering and drifting 2 cm: their bodies make few events.
# The paper's setup: a Prophesee Gen3 VGA camera on the ceiling, 2.8 m above an arena of
# 183 x 183 cm covered in white foam mats; 3 Tello-class drones
# at 0.5 m and up in 25 cm steps (the paper flies them at 80 cm; distinct heights keep
# their crossing paths apart) flying its Figure 4 patterns (square, circle, lawnmower, cubic spline).
name: arena-3-markerless-hover
description: arena-3-markerless with the three drones hovering
seed: 3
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
    motion:                   # hovering: few body events, rotors spinning
      type: hover
      position_m: [0.5, 0.4, 0.5]
      drift_m: 0.02
      drift_hz: 0.3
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
    motion:                   # hovering: few body events, rotors spinning
      type: hover
      position_m: [-0.4, 0.1, 0.75]
      drift_m: 0.02
      drift_hz: 0.3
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
    motion:                   # hovering: few body events, rotors spinning
      type: hover
      position_m: [0.1, -0.5, 1.0]
      drift_m: 0.02
      drift_hz: 0.3
