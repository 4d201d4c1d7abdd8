# Gains of nftsmc for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller nftsmc --scenario rehab --trials 150 --seed 1 --workers 1 --start table3 --out DIR
# Seed 1, 150 trials; best trial 78: objective 12.5629 (max ankle error 8.317 mm, 0.091 s at the torque limit, torque TV 472.8 N m/s per joint, largest joint error 0.0148 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-19 23:53 UTC.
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
    nftsmc: {alpha: 0.010892838319180663, sigma1: 4.559057909630918, sigma2: 20.17814401961102, lambda: 0.0002455891656599585,
      E: 1.1425334700484852e-06}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 0.13681523614418295, sigma1: 35.30516270239177, sigma2: 16.904610756657984, lambda: 1.6804346011984417e-06,
      E: 2.4215312121926335e-05}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    nftsmc: {alpha: 0.04253285398245901, sigma1: 0.6803913119531089, sigma2: 10.214294244592287, lambda: 0.00232554977779356,
      E: 0.0036234061833103804}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 0.31275850533315325, sigma1: 16.43344395361097, sigma2: 204.69829153888782, lambda: 2.257645059008149e-06,
      E: 0.010620313333312455}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    nftsmc: {alpha: 1.667822524311296, sigma1: 1.703221145974394, sigma2: 17.201199132809233, lambda: 0.002220853869736283,
      E: 0.0143441586626028}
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
