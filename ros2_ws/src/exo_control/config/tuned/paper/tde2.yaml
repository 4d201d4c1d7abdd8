# Gains of tde2 for the paper scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller tde2 --scenario paper --trials 40 --seed 1 --workers 2 --start table3 --out DIR
# Seed 1, 40 trials; best trial 29: objective 1343.37 (max ankle error 628.530 mm, 25.414 s at the torque limit, torque TV 3.388e+04 N m/s per joint, largest joint error 1.388 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Written 2026-12-15 03:42 UTC.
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
    tde2: {m_bar: 0.0039575234361897684, sigma1: 0.23429475397152769, sigma2: 0.01115633679110045, lambda: 16.6968565568758,
      E_hat_max: 10.038324459713955, leakage: 0.13589259479626828}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.1759267912535749, sigma1: 0.03818233125284093, sigma2: 0.10925798251745054, lambda: 0.03053060630000692,
      E_hat_max: 19.872603513847235, leakage: 2.280299565670952}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.22039481404197078, sigma1: 0.03155042401877458, sigma2: 0.07626960865468432, lambda: 85.67693031457576,
      E_hat_max: 55.14369588310866, leakage: 1.6804600846934348}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.0036410424882738317, sigma1: 3.6016988307742084, sigma2: 0.1830831812761084, lambda: 0.22045968792512757,
      E_hat_max: 0.1380979867635172, leakage: 0.9916279934027304}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 1.3931988978192307, sigma1: 10.103786518296145, sigma2: 0.20770270912093827, lambda: 42.02627593593007,
      E_hat_max: 0.0021071716624787144, leakage: 90.51749853611598}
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
