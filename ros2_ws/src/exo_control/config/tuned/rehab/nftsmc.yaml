# Gains of nftsmc for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller nftsmc --scenario rehab --trials 150 --seed 1 --workers 2 --start table3 --out DIR
# Seed 1, 150 trials; best trial 148: objective 13.3246 (max ankle error 10.130 mm, 0.000 s at the torque limit, torque TV 284.4 N m/s per joint, largest joint error 0.02626 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Written 2026-12-15 03:53 UTC.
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
    nftsmc: {alpha: 0.15046575799449927, sigma1: 27.80886850044674, sigma2: 125.14456996131585, lambda: 0.004146558640463467,
      E: 0.02013195044420458}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 0.90371245291456, sigma1: 98.81685934803923, sigma2: 25.861110266935622, lambda: 1.2233658373927398e-06,
      E: 0.003277118352212744}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    nftsmc: {alpha: 0.08455563628424213, sigma1: 0.160511584193551, sigma2: 262.6704309635795, lambda: 1.2417867919252232e-06,
      E: 0.0005004188400080893}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 0.3390078441116223, sigma1: 2.2212504770453396, sigma2: 116.95212064021653, lambda: 4.275760907379997e-06,
      E: 0.00024705004856981756}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    nftsmc: {alpha: 4.384777444469474, sigma1: 8.527623106517696, sigma2: 1.2280299624842075, lambda: 0.005641971187535589,
      E: 0.02291534207166299}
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
