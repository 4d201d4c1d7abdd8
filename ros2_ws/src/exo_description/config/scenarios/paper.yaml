# Scenario `paper`: the configuration of the paper's own setting, as the project first built it
# (read by exo_description.scenario.load_scenario).
#   gait: exo_gait/config/gait.yaml, the base gait at ~1 m/s (0.95 m/s treadmill speed, 0.6 s
#     period: the sole-parallel constraint of eq. (1) with Table 1's +-20 deg ankle walking
#     range forces a short, quick stride) and the paper's eqs. (25)-(26) switch (A = 1.2,
#     S = 1.5, T0 = 1 s, eq. (25) as printed);
#   actuators: exo_sim/config/actuators.yaml, drives with the viscous friction that makes the
#     first-order laws stable with Table 3's gains (b > J Kp: hip F/E 120 N m s/rad);
#   gains: the paper's Table 3 (exo_control/config/controllers.yaml) for every law.
# The drives saturate on this gait (see the README's results); tuned gains for it are in
# exo_control/config/tuned/paper/ (study rows "paper, tuned").
version: 1
name: paper
description: "the paper's setting: ~1 m/s base gait (0.6 s period), drives with b > J Kp for Table 3 (hip F/E b = 120 N m s/rad)"
gait: {package: exo_gait, file: config/gait.yaml}
actuators: {package: exo_sim, file: config/actuators.yaml}
gains: table3
