# Gains of tde2 for the rehab_spastic scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller tde2 --scenario rehab_spastic --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 140: objective 17.9217 (max ankle error 13.547 mm, 0.017 s at the torque limit, torque TV 802 N m/s per joint, largest joint error 0.02431 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/tde2.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:30 UTC.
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
    tde2: {m_bar: 0.0140679529433968, sigma1: 0.11893601950501143, sigma2: 1.4938534061467972, lambda: 0.0034668202292379635,
      E_hat_max: 83.39272586238154, leakage: 79.89105126389515}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.1015960146056146, sigma1: 32.322716856149945, sigma2: 0.0025260524512250595, lambda: 19.95930481777396,
      E_hat_max: 15.793129131114524, leakage: 83.80529876328941}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.07150488866509568, sigma1: 12.187671204538965, sigma2: 0.009273416751084475, lambda: 3.7127385815874407,
      E_hat_max: 0.0038673377629840394, leakage: 16.94222287401664}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.06065367059192897, sigma1: 71.87212000470741, sigma2: 0.5797446375096964, lambda: 2.7100600964820596,
      E_hat_max: 0.0022916394323983257, leakage: 2.6871044225968324}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.013388049111065468, sigma1: 0.021426606523799057, sigma2: 0.05506615884748999, lambda: 50.251634389474184,
      E_hat_max: 58.57419633098862, leakage: 0.0011978741648292063}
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
