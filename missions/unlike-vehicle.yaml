# Four drones crossing, flying a vehicle unlike the planners' model: a tilt-limited velocity loop
# with a lagging, underdamped attitude and drag, and 50 ms of link latency nobody told them of.
# Each planner identifies how its drone answers (docs/fly.md); `identify_response: false` shows
# the flight without that.
name: unlike-vehicle
d_safe_m: 0.3
corridor_half_width_m: 0.3
max_speed_mps: 1.0
mocap: truth
max_duration_s: 40
vehicle:
  dynamics: tilt
  tilt_max_deg: 14.3
  attitude_damping: 0.5
  unmodelled_delay_s: 0.05
drones:
  - {name: tello1, start_m: [0.8, 0.0, 0.0], waypoints_m: [[-0.8, 0.0, 0.8]]}
  - {name: tello2, start_m: [-0.4, 0.52, 0.0], waypoints_m: [[0.4, -0.52, 0.8]]}
  - {name: tello3, start_m: [-0.39, -0.52, 0.0], waypoints_m: [[0.39, 0.52, 0.8]]}
  - {name: tello4, start_m: [0.4, 0.52, 0.0], waypoints_m: [[-0.4, -0.52, 0.8]]}
