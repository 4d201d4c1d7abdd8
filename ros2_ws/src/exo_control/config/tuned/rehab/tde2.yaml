# Gains of tde2 for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller tde2 --scenario rehab --trials 150 --seed 1 --workers 1 --start table3 --out DIR
# Seed 1, 150 trials; best trial 143: objective 9.67611 (max ankle error 5.658 mm, 0.034 s at the torque limit, torque TV 1285 N m/s per joint, largest joint error 0.00768 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-19 21:08 UTC.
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
    tde2: {m_bar: 0.6773695917864103, sigma1: 12.509378108004801, sigma2: 6.893297427493292, lambda: 0.06484348973510959,
      E_hat_max: 2.5217752574436894, leakage: 2.0663009380016164}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.0027345662527650944, sigma1: 0.014869886547920545, sigma2: 0.002765953206028375, lambda: 51.44842524539852,
      E_hat_max: 0.030992851688953653, leakage: 30.53815934805478}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.22077805992856267, sigma1: 0.4213565601614062, sigma2: 0.008694124614198299, lambda: 13.079327403849474,
      E_hat_max: 0.0021507637705678517, leakage: 0.3036669835463027}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.17295728726468715, sigma1: 13.660030830887457, sigma2: 0.08399365088044179, lambda: 0.7117592395200673,
      E_hat_max: 0.42896841663309004, leakage: 0.03961255661830618}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.0287721343736564, sigma1: 0.03442773907950052, sigma2: 0.002619571202053399, lambda: 10.546086618696359,
      E_hat_max: 53.61983612443468, leakage: 0.018124467258204137}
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
