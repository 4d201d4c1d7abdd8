# The exoskeleton graph: simulator, gait, controller layer (and the recorder).
# Standard ROS 2 YAML launch format: the real `ros2 launch` runs it unchanged.
#   ros2 launch exo_bringup exo.launch.yaml duration:=8.0 switch_at:=4.0 controller:=mfc
# With duration > 0 the simulator exits at the end of the run and (on_exit: shutdown) the
# whole graph shuts down cleanly. Every node is required (on_exit: shutdown): one that exits
# or dies ends the launch, which then exits with that node's code (ros2_lite's launch).
launch:
- arg: {name: controller, default: mfanftsmc, description: "control law: mfanftsmc | mfc | nftsmc | tde2"}
- arg: {name: scenario, default: rehab, description: "scenario: rehab | rehab_device | rehab_spastic | paper (gait, drives, device, wearer and the law's gains; gait_file, actuator_config, device_config, wearer_config, gains_file override single pieces)"}
- arg: {name: mode, default: lockstep, description: "simulator stepping: lockstep | realtime"}
- arg: {name: layout, default: composed, description: "composed: one controller process; separate: one process per joint"}
- arg: {name: duration, default: "0.0", description: "sim seconds to run (0: until stopped)"}
- arg: {name: switch_at, default: "-1.0", description: "scripted slow-to-fast switch time, sim s (negative: wait for /gait/intention)"}
- arg: {name: record, default: "false", description: "record every topic to an MCAP bag"}
- arg: {name: bag, default: "", description: "bag folder (default: runs/<UTC timestamp>/)"}
- arg: {name: body_mass, default: "75.0", description: "wearer's body mass, kg"}
- arg: {name: body_height, default: "1.75", description: "wearer's height, m"}
- arg: {name: gains_file, default: "", description: "controller gains YAML (default: the scenario's gains of the law)"}
- arg: {name: actuator_config, default: "", description: "actuator/plant YAML (default: the scenario's)"}
- arg: {name: gait_file, default: "", description: "gait YAML (default: the scenario's)"}
- arg: {name: device_config, default: "", description: "emulated device YAML (default: the scenario's, if any; none: ideal drives)"}
- arg: {name: wearer_config, default: "", description: "wearer model YAML (default: the scenario's, if any; none: a rigid wearer)"}
- arg: {name: wearer_seed, default: "0", description: "seed of the wearer's stride-to-stride variation (integer >= 0)"}
- arg: {name: noise_q_std, default: "0.0", description: "std of Gaussian noise on the published actuated joint angles, rad"}
- arg: {name: noise_qdot_std, default: "0.0", description: "std of Gaussian noise on the published actuated joint velocities, rad/s"}
- arg: {name: noise_seed, default: "0", description: "seed of the measurement noise generator (integer >= 0)"}
- arg: {name: tracking_baseline, default: "0.0", description: "realtime: the lockstep max ankle error (mm) the run's tracking is held to (0: the gains file's header, when the run is its 8 s run with the switch at 4 s)"}
- arg: {name: stats_file, default: "", description: "realtime: the simulator writes its counters and the lateness / command-age histograms (JSON) here at the end"}
- arg: {name: viz, default: "false", description: "serve the graph's topics to Foxglove / Lichtblick (exo_bringup foxglove_bridge, ws://127.0.0.1:$(var viz_port))"}
- arg: {name: viz_port, default: "8765", description: "viz: TCP port of the bridge (binds 127.0.0.1)"}
- arg: {name: wait_for, default: "", description: "comma-separated extra nodes whose /joint_states subscription step 0 waits for (test observers)"}

# The simulator; when recording, step 0 waits until the recorder subscribes (nothing is lost).
- node:
    unless: $(var record)
    pkg: exo_sim
    exec: sim_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: scenario, value: $(var scenario)}
    - {name: duration, value: $(var duration)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: actuator_config, value: $(var actuator_config)}
    - {name: device_config, value: $(var device_config)}
    - {name: wearer_config, value: $(var wearer_config)}
    - {name: wearer_seed, value: $(var wearer_seed)}
    - {name: noise_q_std, value: $(var noise_q_std)}
    - {name: noise_qdot_std, value: $(var noise_qdot_std)}
    - {name: noise_seed, value: $(var noise_seed)}
    - {name: stats_file, value: $(var stats_file)}
    - {name: controller, value: $(var controller)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: switch_at, value: $(var switch_at)}
    - {name: tracking_baseline, value: $(var tracking_baseline)}
    - {name: wait_for, value: $(var wait_for)}
- node:
    if: $(var record)
    pkg: exo_sim
    exec: sim_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: scenario, value: $(var scenario)}
    - {name: duration, value: $(var duration)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: actuator_config, value: $(var actuator_config)}
    - {name: device_config, value: $(var device_config)}
    - {name: wearer_config, value: $(var wearer_config)}
    - {name: wearer_seed, value: $(var wearer_seed)}
    - {name: noise_q_std, value: $(var noise_q_std)}
    - {name: noise_qdot_std, value: $(var noise_qdot_std)}
    - {name: noise_seed, value: $(var noise_seed)}
    - {name: stats_file, value: $(var stats_file)}
    - {name: controller, value: $(var controller)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: switch_at, value: $(var switch_at)}
    - {name: tracking_baseline, value: $(var tracking_baseline)}
    - {name: wait_for, value: "recorder,$(var wait_for)"}

- node:
    pkg: exo_gait
    exec: gait_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: switch_at, value: $(var switch_at)}
    - {name: scenario, value: $(var scenario)}
    - {name: gait_file, value: $(var gait_file)}

- node:
    if: $(equals $(var layout) composed)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [left_hip_aa]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [left_hip_ei]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [left_hip_fe]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [left_knee_fe]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [left_ankle_fe]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [right_hip_aa]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [right_hip_ei]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [right_hip_fe]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [right_knee_fe]}

- node:
    if: $(equals $(var layout) separate)
    pkg: exo_control
    exec: mfanftsmc_node
    output: screen
    on_exit: shutdown
    param:
    - {name: mode, value: $(var mode)}
    - {name: controller, value: $(var controller)}
    - {name: scenario, value: $(var scenario)}
    - {name: gains_file, value: $(var gains_file)}
    - {name: body_mass, value: $(var body_mass)}
    - {name: body_height, value: $(var body_height)}
    - {name: joints, value: [right_ankle_fe]}

- node:
    if: $(var record)
    pkg: exo_bag
    exec: recorder
    output: screen
    on_exit: shutdown
    param:
    - {name: output, value: $(var bag)}
    - {name: custom_data, value: ["scenario=$(var scenario)", "controller=$(var controller)", "gains_file=$(var gains_file)"]}
    - {name: use_sim_time, value: true}
    - {name: mode, value: $(var mode)}
- node:
    if: $(var viz)
    pkg: exo_bringup
    exec: foxglove_bridge
    output: screen
    on_exit: shutdown
    param:
    - {name: port, value: $(var viz_port)}
