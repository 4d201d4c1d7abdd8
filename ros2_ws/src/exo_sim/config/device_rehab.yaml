# The emulated device of the `rehab_device` and `rehab_spastic` scenarios (exo_sim format, read
# by exo_sim.device.load_device_config; what each field does: exo_sim/device.py). Per drive,
# referred to the joint (gearbox output); the torque limits, gear ratios, rotor inertias and
# viscous friction stay those of actuators_rehab.yaml. With a device, the drives' friction is
# this file's stick-slip law (breakaway, sliding, Stribeck velocity) plus the viscous term;
# actuators_rehab.yaml's smooth tanh Coulomb term (2 N m) is not used.
#
# Where each value comes from (a "choice" is this project's, within the range the source gives):
#   rated_torque          the drives' 120 / 80 N m limits are the repeated-peak torque of a
#                         harmonic drive about twice its rated torque (Harmonic Drive CSF
#                         catalogue: CSF-25-100 rated 67 N m, repeated peak 157 N m); rated
#                         60 / 40 N m (choice: half the limit).
#   encoder_bits 17       an FHA-C mini actuator reads 2000 pulses/rev x 4 (quadrature) x gear
#                         ratio 100 = 800,000 counts per output turn (19.6 bits); 17 bits
#                         (131,072 counts, 4.8e-5 rad) is the coarse end of the 17-19 bits of
#                         exoskeleton drives (choice: the harder case). One count per 1 ms
#                         cycle is 0.048 rad/s of reported velocity.
#   velocity_filter_hz    the drive reports the difference of the counts through a first-order
#                         low-pass filter; 200 Hz (choice: drives offer 100-1000 Hz; 200 Hz
#                         cuts the 0.048 rad/s count steps by about 30 % and lags 0.8 ms).
#   delay_cycles 3        EtherCAT with CODESYS SoftMotion: the actual value read in cycle i was
#                         latched at SYNC i-2, and the command computed in cycle i is applied at
#                         SYNC i+1 (2 cycles on the measurement side, 1 on the command side).
#   current_bandwidth_hz  500 Hz first-order current loop (choice: servo drives close it at
#                         0.5-3 kHz; the slow end).
#   breakaway             14-23 % of the rated torque (Harmonic Drive catalogue, back-driving
#                         torque: CSF-17-100 3.3 N m against 24 N m rated, 14 %; CSF-25-50 9 N m
#                         against 39 N m, 23 %); 18 % here: 10.8 N m hip and knee, 7.2 N m ankle.
#   sliding               0.2-0.7 of the breakaway; 0.5 here (5.4 / 3.6 N m).
#   stribeck_velocity     0.1 rad/s: the velocity over which friction falls from breakaway to
#                         sliding, measured on a planetary-gear actuator (0.05-0.15 rad/s), not
#                         on a harmonic drive: no published harmonic-drive value was found.
drives:
  left_hip_aa: &hip
    rated_torque: 60.0
    encoder_bits: 17
    velocity_filter_hz: 200.0
    delay_cycles: 3
    current_bandwidth_hz: 500.0
    breakaway: 10.8
    sliding: 5.4
    stribeck_velocity: 0.1
  left_hip_ei: *hip
  left_hip_fe: *hip
  left_knee_fe: *hip
  left_ankle_fe: &ankle
    rated_torque: 40.0
    encoder_bits: 17
    velocity_filter_hz: 200.0
    delay_cycles: 3
    current_bandwidth_hz: 500.0
    breakaway: 7.2
    sliding: 3.6
    stribeck_velocity: 0.1
  right_hip_aa: *hip
  right_hip_ei: *hip
  right_hip_fe: *hip
  right_knee_fe: *hip
  right_ankle_fe: *ankle
