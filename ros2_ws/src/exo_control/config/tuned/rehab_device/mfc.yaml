# Gains of mfc for the rehab_device scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfc --scenario rehab_device --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 135: objective 36.5663 (max ankle error 22.942 mm, 0.278 s at the torque limit, torque TV 387.6 N m/s per joint, largest joint error 0.07289 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/mfc.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:11 UTC.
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
    mfc: {alpha: 0.0034008266333839503, Kp: 0.41284372238735845, Ki: 0.7314678905733317}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfc: {alpha: 0.03205373505800686, Kp: 71.74142586894415, Ki: 5.922045499103469}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfc: {alpha: 0.1338615554011234, Kp: 3.594736966237252, Ki: 9.722956344079563}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfc: {alpha: 0.9406712596785654, Kp: 1.9737412043399887, Ki: 0.003963572131488899}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfc: {alpha: 6.0552995579083255, Kp: 5.465540267544905, Ki: 2.614746291820644}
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
