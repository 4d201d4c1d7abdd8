# Gains of mfanftsmc for the rehab scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfanftsmc --scenario rehab --trials 150 --seed 1 --workers 1 --start table3 --delays 0,1,2,3 --out DIR
# Seed 1, 150 trials; best trial 120: objective 28.8184 (the worst over the command delays, at 3 step(s): max ankle error 19.000 mm, 0.218 s at the torque limit, torque TV 272.2 N m/s per joint, largest joint error 0.04914 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Delay-robust objective: the worst over extra command delays of 0, 1, 2, 3 step(s) (experiment --command-delay N: the command of step k applied at step k + N, zero torque before step N). The best trial at each delay:
#   0 step(s): objective 22.5744 (max ankle error 17.409 mm, 0.038 s at the torque limit, torque TV 118.1 N m/s per joint, largest joint error 0.04169 rad).
#   1 step(s): objective 23.3336 (max ankle error 17.816 mm, 0.043 s at the torque limit, torque TV 142.2 N m/s per joint, largest joint error 0.04374 rad).
#   2 step(s): objective 24.6062 (max ankle error 18.273 mm, 0.066 s at the torque limit, torque TV 183.3 N m/s per joint, largest joint error 0.04646 rad).
#   3 step(s): objective 28.8184 (max ankle error 19.000 mm, 0.218 s at the torque limit, torque TV 272.2 N m/s per joint, largest joint error 0.04914 rad).
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-23 23:05 UTC.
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
    mfanftsmc: {alpha: 0.08945004320812033, sigma1: 2.783630372003457, sigma2: 59.17731748657585, lambda: 1.8143890520041916e-05,
      E_hat_max: 6.558449577407564e-05, leakage: 37.518240081400066}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.8367485652445422, sigma1: 0.18460274622328013, sigma2: 113.08018891963559, lambda: 0.00029424290254941656,
      E_hat_max: 5.083817524376044e-05, leakage: 0.012314542177554044}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfanftsmc: {alpha: 0.1338295601672963, sigma1: 55.16326616950459, sigma2: 21.710748125503134, lambda: 0.0019399369828584704,
      E_hat_max: 0.04756402079394653, leakage: 0.0047036950473429845}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.8763897145513342, sigma1: 13.823596687458796, sigma2: 41.73130384099097, lambda: 0.00019865231429417986,
      E_hat_max: 2.567135273041569e-05, leakage: 7.1628004163199614}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfanftsmc: {alpha: 6.477501495517432, sigma1: 38.26703395058274, sigma2: 80.21038218287734, lambda: 1.9486952107567522e-06,
      E_hat_max: 0.00019002307432272042, leakage: 84.15175346497504}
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
