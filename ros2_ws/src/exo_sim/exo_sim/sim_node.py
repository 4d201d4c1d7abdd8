"""The simulator node: the PyBullet plant of :mod:`exo_sim.plant` on the ROS graph.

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

from exo_graph import contract
from exo_graph.contract import STEP_NS
from exo_graph import qos as graph_qos
from exo_graph.stamps import stamp_ns_of
from exo_description.scenario import DEFAULT_SCENARIO, load_scenario
from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_graph.runtime import ProcessExit, run_nodes
from exo_gait.messages import msg_to_chunk
from exo_sim.messages import clock_msg, joint_state_msg, time_msg
from exo_sim.noise import MeasurementNoise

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
    """Thin adapter: plant core + lockstep/realtime stepping + graph I/O."""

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
        self.duration = _float_param(self, 'duration', 0.0, 'sim seconds to run (0: until stopped)')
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
        self.declare_parameter('scenario', DEFAULT_SCENARIO, d(
            description="scenario (rehab | paper): the drives, unless actuator_config is set"))
        self.scenario = load_scenario(self.get_parameter('scenario').value)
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
        self.total_steps = int(round(self.duration * 1e9 / STEP_NS)) if self.duration else 0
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

        self.plant = None
        self.k = 0
        self.covered_ns: Optional[int] = None
        self.first_chunk = None
        self.commands: Dict[str, float] = {}
        self.finished = False
        self.waits = 0
        self.wait_started = None
        self.wait_reported = False
        self.lock = threading.Lock()
        # realtime bookkeeping
        self.latest: Dict[str, tuple] = {}
        self.counters = {'steps': 0, 'overruns': 0, 'late_commands': 0,
                         'max_jitter_us': 0.0, 'sum_jitter_us': 0.0, 'sum_jitter2_us': 0.0}
        self.safe_off_steps = {j: 0 for j in ACTUATED_JOINTS}
        self.missing_steps = {j: 0 for j in self.expected}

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
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self.started = False
        self.get_logger().info(
            f'{self.mode} simulator: expecting commands from {len(self.expected)} joint(s), '
            f'duration {self.duration:g} s; waiting for discovery and the first reference')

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
        if self.mode == 'lockstep':
            self._publish_state()
            self.wait_started = time.monotonic()
        else:
            self._thread = threading.Thread(target=self._realtime_loop, name='sim_realtime',
                                            daemon=True)
            self._thread.start()

    # ------------------------------------------------------------------ I/O
    def _publish_state(self) -> None:
        stamp = self.k * STEP_NS
        st = self.plant.state()
        q, qdot = self.noise.apply(st.q, st.qdot)
        self.clock_pub.publish(clock_msg(stamp))
        self.state_pub.publish(joint_state_msg(stamp, ALL_JOINTS, q, qdot, st.effort))

    def _on_reference(self, msg: JointTrajectory) -> None:
        try:
            chunk = msg_to_chunk(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring a bad /gait/reference message: {exc}')
            return
        with self.lock:
            if self.first_chunk is None and chunk.start_ns == 0:
                self.first_chunk = chunk
            if self.covered_ns is None or chunk.end_ns > self.covered_ns:
                self.covered_ns = chunk.end_ns
        if self.mode == 'lockstep' and self.started:
            self._try_advance()

    def _on_command(self, msg: JointState) -> None:
        if len(msg.name) != 1 or len(msg.effort) != 1:
            self.get_logger().warning('ignoring an effort command without exactly one name '
                                      'and one effort')
            return
        joint, effort = msg.name[0], msg.effort[0]
        stamp = stamp_ns_of(msg.header.stamp)
        if self.mode == 'realtime':
            with self.lock:
                if self.started and stamp < self.k * STEP_NS - STEP_NS:
                    self.counters['late_commands'] += 1
                prev = self.latest.get(joint)
                if prev is None or stamp >= prev[1]:
                    self.latest[joint] = (effort, stamp)
            return
        if not self.started or joint not in self.expected:
            return
        if stamp != self.k * STEP_NS:
            self.get_logger().warning(f'{joint}: command for t={stamp / 1e9:.3f} s while '
                                      f'waiting for t={self.k * STEP_NS / 1e9:.3f} s: ignored')
            return
        if not math.isfinite(effort):
            self.get_logger().warning(f'{joint}: non-finite effort command: zero torque')
            effort = 0.0
        self.commands[joint] = effort
        self._try_advance()

    # ------------------------------------------------------------------ lockstep
    def _try_advance(self) -> None:
        if self.finished or len(self.commands) < len(self.expected):
            return
        next_stamp = (self.k + 1) * STEP_NS
        last = self.total_steps and self.k + 1 >= self.total_steps
        if not last and (self.covered_ns is None or self.covered_ns <= next_stamp):
            return
        taus = [self.commands.get(j, 0.0) for j in ACTUATED_JOINTS]
        self.commands = {}
        self.plant.step(taus)
        self.k += 1
        if self.wait_reported:
            self.get_logger().info(f'step {self.k - 1} completed after a wait')
        self.wait_started = time.monotonic()
        self.wait_reported = False
        if last:
            self._finish()
            return
        self._publish_state()

    def _watchdog(self) -> None:
        if not self.started:
            if self._discovered():
                self._start()
            return
        if self.mode != 'lockstep' or self.finished or self.wait_started is None:
            return
        waited = time.monotonic() - self.wait_started
        if waited > self.step_timeout and not self.wait_reported:
            self.waits += 1
            self.wait_reported = True
            missing = [j for j in self.expected if j not in self.commands]
            why = f'commands missing from {", ".join(missing)}' if missing else \
                'the reference does not cover the next step'
            self.get_logger().warning(f'step {self.k} (t={self.k * STEP_NS / 1e9:.3f} s) has '
                                      f'waited {waited:.1f} s: {why} (slow steps so far: '
                                      f'{self.waits})')
        if waited > self.stall_limit:
            missing = [j for j in self.expected if j not in self.commands]
            self.get_logger().error(f'lockstep stalled at step {self.k} for {waited:.1f} s '
                                    f'(missing: {", ".join(missing) or "reference"}): stopping')
            self.finished = True
            self._exit.request(1)

    # ------------------------------------------------------------------ realtime
    def _realtime_loop(self) -> None:
        try:
            self._realtime_steps()
        except Exception:  # noqa: BLE001
            if self.context.ok():
                raise
            # Ctrl-C shut the context down while this thread was publishing: a clean stop.

    def _realtime_steps(self) -> None:
        dt = STEP_NS / 1e9
        timeout_ns = int(self.command_timeout * 1e9)
        t0 = time.perf_counter()
        last_status = t0
        prev_start = None
        while not self._stop.is_set() and self.context.ok():
            deadline = t0 + self.k * dt
            now = time.perf_counter()
            if deadline - now > 0.0005:
                time.sleep(deadline - now - 0.0003)
            while time.perf_counter() < deadline:
                pass
            start = time.perf_counter()
            jitter = (start - deadline) * 1e6
            c = self.counters
            if prev_start is not None and start - prev_start > 2 * dt:
                c['overruns'] += 1
            prev_start = start
            c['max_jitter_us'] = max(c['max_jitter_us'], jitter)
            c['sum_jitter_us'] += jitter
            c['sum_jitter2_us'] += jitter * jitter
            stamp = self.k * STEP_NS
            self._publish_state()
            taus = []
            with self.lock:
                for j in ACTUATED_JOINTS:
                    cmd = self.latest.get(j)
                    if cmd is None or stamp - cmd[1] > timeout_ns or not math.isfinite(cmd[0]):
                        taus.append(0.0)
                        if j in self.missing_steps:
                            self.safe_off_steps[j] += 1
                    else:
                        taus.append(cmd[0])
            self.plant.step(taus)
            self.k += 1
            c['steps'] += 1
            if start - last_status >= 1.0:
                last_status = start
                self._publish_status()
            if self.total_steps and self.k >= self.total_steps:
                self._finish()
                return

    def status_values(self) -> Dict[str, float]:
        """The realtime counters (also the /sim/status key-values)."""
        c = self.counters
        n = max(c['steps'], 1)
        mean = c['sum_jitter_us'] / n
        std = math.sqrt(max(c['sum_jitter2_us'] / n - mean * mean, 0.0))
        out = {'steps': c['steps'], 'overruns': c['overruns'],
               'late_commands': c['late_commands'], 'jitter_mean_us': round(mean, 1),
               'jitter_std_us': round(std, 1), 'jitter_max_us': round(c['max_jitter_us'], 1),
               'sim_time_s': self.k * STEP_NS / 1e9}
        for j in self.expected:
            out[f'safe_torque_off_steps/{j}'] = self.safe_off_steps[j]
        return out

    def _publish_status(self) -> None:
        values = self.status_values()
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name='sim_node/realtime',
                                  message='realtime loop counters', hardware_id='exo_sim')
        if any(v for k, v in values.items() if k.startswith('safe_torque_off')):
            status.level = DiagnosticStatus.WARN
            status.message = 'safe torque off on some joints'
        status.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = time_msg(self.k * STEP_NS)
        self.status_pub.publish(arr)

    # ------------------------------------------------------------------ end
    def _finish(self) -> None:
        self.finished = True
        self.get_logger().info(f'run complete: {self.k} steps ({self.k * STEP_NS / 1e9:.3f} s '
                               f'of sim time)')
        if self.mode == 'realtime':
            self._publish_status()
        if self.end_linger > 0:
            deadline = time.monotonic() + self.end_linger
            self._linger = self.create_timer(
                0.02, lambda: time.monotonic() >= deadline and self._exit.request(0),
                clock=RosClock(clock_type=ClockType.STEADY_TIME))
        else:
            self._exit.request(0)

    def report(self) -> None:
        """Log the end-of-run counters (both modes)."""
        if self.mode == 'realtime':
            values = self.status_values()
            self.get_logger().info('realtime counters: ' + ', '.join(
                f'{k}={v}' for k, v in values.items()))
        else:
            self.get_logger().info(f'lockstep: {self.k} steps, {self.waits} slow step(s)')

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        if self.plant is not None:
            self.plant.close()


def build_nodes(args, exit_: ProcessExit):
    """The simulator node of this process."""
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
