# Scenario `rehab_device`: `rehab` on the emulated device (read by exo_description.scenario).
#   gait, actuators: those of `rehab` (gait_rehab.yaml, actuators_rehab.yaml);
#   device: exo_sim/config/device_rehab.yaml, what real drives add between the laws and the
#     leg: a 17-bit encoder, the drive's filtered finite-difference velocity, 3 cycles of
#     measure-to-actuate delay (EtherCAT), a 500 Hz current loop, and stick-slip gearbox
#     friction (breakaway 18 % of the rated torque) instead of the smooth 2 N m tanh term;
#   gains: each law's gains tuned on this scenario, exo_control/config/tuned/rehab_device/.
version: 1
name: rehab_device
description: "rehab on the emulated device: 17-bit encoders, drive velocity, 3-cycle delay, 500 Hz current loop, stick-slip gearboxes"
gait: {package: exo_gait, file: config/gait_rehab.yaml}
actuators: {package: exo_sim, file: config/actuators_rehab.yaml}
device: {package: exo_sim, file: config/device_rehab.yaml}
gains: tuned
