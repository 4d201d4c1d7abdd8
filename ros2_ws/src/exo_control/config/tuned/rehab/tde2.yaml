# Gains of tde2 for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller tde2 --scenario rehab --trials 150 --seed 1 --workers 2 --start table3 --out DIR
# Seed 1, 150 trials; best trial 137: objective 8.82799 (max ankle error 5.266 mm, 0.045 s at the torque limit, torque TV 986.1 N m/s per joint, largest joint error 0.006902 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Written 2026-12-15 03:38 UTC.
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
    tde2: {m_bar: 0.6239689003001925, sigma1: 9.812929515836643, sigma2: 1.040226290590059, lambda: 0.10415099007247064,
      E_hat_max: 0.228254978172049, leakage: 14.227854776177722}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.016128986730050802, sigma1: 0.7070788563039925, sigma2: 0.001014085593994012, lambda: 5.306785691857585,
      E_hat_max: 10.123788297354933, leakage: 3.1943707735036817}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.040608419201773084, sigma1: 5.880079130114928, sigma2: 0.0019251348829461695, lambda: 44.17368289733954,
      E_hat_max: 0.4503389159169128, leakage: 20.020443103539506}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.14268127670638217, sigma1: 17.316879470830603, sigma2: 0.04225548566279798, lambda: 0.38370454509483004,
      E_hat_max: 43.52325510543201, leakage: 0.016607308150901133}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.011755356232447953, sigma1: 0.03493013004099446, sigma2: 0.002332285746489938, lambda: 26.008668858092104,
      E_hat_max: 0.1255823382003042, leakage: 0.016936824463775424}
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
