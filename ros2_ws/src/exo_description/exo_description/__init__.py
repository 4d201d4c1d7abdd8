"""
Description of the 12-DOF lower-limb exoskeleton.

URDF, modified D-H geometry and kinematics (FK, closed-form IK) of the 12-DOF lower-limb
exoskeleton.
"""
