# Gains of tde2 for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller tde2 --scenario rehab --trials 150 --seed 1 --workers 1 --start table3 --out DIR
# Seed 1, 150 trials; best trial 90: objective 10.9411 (max ankle error 7.953 mm, 0.026 s at the torque limit, torque TV 611.3 N m/s per joint, largest joint error 0.01245 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-19 23:54 UTC.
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
    tde2: {m_bar: 0.4784738628205367, sigma1: 0.08740221483638419, sigma2: 0.4848169796480941, lambda: 0.006855153673605094,
      E_hat_max: 0.7121057983664008, leakage: 7.468770280019871}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.013556419814416638, sigma1: 0.2522308632305863, sigma2: 0.0014621126186041154, lambda: 6.801198744369745,
      E_hat_max: 33.819997251640764, leakage: 2.8493063660569002}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.052243364821478865, sigma1: 0.0709098886421408, sigma2: 0.0032562237837062335, lambda: 23.304945132248932,
      E_hat_max: 0.0013836035554322902, leakage: 32.70124970729142}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.10317318605525526, sigma1: 65.93174807841723, sigma2: 0.26309662776511095, lambda: 4.937990406767032,
      E_hat_max: 3.722923876485479, leakage: 9.260052986917419}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.002616866403492797, sigma1: 0.01505069845981067, sigma2: 0.006197203283760738, lambda: 3.4058886097945744,
      E_hat_max: 29.421142034124617, leakage: 0.0016435121158230304}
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
