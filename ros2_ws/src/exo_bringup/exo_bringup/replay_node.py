"""
The replay's node: publishes a recording's steps one at a time and checks the answers.

Used by :mod:`exo_bringup.replay` (``ros2 run exo_bringup replay``), which loads the recording,
starts the controller process and spins this node; it imports rclpy, the replay module does
only when a replay runs.
"""

from __future__ import annotations

import math
import os
import time
from typing import Dict, List, Optional

from rcl_interfaces.srv import SetParametersAtomically
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from exo_bringup.replay import (_fmt_t, ControllerProcess, efforts_equal, LOOKAHEAD_NS, Outcome,
                                PROG, Recording, WATCHDOG_PERIOD_S)
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.runtime import missing_controllers
from exo_graph.stamps import stamp_ns_of, time_msg


class ReplayNode(Node):
    """Publishes the recorded steps one at a time and checks the controllers' answers."""

    def __init__(self, recording: Recording, controllers: ControllerProcess, *,
                 tolerance: float, timeout_s: float, startup_timeout_s: float,
                 progress_s: float):
        super().__init__('replay')
        self.rec = recording
        self.controllers = controllers
        self.tolerance = tolerance
        self.timeout_s = timeout_s
        self.startup_timeout_s = startup_timeout_s
        self.progress_s = progress_s
        self.joints = recording.joints
        self.outcome: Optional[Outcome] = None
        self.k = -1  # step being answered (-1: not started)
        self.answers: Dict[str, float] = {}
        self.next_chunk = 0
        self.max_diff = 0.0
        self.ignored = 0
        self.wall0 = None
        self.step_started = None
        self.created = time.monotonic()
        self.next_progress = None
        #: Returns True once a stop (SIGINT/SIGTERM) was requested.
        self.stopping = lambda: False
        self.clock_pub = self.create_publisher(Clock, contract.CLOCK_TOPIC, graph_qos.CLOCK_QOS)
        self.state_pub = self.create_publisher(JointState, contract.JOINT_STATES_TOPIC,
                                               graph_qos.JOINT_STATES_QOS)
        self.ref_pub = self.create_publisher(JointTrajectory, contract.REFERENCE_TOPIC,
                                             graph_qos.REFERENCE_QOS)
        #: joints whose recorded gain changes are set through their node's parameter service
        self.param_clients = {}
        for joint in sorted({j for by_joint in recording.gain_changes.values()
                             for j in by_joint}):
            node = contract.controller_node_name(joint)
            self.param_clients[joint] = self.create_client(
                SetParametersAtomically, f'/{node}/set_parameters_atomically')
        #: step whose recorded gain changes have been set (-1: none yet)
        self.gains_set_for = -1
        #: joint -> pending set_parameters_atomically future of the current step
        self.setting: Dict[str, object] = {}
        self.gain_changes_applied = 0
        self.cmd_subs = {}
        for joint in self.joints:
            self.cmd_subs[joint] = self.create_subscription(
                JointState, contract.effort_command_topic(joint),
                lambda msg, joint=joint: self._on_command(joint, msg),
                graph_qos.EFFORT_COMMAND_QOS)
        self._clock_msg = Clock()
        steady = RosClock(clock_type=ClockType.STEADY_TIME)
        self._watch = self.create_timer(WATCHDOG_PERIOD_S, self._watchdog, clock=steady)
        self.get_logger().info(
            f'replaying {len(recording.stamps)} steps of {recording.path} for '
            f'{len(self.joints)} joint(s); reference: {recording.reference}; waiting for '
            'the controllers')
        for note in recording.notes:
            self.get_logger().warning(note)

    # -------------------------------------------------------------- start-up
    def _not_ready(self) -> List[str]:
        """
        Joints whose controller node is not discovered yet.

        Each joint's node publishes its command; the controller process hosting it (told by the
        DDS participant) must have its one /joint_states and its one /gait/reference
        subscription matched too (they may be on another of its nodes).
        """
        controllers, processes = missing_controllers(
            self, self.joints, (contract.JOINT_STATES_TOPIC, contract.REFERENCE_TOPIC))
        missing = [j for j in self.joints if self.cmd_subs[j].get_publisher_count() < 1
                   or (j in self.param_clients and not self.param_clients[j].service_is_ready())]
        if controllers or (not missing and (
                self.state_pub.get_subscription_count() < processes
                or self.ref_pub.get_subscription_count() < processes)):
            return list(self.joints)
        return missing

    def _start(self) -> None:
        publishers = self.count_publishers(contract.JOINT_STATES_TOPIC)
        if publishers > 1:
            domain = os.environ.get('ROS_DOMAIN_ID', '0')
            self._finish(1, f'{PROG}: error: another node publishes /joint_states on '
                            f'ROS_DOMAIN_ID {domain} (a running graph?): replay needs a '
                            'domain of its own')
            return
        self.get_logger().info('controllers discovered: replay starts')
        self.wall0 = time.monotonic()
        self.next_progress = self.wall0 + self.progress_s
        self._publish_step(0)

    # -------------------------------------------------------------- stepping
    def _publish_step(self, k: int) -> None:
        changes = self.rec.gain_changes.get(k)
        if changes and self.gains_set_for != k:
            self._set_gains(k, changes)  # step k is published once every set succeeded
            return
        stamp = self.rec.stamps[k]
        chunks = self.rec.chunks
        while self.next_chunk < len(chunks) and \
                chunks[self.next_chunk][0] <= stamp + LOOKAHEAD_NS:
            self.ref_pub.publish(chunks[self.next_chunk][2])
            self.next_chunk += 1
        self.k = k
        self.answers = {}
        self.step_started = time.monotonic()
        self._clock_msg.clock = time_msg(stamp)
        self.clock_pub.publish(self._clock_msg)
        self.state_pub.publish(self.rec.states[k])

    def _set_gains(self, k: int, changes: Dict[str, list]) -> None:
        """Set step k's recorded gain changes on the controllers (one atomic set per joint)."""
        self.k = k
        self.answers = {}
        self.step_started = time.monotonic()
        self.setting = {}
        for joint, params in changes.items():
            what = ', '.join(f'{p.name} = {p.value.double_value!r}' for p in params)
            self.get_logger().info(f'step {k} (t = {_fmt_t(self.rec.stamps[k])}): setting the '
                                   f'recorded gain change of {joint}: {what}')
            future = self.param_clients[joint].call_async(
                SetParametersAtomically.Request(parameters=params))
            self.setting[joint] = future
        for joint, future in list(self.setting.items()):
            future.add_done_callback(lambda f, joint=joint: self._on_set_result(k, joint, f))

    def _on_set_result(self, k: int, joint: str, future) -> None:
        if self.outcome is not None or k != self.k or joint not in self.setting:
            return
        try:
            result = future.result().result
        except Exception as err:  # noqa: BLE001 - a cancelled or failed request
            result = None
            reason = str(err) or type(err).__name__
        else:
            reason = result.reason
        if result is None or not result.successful:
            self._finish(1, f'{PROG}: error: the controller of {joint} refused the recorded '
                            f'gain change of step {k} (t = {_fmt_t(self.rec.stamps[k])}): '
                            f'{reason}')
            return
        del self.setting[joint]
        self.gain_changes_applied += 1
        if not self.setting:
            self.gains_set_for = k
            self._publish_step(k)

    def _on_command(self, joint: str, msg) -> None:
        if self.outcome is not None or self.k < 0:
            return
        stamp = stamp_ns_of(msg.header.stamp)
        if stamp != self.rec.stamps[self.k] or joint in self.answers or \
                len(msg.effort) != 1:
            self.ignored += 1
            return
        self.answers[joint] = msg.effort[0]
        if len(self.answers) == len(self.joints):
            self._check_step()

    def _check_step(self) -> None:
        k = self.k
        differing = []
        for joint in self.joints:
            recorded, replayed = self.rec.efforts[joint][k], self.answers[joint]
            if math.isfinite(recorded) and math.isfinite(replayed):
                self.max_diff = max(self.max_diff, abs(recorded - replayed))
            if not efforts_equal(recorded, replayed, self.tolerance):
                differing.append((joint, recorded, replayed))
        if differing:
            joint, recorded, replayed = differing[0]
            others = f' ({len(differing)} of {len(self.joints)} joints differ at this step)' \
                if len(differing) > 1 else ''
            self._finish(1, f'{PROG}: DIFFERENCE at step {k} (t = '
                            f'{_fmt_t(self.rec.stamps[k])}) joint {joint}: recorded '
                            f'{recorded!r}, replayed {replayed!r}{others}', verdict=True)
            return
        if k + 1 == len(self.rec.stamps):
            wall = time.monotonic() - self.wall0
            how = 'bit for bit' if self.tolerance == 0.0 else \
                f'within tolerance {self.tolerance:g}'
            gains = f'gain changes applied: {self.gain_changes_applied}; ' \
                if self.gain_changes_applied else ''
            self._finish(0, f'{PROG}: OK: {k + 1} steps x {len(self.joints)} joints equal '
                            f'{how} to {self.rec.path}; max abs difference '
                            f'{self.max_diff:.6g}; reference: {self.rec.reference}; {gains}'
                            f'wall {wall:.1f} s ({(k + 1) / max(wall, 1e-9):.0f} steps/s)',
                         verdict=True)
            return
        self._publish_step(k + 1)

    # -------------------------------------------------------------- watchdog
    def _watchdog(self) -> None:
        if self.outcome is not None or self.stopping():
            return  # (a terminal Ctrl-C also stops the controllers: not their failure)
        code = self.controllers.poll()
        if code is not None:
            where = 'before it was ready' if self.k < 0 else \
                f'at step {self.k} (t = {_fmt_t(self.rec.stamps[self.k])})'
            self._finish(2 if code == 2 and self.k < 0 else 1,
                         f'{PROG}: error: the controller process exited with code {code} '
                         f'{where}: {self.controllers.error_line()}')
            return
        now = time.monotonic()
        if self.k < 0:
            missing = self._not_ready()
            if not missing:
                self._start()
            elif now - self.created > self.startup_timeout_s:
                self._finish(1, f'{PROG}: error: the controllers of '
                                f'{", ".join(missing)} were not discovered within '
                                f'{self.startup_timeout_s:g} s')
            return
        if now - self.step_started > self.timeout_s and self.setting:
            self._finish(1, f'{PROG}: error: no answer to the recorded gain change of step '
                            f'{self.k} (t = {_fmt_t(self.rec.stamps[self.k])}) from the '
                            f'parameter service of {", ".join(sorted(self.setting))} within '
                            f'{self.timeout_s:g} s')
            return
        if now - self.step_started > self.timeout_s:
            missing = [j for j in self.joints if j not in self.answers]
            self._finish(1, f'{PROG}: error: no effort command for step {self.k} (t = '
                            f'{_fmt_t(self.rec.stamps[self.k])}) from '
                            f'{", ".join(missing)} within {self.timeout_s:g} s')
            return
        if now >= self.next_progress:
            self.next_progress = now + self.progress_s
            done = self.k
            self.get_logger().info(
                f'step {done} / {len(self.rec.stamps)} (t = '
                f'{_fmt_t(self.rec.stamps[self.k])}), '
                f'{done / max(now - self.wall0, 1e-9):.0f} steps/s')

    def _finish(self, code: int, line: str, verdict: bool = False) -> None:
        if self.outcome is None:
            self.outcome = Outcome(code, line, verdict)
