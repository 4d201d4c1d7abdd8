# Gains of mfanftsmc for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfanftsmc --scenario rehab --trials 150 --seed 1 --workers 1 --start table3 --out DIR
# Seed 1, 150 trials; best trial 145: objective 10.5005 (max ankle error 7.368 mm, 0.055 s at the torque limit, torque TV 269.3 N m/s per joint, largest joint error 0.01494 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-19 23:48 UTC.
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
    mfanftsmc: {alpha: 0.24779063311427615, sigma1: 1.3238121123892106, sigma2: 29.699433011628003, lambda: 0.006144518231579626,
      E_hat_max: 3.729512603058388e-05, leakage: 0.09096344532620425}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.1807532355934599, sigma1: 2.289588181979552, sigma2: 98.08236011254994, lambda: 4.324318116047379e-06,
      E_hat_max: 1.4442955782026255e-06, leakage: 0.7322134355501917}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfanftsmc: {alpha: 0.03608274167224404, sigma1: 0.17774570555747166, sigma2: 53.98600977102516, lambda: 5.5061289686490826e-05,
      E_hat_max: 0.0005746879965933425, leakage: 0.002674961955202677}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.3052262582158091, sigma1: 22.45395912770211, sigma2: 31.65545978294111, lambda: 1.784501622841668e-05,
      E_hat_max: 0.019956948127397376, leakage: 30.136244746455425}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfanftsmc: {alpha: 2.608543012538195, sigma1: 4.464558175677442, sigma2: 1.3410012500178976, lambda: 0.024049369272337938,
      E_hat_max: 0.010628301822869234, leakage: 66.66982968727055}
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
