"""The ROS nodes, one module each with a main(): parameters, topics, tf and timers wired to the
core. scripts/<node> runs main().
"""
