# Gains of nftsmc for the rehab_spastic scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller nftsmc --scenario rehab_spastic --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 144: objective 38.4011 (max ankle error 20.973 mm, 0.092 s at the torque limit, torque TV 253.4 N m/s per joint, largest joint error 0.1508 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/nftsmc.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:18 UTC.
version: 1
defaults:
  p: 5
  l: 3
  phi: 1.8
  lambda: 1.0
  E: 5.0
  E_hat0: 0.0
  E_hat_max: .inf
  leakage: 0.0
  dead_zone: 0.0
  tde2: {sigma1: 1.0, sigma2: 0.1, phi: 1.8, gamma: 1.6666666666666667, lambda: 10.0, E_hat0: 0.0, E_hat_max: .inf,
    leakage: 0.0, dead_zone: 0.0}
columns:
  hip_aa:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 15.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    nftsmc: {alpha: 0.01516838726589533, sigma1: 239.70218149916042, sigma2: 13.848939870084179, lambda: 1.8887261455841793e-05,
      E: 1.2531961032838141e-06}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 0.761089251052694, sigma1: 9.250811644935684, sigma2: 66.52115689226349, lambda: 9.223646833234623e-06,
      E: 3.204201947069674e-06}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    nftsmc: {alpha: 0.17283019861406118, sigma1: 0.530696476266697, sigma2: 88.749441340171, lambda: 0.027204612598994083,
      E: 0.0003970453850733333}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 0.8994308457089416, sigma1: 11.664575264843057, sigma2: 97.30956109084083, lambda: 1.1605188601555074e-06,
      E: 0.015351415722711904}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    nftsmc: {alpha: 6.157875863075341, sigma1: 0.22493979570265998, sigma2: 1.4716447488486648, lambda: 0.0687521554816479,
      E: 0.04724220838363201}
joints:
  left_hip_aa: {}
  left_hip_ei: {}
  left_hip_fe: {}
  left_knee_fe: {}
  left_ankle_fe: {}
  right_hip_aa: {}
  right_hip_ei: {}
  right_hip_fe: {}
  right_knee_fe: {}
  right_ankle_fe: {}
