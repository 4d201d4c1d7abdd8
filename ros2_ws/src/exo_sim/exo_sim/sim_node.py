"""
The simulator node: the PyBullet plant of :mod:`exo_sim.plant` on the ROS graph.

``ros2 run exo_sim sim_node [--ros-args -p mode:=lockstep -p duration:=8.0]``

Publishes ``/clock`` and ``/joint_states`` (12 joints, anatomical angles, effort = applied
torque) every 1 ms step; subscribes to ``/<joint>/effort_command`` for the actuated joints and to
``/gait/reference`` (to start from the reference's initial state and, in lockstep, to know that
the reference covers the next step).

Modes
-----
``lockstep`` (default, deterministic)
    After discovery (every expected controller's command publisher and ``/joint_states``
    subscription matched) and the first reference chunk, the plant starts at the reference's
    state at t = 0 and state 0 is published. Step k is applied when every expected command for
    step k has arrived and the reference covers step k+1; then state k+1 is published. A step
    that waits longer than ``step_timeout`` (wall s) is reported (the missing joints and a
    counter); after ``stall_limit`` the node stops with an error and exit code 1.
``realtime``
    After discovery, state 0 is published (every 20 ms) until every expected joint has answered it;
    then the node steps on the wall clock at 1 kHz (absolute deadlines on the monotonic clock),
    zero-order-holding the latest command per joint; a command older than ``command_timeout`` (sim
    s) is replaced by zero torque (safe torque off). ``/joint_states`` and the commands are best
    effort, keep-last 1 (:data:`exo_graph.qos.JOINT_STATES_REALTIME_QOS`): the newest sample wins,
    no backlog. The stepping thread asks for ``rt_priority`` (SCHED_FIFO), ``cpus`` and
    ``lock_memory`` (:mod:`exo_graph.realtime`; a warning where not permitted) and runs with the
    garbage collector paused. Counts missing/stale commands per joint, late commands, overruns, the
    step-start lateness (mean, std, max, p50, p99) and the fraction of steps with a fresh command
    for every joint; publishes them on ``/sim/status`` (``diagnostic_msgs/msg/DiagnosticArray``,
    latched) every second and at the end, and logs them at exit (``realtime counters: k=v, ...``).
    An overload is loud: a (throttled) warning whenever more than ``max_safe_torque_off`` of the
    steps of the last second had safe torque off on some joint, a verdict line at the end, and a
    completed run that was not under control (a joint with safe torque off on more than
    ``max_safe_torque_off`` of its steps) exits 3. ``stats_file`` (a path) receives the counters
    and the histograms of step lateness and command age as JSON at the end.

Measurement noise: ``noise_q_std`` (rad) and ``noise_qdot_std`` (rad/s), default 0, add
Gaussian noise to the actuated joints' position and velocity in the published ``/joint_states``
only (the plant's true state is unchanged), from a generator seeded by ``noise_seed``
(:mod:`exo_sim.noise`), so lockstep runs stay deterministic.

The device and the wearer (``device_config``, ``wearer_config``: the scenario's by default,
``none`` for none; ``wearer_seed``): the plant is built by :func:`exo_sim.rig.build_rig`, the
same rig as the in-process experiment's. With a device the controllers read what the drives
report (:class:`exo_sim.device.DriveSensing`) on ``/joint_states``; whenever they read
something other than the truth (device or noise), the plant's true state is published on
``/sim/true_joint_states`` with the same stamp. With a wearer, the wearer's torques of each step
go on ``/wearer/torque`` (``sensor_msgs/JointState``, efforts only).

With ``duration`` > 0 (sim s) the node exits 0 after that many steps (the launch file then shuts
the graph down); 3 for a realtime run that was not under control; 1 for a lockstep stall or a
start-up that did not complete within ``start_timeout`` (the log names what was missing).

Messages on the hot path are encoded and decoded with :mod:`exo_graph.codecs` (raw CDR, byte
for byte what rclpy sends). A command is taken only from its own joint's topic and only for
that joint's name; anything else is refused with a throttled warning.

The stepping itself (what a step waits for, the plant step, the timeout/stall and realtime
counters) is plain Python in :mod:`exo_sim.stepping`; this node is its graph adapter.
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
import threading
import time
from typing import Dict, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_gait.messages import raw_to_chunk
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph import realtime
from exo_graph.codecs import (decode_effort_command, encode_clock, JointEffortCodec,
                              JointStateCodec)
from exo_graph.contract import STEP_NS, STEPPING_MODES as MODES
from exo_graph.runtime import (all_acknowledged, declare_realtime, declare_scenario,
                               log_outcome, missing_controllers, ProcessExit, run_nodes)
from exo_graph.throttle import shorten, Throttle
from exo_sim.messages import JOINT_STATES_FRAME, time_msg
from exo_sim.noise import MeasurementNoise
from exo_sim.ownership import OwnershipCheck
from exo_sim.stepping import (BudgetFigures, CpuBudget, LockstepStepper, Offer,
                              RealtimeStepper, SlowStep, Stall, WakeLead)

#: The controller layer's node names are this prefix + the joint name.
#: Exit code of a completed realtime run that was not under control.
EXIT_NOT_UNDER_CONTROL = 3
#: Exit code of a lockstep stall or a start-up that did not complete.
EXIT_STALLED = 1
#: Exit code of a lockstep run stopped because a command topic had a publisher not its owner.
EXIT_INTRUDER = 4
#: Wall seconds between two checks of the command topics' publishers.
OWNERSHIP_PERIOD_S = 0.1
#: A publisher whose node is still unknown this long (wall s) after the start, or after it
#: appeared if later, is an intruder. A DDS endpoint is discovered before its node's name
#: arrives (on a loaded 2-core machine that took more than 2 s); a non-ROS DDS writer never
#: gets one. Before the start, start-up waits for the name (bounded by ``start_timeout``).
IDENTIFY_TIMEOUT_S = 5.0
#: Realtime: the node of the command subscriptions, which no executor spins (the stepping
#: thread takes the commands itself, :class:`CommandIntake`).
COMMAND_NODE = 'sim_node_commands'
#: Realtime: default sim s between two /clock messages (parameter ``clock_period``).
REALTIME_CLOCK_PERIOD_S = 0.01


def _never(_data) -> None:  # pragma: no cover - no executor spins the intake's node
    """Stand-in callback of :class:`CommandIntake`'s subscriptions."""


