# The assembly hall as a factory's map might hand it over: assembly_hall.yaml with the line
# drawn 5 cm to the left (+y) of where the belt really is, so its left edge is 5 cm out and its
# right edge 5 cm in. The scenario line_edge gives it to the stack (experiments/line_edge_sim.launch)
# while line_sim simulates the true hall.
# All coordinates are in the `map` frame (REP 105), metres and degrees.
frame_id: map

# The moving line (belt): a rectangle whose surface moves along its length.
line:
  center: [0.0, 0.05]       # m, centre of the belt as mapped (the belt's is [0.0, 0.0])
  length: 40.0              # m, along the direction of motion
  width: 1.5                # m, across it
  yaw_deg: 0.0              # direction of motion, degrees from map +x (CCW)

# Static walls and fixed obstacles the S300 scanners see: boxes [cx, cy, size_x, size_y, yaw_deg],
# 1.0 m tall.
walls:
  - [0.0, 8.0, 30.0, 0.2, 0.0]      # north wall
  - [0.0, -8.0, 30.0, 0.2, 0.0]     # south wall
  - [-15.0, 0.0, 0.2, 16.2, 0.0]    # west wall (the belt runs under it)
  - [15.0, 0.0, 0.2, 16.2, 0.0]     # east wall
obstacles:
  - [-4.0, 3.5, 0.6, 0.6, 0.0]      # pillar
  - [3.0, -3.0, 0.6, 0.6, 0.0]      # pillar
  - [5.5, 4.0, 1.2, 0.8, 20.0]      # part cart
  - [-6.5, -4.5, 2.0, 0.8, 0.0]     # workbench
  - [9.0, 2.5, 0.4, 3.0, 0.0]       # rack
  - [-10.0, 5.5, 1.5, 1.5, 45.0]    # cabinet

# Car bodies riding on the belt: [x along the belt from its centre (m), length, width, height].
cars: []
