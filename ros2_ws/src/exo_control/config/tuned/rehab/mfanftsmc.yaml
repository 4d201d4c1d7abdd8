# Gains of mfanftsmc for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfanftsmc --scenario rehab --trials 150 --seed 1 --workers 2 --start table3 --out DIR
# Seed 1, 150 trials; best trial 121: objective 18.2975 (max ankle error 10.430 mm, 0.050 s at the torque limit, torque TV 169.6 N m/s per joint, largest joint error 0.06528 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Written 2026-12-15 04:04 UTC.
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
    mfanftsmc: {alpha: 0.005900435970715797, sigma1: 0.6785421635663121, sigma2: 282.08639115484533, lambda: 7.424373581732622e-06,
      E_hat_max: 3.6887627589545027e-06, leakage: 44.48086339671776}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 2.7361508900603986, sigma1: 0.18265079481813626, sigma2: 184.77892256608388, lambda: 0.0009223898587894541,
      E_hat_max: 9.813533337766543e-06, leakage: 0.19213456063116285}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfanftsmc: {alpha: 0.07216568627816815, sigma1: 111.48675025058687, sigma2: 18.260299533170606, lambda: 0.00045676270483854396,
      E_hat_max: 0.06411718172193334, leakage: 0.00419449649565581}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.7639782474066065, sigma1: 185.7325459346695, sigma2: 148.34263022155642, lambda: 0.009400842178093484,
      E_hat_max: 0.009127013032048305, leakage: 6.947610613562124}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfanftsmc: {alpha: 11.081386328698958, sigma1: 3.3765019942605674, sigma2: 0.7530136983215484, lambda: 1.5281201797564615e-05,
      E_hat_max: 1.5945277177292583e-05, leakage: 1.5145201864198308}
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
