# Scenario `rehab`: the default of every entry point (read by exo_description.scenario).
#   gait: exo_gait/config/gait_rehab.yaml, the paper's stride walked at a rehabilitation
#     exoskeleton's speed (0.2375 m/s, period 2.4 s), the paper's eqs. (25)-(26) switch
#     unchanged (A = 1.2, S = 1.5, T0 = 1 s, eq. (25) as printed);
#   actuators: exo_sim/config/actuators_rehab.yaml, the same drives and torque limits
#     (120 / 120 / 80 N m) with the viscous friction of a current-controlled motor behind a
#     harmonic drive (gearbox losses only: hip 20, knee 8, ankle 1.5 N m s/rad);
#   gains: each law's tuned gains, exo_control/config/tuned/rehab/<law>.yaml (written by
#     `ros2 run exo_control tune`; each file's header names the command that produced it).
version: 1
name: rehab
description: "rehabilitation speed: 0.24 m/s base gait (2.4 s period), current-controlled drives (hip b = 20, knee 8, ankle 1.5 N m s/rad)"
gait: {package: exo_gait, file: config/gait_rehab.yaml}
actuators: {package: exo_sim, file: config/actuators_rehab.yaml}
gains: tuned
