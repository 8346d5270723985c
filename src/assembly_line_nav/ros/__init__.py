"""The ROS side of the core: what a running stack is checked against, rviz marker geometry, node
entry points.
"""
