# Gains of mfanftsmc for the rehab_device scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfanftsmc --scenario rehab_device --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 135: objective 25.3098 (max ankle error 16.347 mm, 0.078 s at the torque limit, torque TV 340 N m/s per joint, largest joint error 0.06723 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/mfanftsmc.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:22 UTC.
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
    mfanftsmc: {alpha: 0.13121930251393696, sigma1: 129.8987313624189, sigma2: 7.233898246771509, lambda: 1.5503546272488193e-05,
      E_hat_max: 0.010318016605222342, leakage: 0.2249878758696041}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.0726765017550165, sigma1: 287.35004034465857, sigma2: 280.1278718771159, lambda: 0.00010918972277914304,
      E_hat_max: 0.022852219707882915, leakage: 55.56110841679486}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfanftsmc: {alpha: 0.1232722763987452, sigma1: 0.5928720041891978, sigma2: 31.959842361877307, lambda: 3.434692685059261e-06,
      E_hat_max: 2.1400942217147144e-05, leakage: 18.542442529329456}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfanftsmc: {alpha: 0.6075659575271716, sigma1: 8.498189901906684, sigma2: 245.09237380179513, lambda: 4.361360442086188e-06,
      E_hat_max: 0.0009764244995594766, leakage: 96.74616717796773}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfanftsmc: {alpha: 5.156068580193017, sigma1: 3.5607654859092883, sigma2: 152.6940908416939, lambda: 1.995121004304574e-06,
      E_hat_max: 0.08243259627427442, leakage: 42.734835813348326}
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
