# Three drones flying towards each other across the arena (the paper's Figure 10, bottom),
# under the ceiling VGA camera, with the LED mocap.
name: crossing-3
seed: 1
d_safe_m: 0.3
corridor_half_width_m: 0.3
max_speed_mps: 1.0
mocap: markers
drones:
  - name: tello1
    start_m: [-0.8, 0.0, 0.0]
    waypoints_m: [[0.8, 0.0, 0.8]]
  - name: tello2
    start_m: [0.6, 0.6, 0.0]
    waypoints_m: [[-0.6, -0.6, 0.8]]
  - name: tello3
    start_m: [0.6, -0.6, 0.0]
    waypoints_m: [[-0.6, 0.6, 0.8]]
