"""
Gait reference of the exoskeleton.

Periodic gait reference (planned ankle path through IK) with the slow-to-fast mode switch of
eqs. (25)-(26), and its ROS 2 node.
"""