class CommandIntake:
    """
    Realtime: the ``/<joint>/effort_command`` subscriptions, taken by the stepping thread.

    Parameters
    ----------
    node : rclpy.node.Node
        A node no executor spins (:data:`COMMAND_NODE`): a command then wakes no executor
        thread (ten callbacks a step, each handing the interpreter lock between threads, were
        most of the simulator's executor time); the stepping thread takes what arrived at the
        start of each step.
    joints : sequence of str
        The actuated joints, one subscription each.
    qos : rclpy.qos.QoSProfile
        The realtime command profile (best effort, keep last 1: the newest command waits).

    """

    def __init__(self, node, joints, qos) -> None:
        self.node = node
        self.subscriptions = [(joint, node.create_subscription(
            JointState, contract.effort_command_topic(joint), _never, qos, raw=True))
            for joint in joints]

    def take(self) -> list:
        """Return ``(joint, raw bytes)`` of every command that arrived since the last call."""
        out = []
        for joint, sub in self.subscriptions:
            handle, msg_type = sub.handle, sub.msg_type
            with handle:
                item = handle.take_message(msg_type, True)
                while item is not None:
                    out.append((joint, item[0]))
                    item = handle.take_message(msg_type, True)
        return out


def _float_param(node: Node, name: str, default: float, description: str) -> float:
    """Declare a double parameter that also accepts an integer on the command line."""
    node.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                              dynamic_typing=True))
    value = node.get_parameter(name).value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)):
        raise ValueError(f'parameter {name}: expected a number, got {value!r}')
    return float(value)


