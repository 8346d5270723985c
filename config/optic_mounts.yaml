# The four downward PX4Flow optic-flow sensors: where they are mounted on the robot. The one
# source of these numbers (part of the robot description, like urdf/rob_work3.urdf.xacro):
#   - urdf/optic_flow_sensors.urdf.xacro (macro optic_flow_sensors) turns them into the links
#     optic_fl/bl/br/fr; urdf/rob_work3.urdf.xacro includes it, and so can a robot's own
#     description (cob's raw3: see docs/deploy_rob_work3.md);
#   - launch/optic_frames.launch publishes them as static transforms for a robot whose
#     description we cannot edit (bringup.launch optic_frames:=true).
# Each mount: xyz (m) of the optic frame in `parent`, rpy_deg (degrees, URDF fixed-axis roll,
# pitch, yaw). The optic frames look down: x forward, y right, z down (roll 180); z is the lens
# height above the floor (base_footprint), which px4flow_node takes as h.
parent: base_link
mounts:
  optic_fl: {xyz: [0.515, 0.285, 0.184], rpy_deg: [180, 0, 0]}
  optic_bl: {xyz: [-0.515, 0.285, 0.184], rpy_deg: [180, 0, 0]}
  optic_br: {xyz: [-0.515, -0.285, 0.184], rpy_deg: [180, 0, 0]}
  optic_fr: {xyz: [0.515, -0.285, 0.184], rpy_deg: [180, 0, 0]}
