"""
Simulator of the exoskeleton.

PyBullet plant of the exoskeleton (fixed pelvis, geared actuator model) and its ROS 2 simulator
node.
"""
