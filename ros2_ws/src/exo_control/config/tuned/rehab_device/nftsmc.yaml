# Gains of nftsmc for the rehab_device scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller nftsmc --scenario rehab_device --trials 150 --seed 1 --workers 1 --start tuned:rehab --out DIR
# Seed 1, 150 trials; best trial 136: objective 25.7718 (max ankle error 16.731 mm, 0.115 s at the torque limit, torque TV 289.2 N m/s per joint, largest joint error 0.06162 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H x, y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): tuned/rehab/nftsmc.yaml.
# Numerics: BLAS: OpenBLAS Haswell kernels (pinned: the same digits on every AVX2 CPU).
# Written 2026-12-20 00:17 UTC.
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
    nftsmc: {alpha: 0.06673436212591671, sigma1: 2.7059667827579332, sigma2: 18.708964002256696, lambda: 0.0015164294046898712,
      E: 1.4690238546835282e-06}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 0.2037317275065885, sigma1: 7.650475707227828, sigma2: 3.44748492971689, lambda: 3.5641743173446044e-06,
      E: 2.4550733097064086e-06}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    nftsmc: {alpha: 0.1277826536844982, sigma1: 0.10811971703600669, sigma2: 108.4040987148548, lambda: 3.5142997924367743e-06,
      E: 0.004934486501621123}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    nftsmc: {alpha: 1.1250896889471327, sigma1: 19.65964714898751, sigma2: 114.5747342397944, lambda: 1.9809004137174652e-05,
      E: 6.8795551722141195e-06}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    nftsmc: {alpha: 5.258269399851567, sigma1: 0.5366983423121283, sigma2: 95.65550501917315, lambda: 0.00020295029736831265,
      E: 0.0011870219118012527}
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
