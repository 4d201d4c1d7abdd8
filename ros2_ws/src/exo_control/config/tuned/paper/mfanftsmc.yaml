# Gains of mfanftsmc for the paper scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfanftsmc --scenario paper --trials 40 --seed 1 --workers 2 --start table3 --out DIR
# Seed 1, 40 trials; best trial 26: objective 517.54 (max ankle error 456.966 mm, 0.000 s at the torque limit, torque TV 190.1 N m/s per joint, largest joint error 0.6019 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Written 2026-12-15 04:09 UTC.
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
    mfanftsmc: {alpha: 6.843936261670146, sigma1: 17.376644640948832, sigma2: 0.142790768252276, lambda: 2.345615847024162e-06,
      E_hat_max: 2.9452354416105993e-05, leakage: 0.007984266919007523}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.049107612985564264, sigma1: 2.7186579585716233, sigma2: 88.51889184673938, lambda: 0.011528150308503269,
      E_hat_max: 0.018049326259455847, leakage: 0.5028688408201074}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfanftsmc: {alpha: 17.179843143955054, sigma1: 9.098219386133806, sigma2: 0.9382721103320435, lambda: 0.008489973288390282,
      E_hat_max: 0.09734994073461992, leakage: 45.22930417216118}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 18.528362338865414, sigma1: 0.6627889832043456, sigma2: 0.44345136731241663, lambda: 0.002627634691008954,
      E_hat_max: 0.0038681139343483403, leakage: 0.001181611299182999}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfanftsmc: {alpha: 1.5362783009619778, sigma1: 0.556842965569572, sigma2: 164.38222919099377, lambda: 0.0001285734700057266,
      E_hat_max: 0.00048802272532977287, leakage: 0.04705968572118736}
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
