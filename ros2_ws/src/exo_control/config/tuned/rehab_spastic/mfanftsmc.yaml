# Gains of mfanftsmc for the rehab_spastic scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfanftsmc --scenario rehab_spastic --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 117: objective 29.5475 (max ankle error 16.680 mm, 0.136 s at the torque limit, torque TV 385.8 N m/s per joint, largest joint error 0.09376 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/mfanftsmc.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:24 UTC.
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
    mfanftsmc: {alpha: 0.2845162175956635, sigma1: 0.27517136370733386, sigma2: 24.25169248728097, lambda: 0.0027661417354478,
      E_hat_max: 2.340525937328071e-06, leakage: 0.003127133129556373}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 3.7412214408830167, sigma1: 1.2809250972039217, sigma2: 141.86483433621407, lambda: 6.138225270744234e-05,
      E_hat_max: 1.6431092991946843e-06, leakage: 16.096937130290474}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfanftsmc: {alpha: 0.1277201935919161, sigma1: 0.4151488756569316, sigma2: 111.96004058095915, lambda: 3.197235119531626e-05,
      E_hat_max: 0.016319489014727573, leakage: 0.00659376953584175}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.7329034544857146, sigma1: 13.690917203202272, sigma2: 54.471189135524966, lambda: 7.419941484320552e-06,
      E_hat_max: 0.054239199402277095, leakage: 41.66779168904968}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfanftsmc: {alpha: 2.61723689607545, sigma1: 0.31230450147729255, sigma2: 2.245025530086787, lambda: 0.0005246203829124847,
      E_hat_max: 0.08976771324320179, leakage: 99.14485797496526}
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
