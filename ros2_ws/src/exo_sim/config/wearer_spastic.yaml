# The wearer of the exoskeleton: passive joint moments of both legs and a spastic stretch reflex
# of the ankle plantarflexors (exo_sim format, read by exo_sim.wearer.load_wearer_config; the
# model and its conventions are documented in exo_sim/wearer.py).
#
# Sources
#   * Passive moments: Riener R, Edrich T (1999), "Identification of passive elastic joint
#     moments in the lower extremities", J Biomech 32:539-544: the double-exponential model of
#     hip, knee and ankle (coefficients in wearer.py, not here: they are the published fit).
#   * Spasticity as a velocity-dependent increase of the tonic stretch reflex: Lance JW (1980),
#     in Spasticity: disordered motor control; the reflex structure (a velocity threshold and a
#     loop delay) after Kim, Eom, Hase (2011), J Biomech Sci Eng 6:135.
#   * Calibration targets: Chung SG, van Rey E, Bai Z, Roth EJ, Zhang LQ (2004), Arch Phys Med
#     Rehabil 85:1638: ankle resistance torque at 10 deg dorsiflexion, 9.51 +- 4.79 N m in
#     spastic ankles and 6.21 +- 3.64 N m in controls (the means are used).
#
# What is this project's modelling choice, not a measured value: the calibration velocity
# (60 deg/s, a common isokinetic stretch velocity of spasticity tests), the threshold's mean (20 deg/s), standard deviation (5 deg/s) and minimum
# (5 deg/s), the loop delay (40 ms, of the order of the soleus short-latency reflex), the
# activation time constant (20 ms), the stride hysteresis (0.2 rad/s), and calibrating the
# reflex gain so that the reflex adds the spastic-minus-control difference of Chung et al. in a
# constant-velocity stretch at 60 deg/s with the threshold at its mean (the passive part
# supplying the controls' 6.21 N m at the knee angle where Riener-Edrich gives it, ~49 deg).
# The gain this gives is 4.73 N m s/rad (0.0825 N m per deg/s). Calibrated at 30 deg/s instead,
# it would be 18.9 N m s/rad: behind the 40 ms delay, a delayed damper 4x stronger than the
# ankle's inertia can follow (G delay / J ~ 8 against ~1.6 for a free ankle), which made the
# left ankle clonic and drove it to its limit under every first-order law with rehab's gains.

# Spastic legs: a hemiparetic wearer, the left leg spastic, the right leg the within-run control
# ([] = no reflex, [left, right] = both).
spastic_legs: [left]

# Multipliers of the Riener-Edrich moments, per joint type, both legs (optional; default 1.0).
passive_scale:
  hip_fe: 1.0
  knee_fe: 1.0
  ankle_fe: 1.0

reflex:
  gain_scale: 1.0                  # x the calibrated gain (optional; default 1.0; study sweep 0..2)
  delay: 0.040                     # s, loop delay: a whole number of simulator steps (choice)
  activation_time_constant: 0.020  # s, first-order muscle activation; 0 = none (choice)
  threshold_mean_deg_s: 20.0       # deg/s, velocity threshold, redrawn every stride (choice)
  threshold_std_deg_s: 5.0         # deg/s (choice; 0 = a fixed threshold)
  threshold_min_deg_s: 5.0         # deg/s, draws are clipped below at this value, > 0 (choice)
  stride_hysteresis: 0.2           # rad/s, a stride starts at hip F/E velocity > +h after < -h

calibration:
  dorsiflexion_deg: 10.0           # Chung et al. 2004: resistance measured at 10 deg dorsiflexion
  target_nm: 9.51                  # N m, spastic ankles (Chung et al. 2004, mean)
  control_nm: 6.21                 # N m, controls (Chung et al. 2004, mean)
  stretch_velocity_deg_s: 60.0     # deg/s, constant stretch velocity of the calibration (choice)
