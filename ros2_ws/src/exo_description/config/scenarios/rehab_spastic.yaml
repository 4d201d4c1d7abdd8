# Scenario `rehab_spastic`: `rehab_device` with a wearer (read by exo_description.scenario).
#   gait, actuators, device: those of `rehab_device`;
#   wearer: exo_sim/config/wearer_spastic.yaml, the wearer's passive joint moments (Riener &
#     Edrich 1999) on both legs' hip F/E, knee and ankle F/E, and a spastic stretch reflex of
#     the left ankle's plantarflexors whose threshold varies from stride to stride (seeded);
#   gains: each law's gains tuned on this scenario, exo_control/config/tuned/rehab_spastic/.
version: 1
name: rehab_spastic
description: "rehab_device with a wearer: passive joint moments (Riener & Edrich) and a spastic left ankle (stretch reflex, threshold varying per stride)"
gait: {package: exo_gait, file: config/gait_rehab.yaml}
actuators: {package: exo_sim, file: config/actuators_rehab.yaml}
device: {package: exo_sim, file: config/device_rehab.yaml}
wearer: {package: exo_sim, file: config/wearer_spastic.yaml}
gains: tuned
