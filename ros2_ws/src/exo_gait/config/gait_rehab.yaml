# Gait of the `rehab` scenario (exo_gait format; see gait.yaml, the `paper` scenario's gait).
# A rehabilitation-speed gait: the same ankle path as gait.yaml (same stride, so the same joint
# ranges, inside Table 1's walking ranges in slow mode) walked 4x slower: period 2.4 s and
# treadmill speed 0.2375 m/s (stance length speed * duty * period = 0.3135 m, as in gait.yaml).
# 0.24 m/s is in the 0.2-0.5 m/s range of powered rehabilitation exoskeletons (gait training
# starts near 0.2 m/s), and the hip F/E reference speed drops from 5.6 to 1.4 rad/s in slow
# mode (fast mode: x A x S = 1.8 -> 2.5 rad/s), which the 120 N m drives can follow.
# The eqs. (25)-(26) switch is the paper's (A = 1.2, S = 1.5, T0 = 1 s, eq. (25) as printed).
# The base periodic gait q_r(t): an ankle path relative to the hip joint centre, through the
# closed-form IK of eq. (1). Every joint stays inside Table 1's walking range in slow mode and
# inside its joint limits in fast mode (checked by tests/exo_gait/test_gait.py).
gait:
  speed: 0.2375          # m/s, ankle's backward speed in stance (treadmill speed): 0.95 / 4
  period: 2.4            # s, gait cycle: 4 x gait.yaml's 0.6 s (same stride)
  duty: 0.55             # stance fraction of the cycle
  step_front: 0.16       # m, ankle ahead of the hip centre at heel strike
  stance_depth: 0.83     # m, ankle below the hip centre at mid-stance
  stance_curvature: 0.6  # 1/m, stance arc: higher by curvature*dz^2 at the ends
  clearance: 0.03        # m, swing clearance above the stance arc
  clearance_peak: 0.7    # fraction of the swing where the clearance peaks
  hip_aa: 0.0            # rad, hip abduction set-point (straight walking: neutral)
  hip_ei: 0.0            # rad, hip external rotation set-point (neutral)
  phase_offset: [0.0, 0.5]  # cycles, left and right leg: half a cycle apart
# The slow-to-fast switch, eqs. (25)-(26) (switch time: the intention message or switch_at).
switch:
  transient: 1.0         # s, T0
  amplitude: 1.2         # A, applied to each joint's excursion about neutral
  time_scale: 1.5        # S, fast period = slow period / S
  blend: printed         # printed (eq. 25 as printed) | smooth (velocity-continuous)
