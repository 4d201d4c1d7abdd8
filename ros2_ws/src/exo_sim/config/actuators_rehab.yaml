# Geared drives of the `rehab` scenario (exo_sim format, read by
# exo_sim.actuators.load_actuator_config; see actuators.yaml, the `paper` scenario's drives, for
# the field definitions and for the torque limit, gear ratio, rotor inertia and Coulomb values,
# which are the same here: the same harmonic-drive gearboxes, N = 100 hip/knee, 80 ankle, and
# the same 120 / 120 / 80 N m limits).
#
# What differs: the viscous friction b, taken from the drive model with the motor under
# current (torque) control, as an exoskeleton drive is run:
#   * the drive's current loop makes the motor torque follow the command, so the back-EMF
#     (N^2 kt ke / R, the voltage-mode damping that actuators.yaml adds to reach b > J Kp for
#     the Table 3 gains) does not damp the joint;
#   * what remains is the gearbox's speed-dependent loss (harmonic drive: no-load running
#     torque that grows with input speed, plus bearing and seal drag), lumped as a viscous
#     term referred to the output.
#   joint     b (N m s/rad)  motor side b/N^2   loss at the fast gait's peak speed   top speed at the limit, unloaded
#   (peak reference speeds of gait_rehab.yaml: hip F/E 1.4 / 2.5, knee 2.0 / 3.6, ankle 1.0 / 1.8 rad/s slow / fast)
#   hip (x3)  20             2.0e-3             20 x 2.5 rad/s = 50 N m              120 / 20 = 6 rad/s
#   knee      8              8.0e-4             8 x 3.6 rad/s = 29 N m               120 / 8 = 15 rad/s
#   ankle     1.5            2.3e-4             1.5 x 1.8 rad/s = 2.7 N m            80 / 1.5 = 53 rad/s
#   The hip drives (a larger gearbox size: they carry the whole leg) share one value; the
#   knee and ankle drives are smaller. These are at the upper end of harmonic-drive losses
#   (a 20 % loss of a 120 N m drive at 1.2 rad/s), on purpose: the paper's first-order laws
#   with one-sample TDE have no derivative term and are stable only for Kp < b / J
#   (PAPER_NOTES section 5), so b sets how much proportional gain they can use:
#   Kp < 2.5 (hip A/A, J ~ 8.1), 6.1 (hip E/I, J ~ 3.3), 3.6 (hip F/E, J ~ 5.5),
#   6.7 (knee, J ~ 1.2), 24 (ankle, J ~ 0.063 kg m^2). With Table 3's Kp the MFC is unstable
#   on this plant; the tuned gains (exo_control/config/tuned/rehab/) sit near the bound (mfc:
#   hip F/E Kp 6.0 against 3.6 at the worst-case J; J along the gait is smaller).
#   Found with the in-process experiment: hip F/E b = 20 leaves the drive 6 rad/s of top speed
#   against the 2.5 rad/s the fast gait needs, where actuators.yaml's b = 120 left 1 rad/s.
drives:
  left_hip_aa: &hip_aa
    torque_limit: 120.0
    gear_ratio: 100.0
    rotor_inertia: 6.0e-5     # J_r = 0.6 kg m^2
    viscous: 20.0
    coulomb: 2.0
    coulomb_velocity: 0.02
  left_hip_ei: &hip_ei
    torque_limit: 120.0
    gear_ratio: 100.0
    rotor_inertia: 6.0e-5     # J_r = 0.6 kg m^2
    viscous: 20.0
    coulomb: 2.0
    coulomb_velocity: 0.02
  left_hip_fe: &hip_fe
    torque_limit: 120.0
    gear_ratio: 100.0
    rotor_inertia: 6.0e-5     # J_r = 0.6 kg m^2
    viscous: 20.0
    coulomb: 2.0
    coulomb_velocity: 0.02
  left_knee_fe: &knee_fe
    torque_limit: 120.0
    gear_ratio: 100.0
    rotor_inertia: 5.0e-5     # J_r = 0.5 kg m^2
    viscous: 8.0
    coulomb: 2.0
    coulomb_velocity: 0.02
  left_ankle_fe: &ankle_fe
    torque_limit: 80.0
    gear_ratio: 80.0
    rotor_inertia: 5.0e-6     # J_r = 0.032 kg m^2
    viscous: 1.5
    coulomb: 1.0
    coulomb_velocity: 0.02
  right_hip_aa: *hip_aa
  right_hip_ei: *hip_ei
  right_hip_fe: *hip_fe
  right_knee_fe: *knee_fe
  right_ankle_fe: *ankle_fe

# Passive ankle A/A (no drive): tau = -stiffness (q - rest_angle) - damping qdot.
#   stiffness 30 N m/rad: a centring spring that keeps the foot level; it holds a 1 N m lateral
#   moment at 1.9 deg, well inside the +-10 deg range.
#   damping 1 N m s/rad: with the foot's inertia about the A/A axis (~0.0096 kg m^2 in the URDF)
#   the natural frequency is sqrt(30/0.0096) = 56 rad/s (8.9 Hz) and the damping ratio
#   1 / (2 sqrt(30 * 0.0096)) = 0.93: nearly critically damped, no ringing.
passive:
  left_ankle_aa: &ankle_aa
    stiffness: 30.0
    damping: 1.0
    rest_angle: 0.0
  right_ankle_aa: *ankle_aa
