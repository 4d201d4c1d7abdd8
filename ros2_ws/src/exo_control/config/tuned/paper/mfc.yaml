# Gains of mfc for the paper scenario, found by the gain tuner (exo_control.tune).
# Command: ros2 run exo_control tune --controller mfc --scenario paper --trials 40 --seed 1 --workers 2 --start table3 --out DIR
# Seed 1, 40 trials; best trial 31: objective 735.305 (max ankle error 362.641 mm, 16.120 s at the torque limit, torque TV 2581 N m/s per joint, largest joint error 0.451 rad).
# Objective: 1000 * max ankle error (m, both feet, D-H y and z) + 20 * seconds at the torque limit (all joints) + 0.002 * torque TV (N m/s, joint mean) + 100 * largest joint error (rad); 8 s run with the switch at 4 s.
# Start gains (trial 0 and every gain not searched): controllers.yaml.
# Written 2026-12-15 03:39 UTC.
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
    mfc: {alpha: 0.04504269200293669, Kp: 8.660005346647933, Ki: 0.00762958599443351}
  hip_ei:
    alpha: 1.0
    Kp: 20.0
    Ki: 1.0
    sigma1: 10.0
    sigma2: 10.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfc: {alpha: 0.012778868717962858, Kp: 25.363796830912886, Ki: 0.002154033450497708}
  hip_fe:
    alpha: 1.0
    Kp: 15.0
    Ki: 10.0
    sigma1: 20.0
    sigma2: 40.0
    tau_max: 120.0
    tde2: {m_bar: 0.5}
    mfc: {alpha: 0.026669468944998612, Kp: 22.969807416750847, Ki: 5.279151203292832}
  knee_fe:
    alpha: 1.0
    Kp: 10.0
    Ki: 15.0
    sigma1: 40.0
    sigma2: 20.0
    tau_max: 120.0
    tde2: {m_bar: 0.2}
    mfc: {alpha: 0.7935991140991145, Kp: 4.163921761449863, Ki: 64.41956307764882}
  ankle_fe:
    alpha: 10.0
    Kp: 50.0
    Ki: 50.0
    sigma1: 80.0
    sigma2: 50.0
    tau_max: 80.0
    tde2: {m_bar: 0.05}
    mfc: {alpha: 0.212663270106611, Kp: 12.9334412532978, Ki: 0.005430724596524231}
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
