# Gains of tde2 for the rehab_device scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller tde2 --scenario rehab_device --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 79: objective 28.3942 (max ankle error 21.337 mm, 0.059 s at the torque limit, torque TV 447.8 N m/s per joint, largest joint error 0.04982 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/tde2.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:28 UTC.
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
    tde2: {m_bar: 0.0016956501320046222, sigma1: 0.05993340191715896, sigma2: 1.5819758757346694, lambda: 12.367154682588316,
      E_hat_max: 0.8040141736311316, leakage: 9.877865289033133}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.03534127386348982, sigma1: 1.5033390766875934, sigma2: 0.01765103079369138, lambda: 0.06706159533097746,
      E_hat_max: 0.14222524203212705, leakage: 0.005443050553040089}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.015186867583886482, sigma1: 0.9074258864683417, sigma2: 0.0024992506156779606, lambda: 20.021785602059364,
      E_hat_max: 4.121248605254266, leakage: 87.7357829135097}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.007782492924497154, sigma1: 77.17464659177435, sigma2: 0.049817891520462704, lambda: 2.9671488370375965,
      E_hat_max: 28.621932167920438, leakage: 5.740908442614978}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.004541414955588014, sigma1: 0.20677585180130936, sigma2: 0.01332687082590955, lambda: 1.060238154709193,
      E_hat_max: 7.400208484612516, leakage: 0.3003456352524314}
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
