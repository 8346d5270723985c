"""assembly_line_nav: navigation of an omnidirectional Rob@Work 3 on moving assembly-line floors.

The modules in this package are plain Python on numpy arrays, with time passed in; none of them
imports rospy. The ROS nodes in ``scripts/`` wire parameters, topics and tf to them.
"""
