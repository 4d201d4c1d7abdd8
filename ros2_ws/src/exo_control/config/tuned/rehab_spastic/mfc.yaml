# Gains of mfc for the rehab_spastic scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfc --scenario rehab_spastic --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 135: objective 35.4275 (max ankle error 18.188 mm, 0.141 s at the torque limit, torque TV 351.1 N m/s per joint, largest joint error 0.1372 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/mfc.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:12 UTC.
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
    mfc: {alpha: 11.472306212100989, Kp: 5.266592165739957, Ki: 23.60435304952325}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfc: {alpha: 2.3518912682602617, Kp: 23.863957479076362, Ki: 98.69959311581923}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfc: {alpha: 0.10863370783439595, Kp: 0.058241870916024716, Ki: 1.7238562416394585}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfc: {alpha: 0.9488498902964789, Kp: 0.07212526355072318, Ki: 0.001509160182310001}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfc: {alpha: 5.2453031568758215, Kp: 1.8848714795586132, Ki: 0.5258626429271399}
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