class SimNode(Node):
    """
    Thin adapter: parameters, graph I/O and timers around a stepper of :mod:`exo_sim.stepping`.

    The mode is chosen once, in the constructor: :class:`_Lockstep` (a step advances from the
    callbacks that complete it; the watchdog timer reports slow steps and stalls) or
    :class:`_Realtime` (a 1 kHz wall-clock thread), each with its stepper.
    """

    def __init__(self, *, exit_: ProcessExit):
        # The simulator is the clock source: it runs on wall time itself.
        super().__init__('sim_node', parameter_overrides=[
            Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        self._exit = exit_
        d = ParameterDescriptor
        self.declare_parameter('mode', 'lockstep', d(description='lockstep | realtime'))
        self.mode = self.get_parameter('mode').value
        if self.mode not in MODES:
            raise ValueError(f'parameter mode: {self.mode!r} is not one of {", ".join(MODES)}')
        self.duration = _float_param(self, 'duration', 0.0,
                                     'sim seconds to run (0: until stopped)')
        if self.duration < 0:
            raise ValueError(f'parameter duration: must be >= 0, got {self.duration}')
        self.declare_parameter('joints', list(ACTUATED_JOINTS), d(
            description='actuated joints whose commands are expected (others get zero torque)'))
        self.expected = tuple(self.get_parameter('joints').value)
        bad = [j for j in self.expected if j not in ACTUATED_JOINTS]
        if bad or not self.expected:
            raise ValueError(f'parameter joints: unknown or empty {bad or list(self.expected)}; '
                             f'known: {", ".join(ACTUATED_JOINTS)}')
        self.body_mass = _float_param(self, 'body_mass', 75.0, "wearer's mass, kg")
        self.body_height = _float_param(self, 'body_height', 1.75, "wearer's height, m")
        self.scenario = declare_scenario(self, 'the drives, unless actuator_config is set')
        self.declare_parameter('actuator_config', '', d(
            description="actuator/plant YAML (default: the scenario's)"))
        self.actuator_config = (self.get_parameter('actuator_config').value
                                or str(self.scenario.actuators_path))
        self.step_timeout = _float_param(self, 'step_timeout', 1.0,
                                         'lockstep: report a step waiting longer (wall s)')
        self.stall_limit = _float_param(self, 'stall_limit', 10.0,
                                        'lockstep: stop with an error after (wall s)')
        self.command_timeout = _float_param(self, 'command_timeout', 0.02,
                                            'realtime: a command older than this (sim s) '
                                            'is replaced by zero torque')
        self.max_safe_torque_off = _float_param(
            self, 'max_safe_torque_off', 0.01,
            'realtime: the largest fraction of steps with safe torque off (per joint, and per '
            '1 s window for the warning) of a run under control; beyond it a completed run '
            'exits 3')
        if not 0 <= self.max_safe_torque_off <= 1:
            raise ValueError('parameter max_safe_torque_off: expected a fraction in 0..1, got '
                             f'{self.max_safe_torque_off}')
        self.start_timeout = _float_param(self, 'start_timeout', 60.0,
                                          'wall s to wait for discovery, the first reference '
                                          'and (realtime) the answers to state 0; then exit 1')
        self.rt = declare_realtime(self, priority=90, cpus=[0], lock_memory=True,
                                   what='the stepping thread (its other threads: 5 less)')
        self.declare_parameter('stats_file', '', d(
            description='realtime: write the counters and the lateness / command-age '
                        'histograms to this JSON file at the end'))
        self.stats_file = self.get_parameter('stats_file').value
        self.ack_timeout = _float_param(self, 'ack_timeout', 10.0,
                                        'wall s the simulator may wait at the end (beyond '
                                        'end_linger) until every reader (a recorder) has '
                                        'acknowledged its last states')
        self.end_linger = _float_param(self, 'end_linger', 0.5,
                                       'wall s to stay up after the last step, so that the '
                                       "last steps' messages reach recorders before shutdown")
        self.declare_parameter('wait_for', '', d(
            description='comma-separated node names (e.g. the recorder) whose /joint_states '
                        'subscription must be discovered before step 0; for the recorder, '
                        'its subscriptions to /clock and every per-step topic too'))
        self.wait_for = tuple(n.strip() for n in self.get_parameter('wait_for').value.split(',')
                              if n.strip())
        self.declare_parameter('initial_state', 'reference', d(
            description='reference: start at the reference at t=0; zero: at rest, q = 0'))
        self.initial_state = self.get_parameter('initial_state').value
        if self.initial_state not in ('reference', 'zero'):
            raise ValueError(f'parameter initial_state: {self.initial_state!r} is not one of '
                             'reference, zero')
        # measurement noise on the published actuated q, qdot (the plant's state is untouched)
        noise_q = _float_param(self, 'noise_q_std', 0.0,
                               'std of Gaussian noise on the published actuated q (rad)')
        noise_qdot = _float_param(self, 'noise_qdot_std', 0.0,
                                  'std of Gaussian noise on the published actuated qdot (rad/s)')
        self.declare_parameter('noise_seed', 0, d(description='seed of the noise generator',
                                                  dynamic_typing=True))
        self.noise = MeasurementNoise(ALL_JOINTS, ACTUATED_JOINTS, q_std=noise_q,
                                      qdot_std=noise_qdot,
                                      seed=self.get_parameter('noise_seed').value)
        self.device, self.wearer_config = self._declare_rig()
        self.declare_parameter('wearer_seed', 0, d(
            description="seed of the wearer's stride-to-stride variation", dynamic_typing=True))
        self.wearer_seed = self.get_parameter('wearer_seed').value
        if isinstance(self.wearer_seed, bool) or not isinstance(self.wearer_seed, int) \
                or self.wearer_seed < 0:
            raise ValueError(f'parameter wearer_seed: expected an integer >= 0, got '
                             f'{self.wearer_seed!r}')
        sensing = None
        if self.device is not None:
            from exo_sim.device import DriveSensing
            sensing = DriveSensing(self.device, dt=STEP_NS / 1e9, joints=ALL_JOINTS)
        #: what the controllers read: the drives' measurement, then the noise
        measurement = None
        if sensing is not None or self.noise.active:
            from exo_sim.rig import Measurement
            measurement = Measurement(sensing, self.noise if self.noise.active else None)
        #: whether /sim/true_joint_states is published (the controllers read something else)
        self.publish_truth = measurement is not None

        self.total_steps = int(round(self.duration * 1e9 / STEP_NS)) if self.duration else 0
        from exo_sim.actuators import load_actuator_config
        try:
            drives = load_actuator_config(self.actuator_config)
        except (OSError, ValueError) as exc:
            raise ValueError(f'parameter actuator_config: {exc}') from None
        limits = {j: drives.drive(j).torque_limit for j in ACTUATED_JOINTS}
        # the mode is chosen once: its stepper (exo_sim.stepping) and its graph-side driver
        if self.mode == 'lockstep':
            self._mode = _Lockstep(self, LockstepStepper(
                self.expected, measurement, total_steps=self.total_steps,
                step_timeout=self.step_timeout, stall_limit=self.stall_limit, limits=limits))
        else:
            self._mode = _Realtime(self, RealtimeStepper(
                self.expected, measurement, command_timeout_ns=int(self.command_timeout * 1e9),
                total_steps=self.total_steps, limits=limits), self._declare_judgement())
        self.stepper = self._mode.stepper
        self.plant = None
        self.first_chunk = None
        self.lock = threading.Lock()
        self._throttle = Throttle(1.0)
        self._state_codec = JointStateCodec(ALL_JOINTS, JOINT_STATES_FRAME)

        self.clock_pub = self.create_publisher(Clock, contract.CLOCK_TOPIC, graph_qos.CLOCK_QOS)
        self.state_pub = self.create_publisher(JointState, contract.JOINT_STATES_TOPIC,
                                               graph_qos.joint_states_writer_qos(self.mode))
        self.status_pub = self.create_publisher(DiagnosticArray, contract.SIM_STATUS_TOPIC,
                                                graph_qos.SIM_STATUS_QOS)
        #: the plant's true state, when the controllers read something else (device, noise)
        self.truth_pub = self.create_publisher(
            JointState, contract.TRUE_JOINT_STATES_TOPIC,
            graph_qos.TRUE_JOINT_STATES_QOS) if self.publish_truth else None
        #: the wearer's torques, when the scenario has a wearer
        self.wearer_pub = self.create_publisher(
            JointState, contract.WEARER_TORQUE_TOPIC,
            graph_qos.WEARER_TORQUE_QOS) if self.wearer_config is not None else None
        command_qos = graph_qos.effort_command_qos(self.mode)
        #: realtime: the commands, taken by the stepping thread itself (no executor callbacks)
        self.intake: Optional[CommandIntake] = None
        if self.mode == 'lockstep':
            for joint in ACTUATED_JOINTS:
                self.create_subscription(JointState, contract.effort_command_topic(joint),
                                         lambda data, j=joint: self._on_command(j, data),
                                         command_qos, raw=True)
        else:
            self.intake = CommandIntake(Node(COMMAND_NODE, context=self.context,
                                             start_parameter_services=False,
                                             enable_rosout=False),
                                        ACTUATED_JOINTS, command_qos)
        #: /clock is published every this many steps (lockstep: every step)
        self.clock_every = self._clock_every()
        self.create_subscription(JointTrajectory, contract.REFERENCE_TOPIC, self._on_reference,
                                 graph_qos.REFERENCE_QOS, raw=True)
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self._created = time.monotonic()
        self._watch = self.create_timer(0.02, self._watchdog, clock=steady)
        #: joint -> the intruders (full node names) on its command topic, while present
        self.intruders: Dict[str, Tuple[str, ...]] = {}
        self._ownership_check = OwnershipCheck(
            owners={j: '/' + contract.controller_node_name(j) for j in ACTUATED_JOINTS},
            identify_timeout=IDENTIFY_TIMEOUT_S)
        self._ownership = self.create_timer(OWNERSHIP_PERIOD_S, self._check_ownership,
                                            clock=steady)
        self.started = False
        self.get_logger().info(
            f'{self.mode} simulator: expecting commands from {len(self.expected)} joint(s), '
            f'duration {self.duration:g} s; waiting for discovery and the first reference')

    @property
    def k(self) -> int:
        """Return the current step (state k is the next or last one published)."""
        return self.stepper.k

    # ------------------------------------------------------------------ start-up
    def _waiting_for(self) -> Tuple[str, ...]:
        """
        Return what start-up still waits for (empty: discovery is complete).

        Every expected controller node (``mfanftsmc_<joint>``) publishes its command, the
        process of each has its ``/joint_states`` subscription
        (:func:`exo_graph.runtime.missing_controllers`), those and every ``wait_for`` node's
        subscription are matched, every command topic's publishers are identified by node
        name (an intruder is found only once its name is known), and the first reference chunk
        has arrived.
        """
        missing = []
        if self.first_chunk is None:
            missing.append('the first /gait/reference chunk')
        controllers, processes = missing_controllers(self, self.expected)
        missing += controllers
        missing += [f'{contract.effort_command_topic(j)}: the node of {n} publisher(s) to be '
                    'identified' for j, n in sorted(self._ownership_check.unidentified.items())]
        subscribers = {info.node_name for info in
                       self.get_subscriptions_info_by_topic(contract.JOINT_STATES_TOPIC)}
        missing += [f'{name} subscribing to {contract.JOINT_STATES_TOPIC}'
                    for name in self.wait_for if name not in subscribers]
        if contract.RECORDER_NODE in self.wait_for:
            missing += self._recorder_missing()
        if not missing and \
                self.state_pub.get_subscription_count() < processes + len(self.wait_for):
            missing.append(f'the {contract.JOINT_STATES_TOPIC} subscriptions to match')
        return tuple(missing)

    def _recorder_missing(self) -> list:
        """
        Return the per-step topics the recorder does not subscribe to yet.

        A recorder subscribes to a topic once it sees a publisher; a per-step topic keeps 1 s
        of transient-local history, so a recorder that subscribed later than that after step 0
        would miss the first steps: step 0 waits until it records every per-step topic. The
        reference keeps only its last few chunks (transient-local, depth 8): on a loaded
        machine a recorder that subscribed to it some 0.1 s of sim time after step 0 lost the
        chunk covering t = 0, so step 0 waits for that subscription too.
        """
        topics = [contract.CLOCK_TOPIC, contract.REFERENCE_TOPIC]
        topics += [contract.TRUE_JOINT_STATES_TOPIC] if self.truth_pub is not None else []
        topics += [contract.WEARER_TORQUE_TOPIC] if self.wearer_pub is not None else []
        for joint in self.expected:
            topics += [contract.effort_command_topic(joint),
                       contract.controller_state_topic(joint)]
        return [f'{contract.RECORDER_NODE} subscribing to {topic}' for topic in topics
                if not any(i.node_name == contract.RECORDER_NODE
                           for i in self.get_subscriptions_info_by_topic(topic))]

    def _declare_judgement(self) -> 'Judgement':
        """
        Declare what a realtime run is judged by beyond safe torque off (see :class:`Judgement`).

        The lockstep figure the tracking is held to: ``tracking_baseline`` (mm) if given, else
        the max ankle error the gains file's header states (the gain tuner's lockstep run)
        when this run is that run (same duration and scripted switch time); else the tracking
        is reported and not judged.
        """
        from exo_sim.tracking import lockstep_figure
        d = ParameterDescriptor
        prompt = _float_param(self, 'min_prompt_fraction', 0.99,
                              'realtime: the smallest fraction of joint-steps whose applied '
                              'command is at most max_command_age steps old, of a run under '
                              'control')
        if not 0 <= prompt <= 1:
            raise ValueError(f'parameter min_prompt_fraction: expected a fraction in 0..1, got '
                             f'{prompt}')
        self.declare_parameter('max_command_age', 1, d(
            description='realtime: steps a prompt command may be old (0: it answers the state '
                        'published just before the step, as in lockstep)'))
        age = self.get_parameter('max_command_age').value
        if isinstance(age, bool) or not isinstance(age, int) or age < 0:
            raise ValueError(f'parameter max_command_age: expected an integer >= 0, got {age!r}')
        factor = _float_param(self, 'max_tracking_factor', 1.5,
                              'realtime: how many times the lockstep max ankle error a run '
                              'under control may reach')
        if not factor >= 1:
            raise ValueError(f'parameter max_tracking_factor: expected a number >= 1, got '
                             f'{factor}')
        baseline_mm = _float_param(self, 'tracking_baseline', 0.0,
                                   'realtime: the lockstep max ankle error (mm) of this run '
                                   "(0: the gains file's header, when this run is its run)")
        if not (math.isfinite(baseline_mm) and baseline_mm >= 0):
            raise ValueError(f'parameter tracking_baseline: expected mm >= 0, got {baseline_mm}')
        divergence = _float_param(self, 'divergence_error', 0.2,
                                  'realtime: a joint error (rad) that is named at once as a '
                                  'divergence')
        if not divergence > 0:
            raise ValueError(f'parameter divergence_error: expected rad > 0, got {divergence}')
        self.declare_parameter('controller', 'mfanftsmc', d(
            description="realtime: the controllers' law (for the gains file's lockstep figure)"))
        self.declare_parameter('gains_file', '', d(
            description="realtime: the controllers' gains YAML (default: the scenario's gains "
                        'of the law), for its lockstep figure'))
        switch_at = _float_param(self, 'switch_at', -1.0,
                                 "realtime: the gait node's scripted switch time (sim s; "
                                 'negative: none), for the lockstep figure')
        baseline, note = None, ''
        if baseline_mm > 0:
            baseline, note = baseline_mm / 1000.0, 'parameter tracking_baseline'
        else:
            law = self.get_parameter('controller').value
            path = self.get_parameter('gains_file').value
            if not path:
                try:
                    path = str(self.scenario.gains_path(law))
                except ValueError as exc:
                    path, note = '', f'no gains file: {exc}'
            figure = lockstep_figure(path) if path else None
            changed = self._tuned_differs()
            if path and figure is None:
                note = f'{path} states no lockstep figure; set tracking_baseline'
            elif figure is not None and not self.duration:
                note = 'a run until stopped has no lockstep figure; set tracking_baseline'
            elif figure is not None and changed:
                note = (f"the gains file's lockstep figure holds for the scenario as tuned; "
                        f'this run changes {", ".join(changed)}; set '
                        'tracking_baseline')
            elif figure is not None and not figure.holds_for(self.duration, switch_at):
                when = (f'the switch at {switch_at:g} s' if switch_at >= 0
                        else 'no scripted switch')
                note = (f"the gains file's lockstep figure is of a {figure.duration_s:g} s run "
                        f'with the switch at {figure.switch_at_s:g} s, this run is '
                        f'{self.duration:g} s with {when}; set tracking_baseline')
            elif figure is not None:
                baseline, note = figure.max_ankle_error_m, path
        return Judgement(min_prompt_fraction=prompt, max_command_age=int(age),
                         tracking_factor=factor, baseline_m=baseline, baseline_note=note,
                         divergence_rad=divergence)

    def _tuned_differs(self) -> list:
        """Return what this run changes of the scenario the gain tuner ran (empty: nothing)."""
        out = []
        if self.body_mass != 75.0 or self.body_height != 1.75:
            out.append('the body')
        if self.noise.active:
            out.append('the measurement noise')
        for name in ('actuator_config', 'device_config', 'wearer_config'):
            if self.get_parameter(name).value:
                out.append(name)
        if self.wearer_seed != 0:
            out.append('wearer_seed')
        return out

    def _declare_rig(self):
        """
        Declare ``device_config`` and ``wearer_config`` and load them (the scenario's by default).

        Returns the device (:class:`exo_sim.device.DeviceConfig`) and the wearer's
        configuration, each None when there is none (``none``: none even if the scenario has
        one). A bad file ends the start-up with a one-line error naming the parameter.
        """
        d = ParameterDescriptor
        self.declare_parameter('device_config', '', d(
            description="emulated device YAML (default: the scenario's, if any; none: ideal "
                        'drives)'))
        self.declare_parameter('wearer_config', '', d(
            description="wearer model YAML (default: the scenario's, if any; none: a rigid "
                        'wearer)'))
        out = []
        for name, default, load in (
                ('device_config', self.scenario.device_path, 'exo_sim.device:load_device_config'),
                ('wearer_config', self.scenario.wearer_path,
                 'exo_sim.wearer:load_wearer_config')):
            value = self.get_parameter(name).value
            source = None if value == 'none' else (value or default)
            if source is None:
                out.append(None)
                continue
            module, func = load.split(':')
            import importlib
            try:
                out.append(getattr(importlib.import_module(module), func)(str(source)))
            except ValueError as exc:
                text = str(exc)
                text = text[len(name) + 2:] if text.startswith(f'{name}: ') else text
                raise ValueError(f'parameter {name}: {text}') from None
        return tuple(out)

    def _start(self) -> None:
        from exo_sim.rig import build_rig
        chunk = self.first_chunk
        pos = vel = None
        if self.initial_state == 'reference':
            pos = dict(zip(chunk.joint_names, chunk.positions[0]))
            vel = dict(zip(chunk.joint_names, chunk.velocities[0]))
        self.rig = build_rig(body_mass=self.body_mass, body_height=self.body_height,
                             actuator_config=self.actuator_config, device_config=self.device,
                             wearer_config=self.wearer_config, wearer_seed=self.wearer_seed,
                             dt=STEP_NS / 1e9, initial_positions=pos, initial_velocities=vel)
        self.plant = self.rig.plant
        if self.rig.wearer is not None:
            self._wearer_index = [ALL_JOINTS.index(j) for j in self.rig.wearer.joints]
            self._wearer_codec = JointEffortCodec(self.rig.wearer.joints, JOINT_STATES_FRAME)
        self.started = True
        self._ownership_check.start(time.monotonic())
        self.get_logger().info('discovery complete: simulation starts')
        self._mode.start(self.plant)

    # ------------------------------------------------------------------ I/O
    def _clock_every(self) -> int:
        """
        Declare ``clock_period`` and return it in steps.

        Lockstep publishes ``/clock`` every step (the bag's timeline, the gait node's time);
        realtime every 10 ms by default: the gait node needs the time once per chunk, and a
        1 kHz ``/clock`` cost the simulator a publish and the gait node a wake-up every step.
        """
        default = STEP_NS / 1e9 if self.mode == 'lockstep' else REALTIME_CLOCK_PERIOD_S
        period = _float_param(self, 'clock_period', default,
                              'sim s between two /clock messages (a multiple of the 1 ms '
                              'step; default: every step in lockstep, 0.01 in realtime)')
        steps = period * 1e9 / STEP_NS
        if not (steps >= 1 and abs(steps - round(steps)) < 1e-9):
            raise ValueError(f'parameter clock_period: expected a whole number of 1 ms steps '
                             f'(>= 0.001 s), got {period!r}')
        return int(round(steps))

    def publish_state(self) -> None:
        """
        Publish state k on /joint_states, then (every ``clock_period``) /clock (raw CDR).

        The state is the stepper's observation: noise applied. /joint_states goes first: the
        controllers wait for it, /clock is for the tools and the recorder. Then, while the
        controllers compute, the plant prepares the torque-independent part of the next step
        (:meth:`exo_sim.plant.ExoPlant.prepare`; same result, off the critical path).
        """
        obs = self.stepper.observe()
        self.state_pub.publish(self._state_codec.encode(obs.stamp_ns, obs.q, obs.qdot,
                                                        obs.effort))
        if self.truth_pub is not None:
            true = self.plant.state()
            self.truth_pub.publish(self._state_codec.encode(obs.stamp_ns, true.q, true.qdot,
                                                            true.effort))
        if self.stepper.k % self.clock_every == 0:
            self.clock_pub.publish(encode_clock(obs.stamp_ns))
        self.plant.prepare()
        if self.wearer_pub is not None:
            torque = self.plant.wearer_torque
            self.wearer_pub.publish(self._wearer_codec.encode(
                obs.stamp_ns, [torque[i] for i in self._wearer_index]))

    def warn(self, cause: str, text: str) -> None:
        """Log a per-message warning, at most once per second per ``cause``."""
        line = self._throttle.text(cause, text)
        if line is not None:
            self.get_logger().warning(line)

    def publish_status(self, values: Dict[str, float], level: int, message: str) -> None:
        """Publish the realtime counters on /sim/status with a diagnostic level and message."""
        status = DiagnosticStatus(level=level, name='sim_node/realtime', message=message,
                                  hardware_id='exo_sim')
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = time_msg(self.k * STEP_NS)
        self.status_pub.publish(arr)

    def _on_reference(self, data: bytes) -> None:
        try:
            chunk = raw_to_chunk(data)
        except ValueError as exc:
            self.warn('bad_reference', f'ignoring a bad /gait/reference message: '
                                       f'{shorten(str(exc))}')
            return
        with self.lock:
            if self.first_chunk is None and chunk.start_ns == 0:
                self.first_chunk = chunk
        self._mode.on_reference(chunk)

    def _on_command(self, joint: str, data: bytes) -> None:
        """Take a raw command from ``/<joint>/effort_command``: only for ``joint`` itself."""
        command = self.decode_command(joint, data)
        if command is not None:
            self._mode.on_command(joint, *command)

    def decode_command(self, joint: str, data: bytes) -> Optional[Tuple[int, float]]:
        """
        Return ``(stamp_ns, effort)`` of a raw command for ``joint``, or None (refused, logged).

        A command that does not decode, or that names another joint than its topic's, is
        refused with a throttled warning.
        """
        try:
            stamp, name, effort = decode_effort_command(data)
        except ValueError as exc:
            self.warn(('bad_command', joint), f'{contract.effort_command_topic(joint)}: refusing '
                                              f'a command: {shorten(str(exc))}')
            return None
        if name != joint:
            self.warn(('cross_topic', joint), f'{contract.effort_command_topic(joint)}: refusing '
                                              f'a command for joint {shorten(name)} (a topic '
                                              'commands only its own joint)')
            return None
        return stamp, effort

    def _check_ownership(self) -> None:
        """
        Find the command topics with a publisher that is not their owner.

        The owner of ``/<joint>/effort_command`` is the node ``/mfanftsmc_<joint>``; the topic
        must have that one publisher and no other. rclpy's message info carries no publisher
        GID here, so a command cannot be told apart by its sender: while anyone else publishes
        on the topic, none of its commands can be trusted (see :meth:`_Realtime.on_intruders`
        and :meth:`_Lockstep.on_intruders` for what each mode then does).
        """
        publishers = {
            joint: [(i.node_namespace, i.node_name) for i in
                    self.get_publishers_info_by_topic(contract.effort_command_topic(joint))]
            for joint in ACTUATED_JOINTS}
        found = self._ownership_check.update(publishers, time.monotonic())
        if found != self.intruders:
            for joint in sorted(set(found) | set(self.intruders)):
                if found.get(joint) == self.intruders.get(joint):
                    continue
                topic = contract.effort_command_topic(joint)
                if joint in found:
                    self.get_logger().error(
                        f'{topic}: publisher(s) other than its owner '
                        f'/{contract.controller_node_name(joint)}: '
                        f'{", ".join(shorten(n, 80) for n in found[joint])}')
                else:
                    self.get_logger().warning(f'{topic}: only its owner publishes again')
            self.intruders = found
            self._mode.on_intruders(found)

    def _watchdog(self) -> None:
        if not self.started:
            missing = self._waiting_for()
            if not missing:
                self._start()
            elif time.monotonic() - self._created > self.start_timeout:
                self.get_logger().error(
                    f'start-up did not complete within start_timeout={self.start_timeout:g} s; '
                    f'waiting for: {"; ".join(missing)}: stopping')
                self.request_exit(EXIT_STALLED)
            return
        self._mode.watchdog()

    # ------------------------------------------------------------------ end
    def finish(self) -> None:
        """
        Finish the complete run.

        Log it, let the mode add its last word, exit 0 after the linger.
        """
        self.get_logger().info(f'run complete: {self.k} steps ({self.k * STEP_NS / 1e9:.3f} s '
                               f'of sim time)')
        code = self._mode.on_finish()
        start = time.monotonic()
        least, most = start + self.end_linger, start + max(self.end_linger, self.ack_timeout)

        def linger() -> None:
            now = time.monotonic()
            if now < least:
                return
            if self._acknowledged():
                self.request_exit(code)
            elif now >= most:
                self.get_logger().warning(
                    f'not every reader acknowledged the last states within ack_timeout='
                    f'{self.ack_timeout:g} s: a recorder may miss the end of the run')
                self.request_exit(code)
        self._linger = self.create_timer(0.02, linger,
                                         clock=RosClock(clock_type=ClockType.STEADY_TIME))

    def _acknowledged(self) -> bool:
        """
        Whether every reliable reader has acknowledged every state and clock sample.

        A reader starved at the end of the run (a recorder on a busy machine) is repaired only at
        the writer's next heartbeat; exiting before would lose what it has not received. Asked
        without waiting (the linger timer asks again), so the executor keeps running.
        """
        return all_acknowledged([p for p in (self.state_pub, self.clock_pub, self.truth_pub,
                                             self.wearer_pub) if p is not None], 0.0)

    def request_exit(self, code: int) -> None:
        """End the process with ``code`` (after the executor's current callback)."""
        self._exit.request(code)

    def status_values(self) -> Dict[str, float]:
        """Return the realtime counters (also the /sim/status key-values); lockstep: none."""
        return self._mode.status_values()

    def report(self) -> None:
        """Log the end-of-run counters (both modes)."""
        self.get_logger().info(self._mode.summary())

    def stop(self) -> None:
        self._mode.stop()
        if self.plant is not None:
            self.plant.close()


class _Lockstep:
    """The lockstep mode's graph side: a step advances from the callbacks that complete it."""

    def __init__(self, node: SimNode, stepper: LockstepStepper):
        self.node = node
        self.stepper = stepper
        self.log = node.get_logger()

    def start(self, plant) -> None:
        self.stepper.start(plant, time.monotonic())
        self.node.publish_state()

    def on_reference(self, chunk) -> None:
        self.stepper.cover(chunk.end_ns)
        if self.stepper.started:
            self._try_advance()

    def on_intruders(self, intruders) -> None:
        """
        Stop the run while a command topic has a publisher not its owner (exit 4).

        Lockstep is the deterministic mode: a step waits for one command per joint, and with
        an intruder on the topic nothing tells which command is the owner's, so the run's
        result could not be trusted (or reproduced). Stepping on with zero torque would still
        give a run that differs from the law's. So the run stops, with the intruder's name.
        """
        if intruders:
            what = '; '.join(f'{contract.effort_command_topic(j)}: {", ".join(n)}'
                             for j, n in sorted(intruders.items()))
            self.log.error('lockstep run stopped: commands from a node other than the '
                           "joint's controller cannot be told apart from its own "
                           f'({shorten(what)})')
            self.node.request_exit(EXIT_INTRUDER)

    def on_command(self, joint: str, stamp: int, effort: float) -> None:
        verdict = self.stepper.offer(joint, stamp, effort)
        if verdict is Offer.IGNORED:
            return
        if verdict is Offer.WRONG_STEP:
            self.node.warn(('wrong_step', joint),
                           f'{joint}: command for t={stamp / 1e9:.3f} s while waiting for '
                           f't={self.stepper.stamp_ns / 1e9:.3f} s: ignored')
            return
        if verdict is Offer.NON_FINITE:
            self.node.warn(('non_finite', joint), f'{joint}: refusing a non-finite effort '
                                                  'command: zero torque for this step')
        elif verdict is Offer.OVER_LIMIT:
            self.node.warn(('over_limit', joint),
                           f'{joint}: refusing an effort command of {effort:g} N m beyond the '
                           f'torque limit {self.stepper.limits[joint]:g} N m: zero torque for '
                           'this step')
        self._try_advance()

    def _try_advance(self) -> None:
        done = self.stepper.advance(time.monotonic())
        if done is None:
            return
        if done.after_wait:
            self.log.info(f'step {done.step} completed after a wait')
        if done.last:
            self.node.finish()
            return
        self.node.publish_state()

    def watchdog(self) -> None:
        for event in self.stepper.check(time.monotonic()):
            if isinstance(event, SlowStep):
                why = f'commands missing from {", ".join(event.missing)}' if event.missing \
                    else 'the reference does not cover the next step'
                self.log.warning(f'step {event.step} (t={event.step * STEP_NS / 1e9:.3f} s) '
                                 f'has waited {event.waited:.1f} s: {why} (slow steps so far: '
                                 f'{event.slow_steps})')
            elif isinstance(event, Stall):
                self.log.error(f'lockstep stalled at step {event.step} for {event.waited:.1f} s '
                               f'(missing: {", ".join(event.missing) or "reference"}): '
                               'stopping')
                self.node.request_exit(EXIT_STALLED)

    def on_finish(self) -> int:
        return 0

    def status_values(self) -> Dict[str, float]:
        return {}

    def summary(self) -> str:
        return f'lockstep: {self.stepper.k} steps, {self.stepper.slow_steps} slow step(s)'

    def stop(self) -> None:
        pass


@dataclass(frozen=True)
class Judgement:
    """
    What a realtime run is judged by beyond safe torque off (parameters of the simulator).

    ``min_prompt_fraction`` of the joint-steps must apply a command at most
    ``max_command_age`` steps old; the max ankle error must stay within ``tracking_factor``
    times ``baseline_m`` (the lockstep figure; None: not judged, ``baseline_note`` says why,
    else where it comes from); a joint error above ``divergence_rad`` is named while it happens.
    """

    min_prompt_fraction: float
    max_command_age: int
    tracking_factor: float
    baseline_m: Optional[float]
    baseline_note: str
    divergence_rad: float


class _Realtime:
    """
    The realtime mode's graph side: state 0 until every joint answers, then a 1 kHz thread.

    The thread owns the schedule (absolute deadlines on ``time.perf_counter``: it sleeps until
    shortly before the deadline (:class:`exo_sim.stepping.WakeLead`) and spins the rest, takes
    the commands that arrived (:class:`CommandIntake`), steps and publishes); the executor
    thread delivers the reference and runs the timers.
    """

    #: Steps after which the simulator judges whether the machine keeps up (the first half
    #: second), and warns if not.
    EARLY_CHECK_STEPS = 500
    #: The interpreter's switch interval in realtime mode (s): how long the stepping thread may
    #: wait for the GIL held by the executor thread.
    SWITCH_INTERVAL_S = 0.0001

    #: Watchdog ticks (20 ms) between two tracking updates: a divergence is named within 0.2 s
    #: of sim time reaching the executor, well inside a second.
    TRACKING_EVERY = 10

    def __init__(self, node: SimNode, stepper: RealtimeStepper, judgement: Judgement):
        from exo_description.model import load_dh
        from exo_sim.tracking import TrackingMonitor
        self.node = node
        self.stepper = stepper
        self.judgement = judgement
        self.monitor = TrackingMonitor(dh=load_dh(), divergence_rad=judgement.divergence_rad)
        stepper.monitor = self.monitor
        stepper.max_command_age = judgement.max_command_age
        self._ticks = 0
        self._ankle_warned = False
        self.log = node.get_logger()
        if judgement.baseline_m is not None:
            self.log.info(f'realtime: tracking is judged against the lockstep max ankle error '
                          f'{1000 * judgement.baseline_m:.2f} mm ({judgement.baseline_note}), '
                          f'limit x{judgement.tracking_factor:g}')
        else:
            self.log.info(f'realtime: tracking is measured, not judged: '
                          f'{judgement.baseline_note}')
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self._arming = False
        self._armed_since: Optional[float] = None
        #: a second's counters waiting for the executor thread (:meth:`_report_status`)
        self._status_pending = None
        #: the last /sim/status is the verdict's: no second's counters after it
        self._status_lock = threading.Lock()

    def start(self, plant) -> None:
        self._plant = plant
        self.stepper.arm(plant)
        self._arming = True
        self._armed_since = time.monotonic()
        self.node.publish_state()

    def on_reference(self, chunk) -> None:
        self.stepper.cover(chunk.end_ns)
        self.monitor.add_chunk(chunk)

    def on_command(self, joint: str, stamp: int, effort: float,
                   received: Optional[float] = None) -> None:
        # the time it was taken judges a command's age too (no message can latch a joint)
        why = self.stepper.command(joint, stamp, effort,
                                   time.perf_counter() if received is None else received)
        if why is not None:
            self._refused(joint, why)

    def _refused(self, joint: str, why: str) -> None:
        self.node.warn(('refused', joint, why.split(' ', 1)[0]),
                       f'{contract.effort_command_topic(joint)}: refusing a command: {why}')

    def on_intruders(self, intruders) -> None:
        """
        Safe torque off on every joint whose command topic has an intruder, while it lasts.

        The other joints stay under control (what a device would do); the counters show the
        joint's safe-torque-off steps.
        """
        self.stepper.blocked = set(intruders)

    def take_commands(self, now: float) -> None:
        """Hand every command that arrived since the last call to the stepper (at ``now``)."""
        decode = self.node.decode_command
        command = self.stepper.command
        for joint, data in self.node.intake.take():
            decoded = decode(joint, data)
            if decoded is None:
                continue
            why = command(joint, decoded[0], decoded[1], now)
            if why is not None:
                self._refused(joint, why)

    def watchdog(self) -> None:
        if not self._arming:
            self._ticks += 1
            if self._ticks % self.TRACKING_EVERY == 0 and not self.stepper.finished:
                self._track()
            self._report_status()
            return
        self.take_commands(time.perf_counter())  # the answers to state 0 (no thread yet)
        if self.stepper.armed():
            self._arming = False
            self.log.info('every joint answered state 0: the 1 kHz schedule starts')
            # the whole process (the executor and the DDS threads that deliver the commands)
            # just below the stepping thread and on its CPU (elsewhere they would preempt the
            # controllers), and a GIL hand-over within 0.1 ms, not 5
            rt = self.node.rt
            for setting in realtime.apply(priority=max(rt['priority'] - 5, 1) if rt['priority']
                                          else 0, cpus=rt['cpus'],
                                          lock_memory=rt['lock_memory'], whole_process=True,
                                          switch_interval=self.SWITCH_INTERVAL_S):
                log_outcome(self.log, setting.ok, f'realtime: {setting.text}')
            self._thread = threading.Thread(target=self._loop, name='sim_realtime', daemon=True)
            self._thread.start()
        elif time.monotonic() - self._armed_since > self.node.start_timeout:
            self.log.error(f'no answer to state 0 within start_timeout='
                           f'{self.node.start_timeout:g} s from: '
                           f'{", ".join(self.stepper.waiting_for())}: stopping')
            self._arming = False
            self.node.request_exit(EXIT_STALLED)
        else:
            self.node.publish_state()  # state 0 again, for controllers that missed it

    def _track(self) -> None:
        """Match the steps taken since the last call with the reference; name a divergence."""
        for event in self.monitor.update():
            self.log.warning(event.text())
        base = self.judgement.baseline_m
        if base and not self._ankle_warned:
            figures = self.monitor.figures()
            limit = self.judgement.tracking_factor * base
            if figures.max_ankle_error_m > limit:
                self._ankle_warned = True
                self.log.warning(
                    f'realtime tracking: max ankle error {1000 * figures.max_ankle_error_m:.1f} '
                    f"mm passed x{self.judgement.tracking_factor:g} of lockstep's "
                    f'{1000 * base:.2f} mm by t = {self.stepper.sim_time_s:.3f} s; worst joint '
                    f'{figures.worst_joint} {figures.worst_joint_error_rad:.4f} rad; expect a '
                    'NOT-under-control verdict')

    def verdict(self):
        """Return the run's verdict so far (:meth:`RealtimeStepper.verdict`, the judgement's)."""
        j = self.judgement
        return self.stepper.verdict(self.node.max_safe_torque_off,
                                    min_prompt_fraction=j.min_prompt_fraction,
                                    max_command_age=j.max_command_age,
                                    tracking=self.monitor.figures(), baseline_m=j.baseline_m,
                                    tracking_factor=j.tracking_factor,
                                    baseline_note=j.baseline_note)

    def tracking_values(self) -> Dict[str, float]:
        """Return the tracking figures of ``/sim/status`` (after the counters)."""
        figures = self.monitor.figures()
        out = {'tracked_steps': figures.samples,
               'max_ankle_error_mm': round(1000 * figures.max_ankle_error_m, 3),
               'worst_tracking_joint': figures.worst_joint,
               'worst_tracking_error_rad': round(figures.worst_joint_error_rad, 5)}
        base = self.judgement.baseline_m
        if base:
            out['lockstep_max_ankle_error_mm'] = round(1000 * base, 3)
            out['tracking_ratio'] = round(figures.max_ankle_error_m / base, 3)
        return out

    def _loop(self) -> None:
        for setting in realtime.apply(priority=self.node.rt['priority'],
                                      cpus=self.node.rt['cpus']):
            log_outcome(self.log, setting.ok, f'realtime: {setting.text}')
        try:
            with realtime.GcPaused():
                self._steps()
        except Exception:  # noqa: BLE001
            if self.node.context.ok():
                raise
            # Ctrl-C shut the context down while this thread was publishing: a clean stop.

    def _steps(self) -> None:
        st = self.stepper
        clock = time.perf_counter
        sleep = time.sleep
        take = self.take_commands
        wake = WakeLead()  # sleep to the deadline less the learnt wake-up latency, then spin
        st.start(self._plant, clock())
        budget = CpuBudget(clock(), self.EARLY_CHECK_STEPS)
        while not self._stop.is_set() and self.node.context.ok():
            deadline = st.deadline()
            target = deadline - wake.lead
            now = clock()
            if target > now:
                sleep(target - now)
                wake.observe(target, clock())
            while clock() < deadline:
                pass
            start = clock()
            take(start)
            if st.step(start):
                self._status_due()
            self.node.publish_state()
            if budget.due(st.k):
                self._early_check(budget.measure(clock(), st))
            if st.finished:
                self.node.finish()
                return

    def _early_check(self, figures: BudgetFigures) -> None:
        """Say after the first half second whether this machine keeps up with 1 kHz."""
        slow = figures.too_slow(self.node.max_safe_torque_off)
        log_outcome(self.log, not slow, figures.text(slow))

    def _status_due(self) -> None:
        """
        Hand the counters of the last second to the executor thread (the stepping thread).

        Building and publishing the DiagnosticArray (a Python message) took about a
        millisecond, long enough to start the next step late; the watchdog timer publishes it.
        """
        self._status_pending = (self.stepper.window(), self.stepper.status_values(),
                                self.stepper.safe_torque_off())

    def _report_status(self) -> None:
        """Warn about an overload and publish /sim/status for a pending second (executor)."""
        with self._status_lock:
            pending, self._status_pending = self._status_pending, None
            if pending is not None and not self.stepper.finished:
                self._report(*pending)

    def _report(self, window, values, any_off) -> None:
        (steps, off) = window
        limit = self.node.max_safe_torque_off
        if steps and off / steps > limit:
            worst = sorted(self.stepper.expected,
                           key=lambda j: -self.stepper.safe_off_steps[j])[:3]
            self.node.warn('overload', f'realtime overload: safe torque off on {off} of the '
                                       f'last {steps} steps ({off / steps:.1%} > {limit:.1%}); '
                                       f'most so far: {", ".join(worst)}')
        self._publish_status(values=values, any_off=any_off)

    def _publish_status(self, verdict=None, values=None, any_off=None) -> None:
        values = dict(self.stepper.status_values() if values is None else values)
        values.update(self.tracking_values())
        any_off = self.stepper.safe_torque_off() if any_off is None else any_off
        if verdict is not None:
            level = DiagnosticStatus.OK if verdict.ok else DiagnosticStatus.ERROR
            message = verdict.text()
        elif any_off:
            level, message = DiagnosticStatus.WARN, 'safe torque off on some joints'
        else:
            level, message = DiagnosticStatus.OK, 'realtime loop counters'
        self.node.publish_status(values, level, message)

    def on_finish(self) -> int:
        self._track()
        verdict = self.verdict()
        with self._status_lock:
            self._status_pending = None
            self._publish_status(verdict)
        log_outcome(self.log, verdict.ok, verdict.text(), failure='error')
        self._write_stats()
        return 0 if verdict.ok else EXIT_NOT_UNDER_CONTROL

    def _write_stats(self) -> None:
        path = self.node.stats_file
        if not path:
            return
        try:
            stats = self.stepper.statistics()
            stats['tracking'] = self.tracking_values()
            stats['prompt_command_fraction'] = self.stepper.prompt_fraction(
                self.judgement.max_command_age)
            with open(path, 'w', encoding='utf-8') as stream:
                json.dump(stats, stream, indent=1)
        except OSError as exc:
            self.log.error(f'parameter stats_file: cannot write {path}: {exc.strerror}')

    def status_values(self) -> Dict[str, float]:
        return self.stepper.status_values()

    def summary(self) -> str:
        line = 'realtime counters: ' + ', '.join(
            f'{k}={v}' for k, v in self.stepper.status_values().items())
        if self.stepper.started and not self.stepper.finished:
            # stopped before the end (Ctrl-C): say how it went, without changing the exit code
            self._track()
            line += '\n' + self.verdict().text()
        return line

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)


def build_nodes(args, exit_: ProcessExit):
    """Build the simulator node of this process."""
    return [SimNode(exit_=exit_)]


def _shutdown(nodes) -> None:
    for node in nodes:
        node.stop()
        node.report()


def main(args=None) -> int:
    """Entry point of ``sim_node``."""
    return run_nodes(build_nodes, args, on_shutdown=_shutdown)


if __name__ == '__main__':
    raise SystemExit(main())
