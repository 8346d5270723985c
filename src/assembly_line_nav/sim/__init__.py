"""The MuJoCo moving-line simulator core (no rospy): model builder, motors, sensors, stepping.

``line_simulation.LineSimulation`` is the entry point; ``scripts/line_sim`` wires it to ROS.
"""
