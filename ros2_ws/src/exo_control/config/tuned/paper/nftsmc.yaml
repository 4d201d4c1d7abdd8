# Gains of nftsmc for the paper scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller nftsmc --scenario paper --trials 40 --seed 1 --workers 2 --start table3 --out DIR
# Seed 1, 40 trials; best trial 29: objective 606.471 (max ankle error 388.880 mm, 7.946 s at the torque limit, torque TV 4784 N m/s per joint, largest joint error 0.491 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Written 2026-12-15 04:06 UTC.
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
    nftsmc: {alpha: 0.04810586423243978, sigma1: 0.34112133140678336, sigma2: 3.463320726163873, lambda: 0.004232940118217076,
      E: 9.621474028277663e-06}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 16.549037578054545, sigma1: 4.130178562145532, sigma2: 34.5001279351632, lambda: 0.0002012279188496767,
      E: 3.8647754061436635e-05}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    nftsmc: {alpha: 4.217585425507656, sigma1: 25.488638796444633, sigma2: 15.021204385216633, lambda: 0.00025078695666621843,
      E: 0.021378696687348698}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 1.0068906004392855, sigma1: 237.9145095527858, sigma2: 86.86906860119393, lambda: 0.0006284252217196896,
      E: 0.0014529718389523296}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    nftsmc: {alpha: 0.07077222274610927, sigma1: 0.6591913198948288, sigma2: 207.17908746873917, lambda: 0.022839035945920617,
      E: 3.141210441939818e-05}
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
