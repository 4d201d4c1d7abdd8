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
    Steps on the wall clock at 1 kHz, zero-order-holding the latest command per joint; a
    command older than ``command_timeout`` (sim s) is replaced by zero torque (safe torque off).
    Counts missing/stale commands per joint, late commands, overruns and the step period's
    jitter; publishes them on ``/sim/status`` (``diagnostic_msgs/msg/DiagnosticArray``, latched)
    every second and at the end, and logs them at exit.

Measurement noise: ``noise_q_std`` (rad) and ``noise_qdot_std`` (rad/s), default 0, add
Gaussian noise to the actuated joints' position and velocity in the published ``/joint_states``
only (the plant's true state is unchanged), from a generator seeded by ``noise_seed``
(:mod:`exo_sim.noise`), so lockstep runs stay deterministic.

With ``duration`` > 0 (sim s) the node exits 0 after that many steps (the launch file then shuts
the graph down).

The stepping itself (what a step waits for, the plant step, the timeout/stall and realtime
counters) is plain Python in :mod:`exo_sim.stepping`; this node is its graph adapter.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Dict, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_gait.messages import msg_to_chunk
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.contract import STEP_NS
from exo_graph.runtime import declare_scenario, ProcessExit, run_nodes
from exo_graph.stamps import stamp_ns_of
from exo_sim.messages import clock_msg, joint_state_msg, time_msg
from exo_sim.noise import MeasurementNoise
from exo_sim.stepping import (LockstepStepper, Offer, RealtimeStepper, SlowStep, Stall)

MODES = ('lockstep', 'realtime')
#: The controller layer's node names are this prefix + the joint name.
CONTROLLER_NODE_PREFIX = 'mfanftsmc_'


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
        self.end_linger = _float_param(self, 'end_linger', 0.5,
                                       'wall s to stay up after the last step, so that the '
                                       "last steps' messages reach recorders before shutdown")
        self.declare_parameter('wait_for', '', d(
            description='comma-separated node names (e.g. the recorder) whose /joint_states '
                        'subscription must be discovered before step 0'))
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

        self.total_steps = int(round(self.duration * 1e9 / STEP_NS)) if self.duration else 0
        # the mode is chosen once: its stepper (exo_sim.stepping) and its graph-side driver
        if self.mode == 'lockstep':
            self._mode = _Lockstep(self, LockstepStepper(
                self.expected, self.noise, total_steps=self.total_steps,
                step_timeout=self.step_timeout, stall_limit=self.stall_limit))
        else:
            self._mode = _Realtime(self, RealtimeStepper(
                self.expected, self.noise, command_timeout_ns=int(self.command_timeout * 1e9),
                total_steps=self.total_steps))
        self.stepper = self._mode.stepper
        self.plant = None
        self.first_chunk = None
        self.lock = threading.Lock()

        self.clock_pub = self.create_publisher(Clock, contract.CLOCK_TOPIC, graph_qos.CLOCK_QOS)
        self.state_pub = self.create_publisher(JointState, contract.JOINT_STATES_TOPIC,
                                               graph_qos.JOINT_STATES_QOS)
        self.status_pub = self.create_publisher(DiagnosticArray, contract.SIM_STATUS_TOPIC,
                                                graph_qos.SIM_STATUS_QOS)
        for joint in ACTUATED_JOINTS:
            self.create_subscription(JointState, contract.effort_command_topic(joint),
                                     self._on_command, graph_qos.EFFORT_COMMAND_QOS)
        self.create_subscription(JointTrajectory, contract.REFERENCE_TOPIC, self._on_reference,
                                 graph_qos.REFERENCE_QOS)
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self._watch = self.create_timer(0.02, self._watchdog, clock=steady)
        self.started = False
        self.get_logger().info(
            f'{self.mode} simulator: expecting commands from {len(self.expected)} joint(s), '
            f'duration {self.duration:g} s; waiting for discovery and the first reference')

    @property
    def k(self) -> int:
        """Return the current step (state k is the next or last one published)."""
        return self.stepper.k

    # ------------------------------------------------------------------ start-up
    def _discovered(self) -> bool:
        if self.first_chunk is None:
            return False
        # every expected controller node (mfanftsmc_<joint>) subscribes to /joint_states ...
        subscribers = {info.node_name for info in
                       self.get_subscriptions_info_by_topic(contract.JOINT_STATES_TOPIC)}
        if not all(CONTROLLER_NODE_PREFIX + j in subscribers for j in self.expected):
            return False
        if not all(name in subscribers for name in self.wait_for):
            return False
        if self.state_pub.get_subscription_count() < len(self.expected) + len(self.wait_for):
            return False
        # ... and publishes its command
        return all(self.count_publishers(contract.effort_command_topic(j)) >= 1
                   for j in self.expected)

    def _start(self) -> None:
        from exo_sim.plant import ExoPlant
        chunk = self.first_chunk
        pos = vel = None
        if self.initial_state == 'reference':
            pos = dict(zip(chunk.joint_names, chunk.positions[0]))
            vel = dict(zip(chunk.joint_names, chunk.velocities[0]))
        self.plant = ExoPlant(body_mass=self.body_mass, body_height=self.body_height,
                              actuator_config=self.actuator_config, dt=STEP_NS / 1e9,
                              initial_positions=pos, initial_velocities=vel)
        self.started = True
        self.get_logger().info('discovery complete: simulation starts')
        self._mode.start(self.plant)

    # ------------------------------------------------------------------ I/O
    def publish_state(self) -> None:
        """
        Publish state k on /clock and /joint_states.

        The state is the stepper's observation: noise applied.
        """
        obs = self.stepper.observe()
        self.clock_pub.publish(clock_msg(obs.stamp_ns))
        self.state_pub.publish(joint_state_msg(obs.stamp_ns, ALL_JOINTS, obs.q, obs.qdot,
                                               obs.effort))

    def publish_status(self, values: Dict[str, float], warn: bool) -> None:
        """Publish the realtime counters on /sim/status (WARN when safe torque off)."""
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name='sim_node/realtime',
                                  message='realtime loop counters', hardware_id='exo_sim')
        if warn:
            status.level = DiagnosticStatus.WARN
            status.message = 'safe torque off on some joints'
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = time_msg(self.k * STEP_NS)
        self.status_pub.publish(arr)

    def _on_reference(self, msg: JointTrajectory) -> None:
        try:
            chunk = msg_to_chunk(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring a bad /gait/reference message: {exc}')
            return
        with self.lock:
            if self.first_chunk is None and chunk.start_ns == 0:
                self.first_chunk = chunk
        self._mode.on_reference(chunk)

    def _on_command(self, msg: JointState) -> None:
        if len(msg.name) != 1 or len(msg.effort) != 1:
            self.get_logger().warning('ignoring an effort command without exactly one name '
                                      'and one effort')
            return
        self._mode.on_command(msg.name[0], stamp_ns_of(msg.header.stamp), msg.effort[0])

    def _watchdog(self) -> None:
        if not self.started:
            if self._discovered():
                self._start()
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
        self._mode.on_finish()
        if self.end_linger > 0:
            deadline = time.monotonic() + self.end_linger
            self._linger = self.create_timer(
                0.02, lambda: time.monotonic() >= deadline and self.request_exit(0),
                clock=RosClock(clock_type=ClockType.STEADY_TIME))
        else:
            self.request_exit(0)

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

    def on_command(self, joint: str, stamp: int, effort: float) -> None:
        verdict = self.stepper.offer(joint, stamp, effort)
        if verdict is Offer.IGNORED:
            return
        if verdict is Offer.WRONG_STEP:
            self.log.warning(f'{joint}: command for t={stamp / 1e9:.3f} s while waiting for '
                             f't={self.stepper.stamp_ns / 1e9:.3f} s: ignored')
            return
        if verdict is Offer.NON_FINITE:
            self.log.warning(f'{joint}: non-finite effort command: zero torque')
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
                self.node.request_exit(1)

    def on_finish(self) -> None:
        pass

    def status_values(self) -> Dict[str, float]:
        return {}

    def summary(self) -> str:
        return f'lockstep: {self.stepper.k} steps, {self.stepper.slow_steps} slow step(s)'

    def stop(self) -> None:
        pass


class _Realtime:
    """The realtime mode's graph side: a thread on the wall clock at 1 kHz."""

    def __init__(self, node: SimNode, stepper: RealtimeStepper):
        self.node = node
        self.stepper = stepper
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()

    def start(self, plant) -> None:
        self._plant = plant
        self._thread = threading.Thread(target=self._loop, name='sim_realtime', daemon=True)
        self._thread.start()

    def on_reference(self, chunk) -> None:
        pass

    def on_command(self, joint: str, stamp: int, effort: float) -> None:
        self.stepper.command(joint, stamp, effort)

    def watchdog(self) -> None:
        pass

    def _loop(self) -> None:
        try:
            self._steps()
        except Exception:  # noqa: BLE001
            if self.node.context.ok():
                raise
            # Ctrl-C shut the context down while this thread was publishing: a clean stop.

    def _steps(self) -> None:
        st = self.stepper
        st.start(self._plant, time.perf_counter())
        while not self._stop.is_set() and self.node.context.ok():
            deadline = st.deadline()
            now = time.perf_counter()
            if deadline - now > 0.0005:
                time.sleep(deadline - now - 0.0003)
            while time.perf_counter() < deadline:
                pass
            start = time.perf_counter()
            self.node.publish_state()
            if st.step(start):
                self._publish_status()
            if st.finished:
                self.node.finish()
                return

    def _publish_status(self) -> None:
        self.node.publish_status(self.stepper.status_values(), self.stepper.safe_torque_off())

    def on_finish(self) -> None:
        self._publish_status()

    def status_values(self) -> Dict[str, float]:
        return self.stepper.status_values()

    def summary(self) -> str:
        return 'realtime counters: ' + ', '.join(
            f'{k}={v}' for k, v in self.stepper.status_values().items())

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
