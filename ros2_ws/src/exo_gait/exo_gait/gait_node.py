"""
The gait node: look-ahead reference chunks on /gait/reference, the intention-driven switch.

``ros2 run exo_gait gait_node [--ros-args -p switch_at:=4.0]``

* Publishes ``/gait/reference`` (``trajectory_msgs/msg/JointTrajectory``, 10 actuated joints,
  positions/velocities/accelerations, ``header.stamp`` + ``time_from_start`` in sim time) as
  chunks of ``chunk_steps`` samples, always ``lookahead_chunks`` chunks ahead of the sim time on
  ``/clock``, so controllers never wait on this node inside a step.
* ``/gait/intention`` (``std_msgs/msg/String``): ``fast`` schedules the eqs. (25)-(26) switch at
  the first instant not yet covered by a published chunk (nothing already sent is rewritten,
  so lockstep stays deterministic; the delay is at most the look-ahead, < 100 ms of sim time).
  ``slow`` while slow changes nothing. The rule is exact: only the strings ``fast`` and
  ``slow`` are accepted (case-sensitive, no whitespace stripped: ``FAST`` and `` fast`` are
  refused); anything else is refused with a warning naming the accepted values and showing
  the value through :func:`exo_graph.throttle.shorten` (its repr, cut to 200 characters).
* The topic is open to any process on the domain (no DDS security here, docs/security.md), so
  every per-message log line is throttled with :class:`exo_graph.throttle.Throttle`: at most
  one line per second per cause (refused value, ``slow`` in fast mode, repeated ``fast`` ...),
  carrying the count suppressed since the previous one; counts still pending at shutdown are
  logged then.
* ``/gait/mode`` (``exo_msgs/msg/GaitMode``, transient-local), on every mode change: the
  ``mode`` (``slow``, ``transition``, ``fast``), its ``stamp`` (the /clock time it was seen at),
  the scheduled switch's ``switch_time`` Ts and ``transient_end`` Ts + T0 (s of sim time; NaN
  before a switch is scheduled). Before exo_msgs it was a std_msgs/msg/String of the mode.
* Parameter ``switch_at`` (sim s, negative = none) schedules the same switch for scripted runs.
* Time: the node's sim time is the newest ``/clock`` stamp it has received; it reads ``/clock``
  reliable keep-last 1 (:data:`exo_graph.qos.CLOCK_LATEST_QOS`: only the newest time matters,
  so a slow node never works through a backlog), raw (:func:`exo_graph.codecs.decode_clock`;
  a sample that does not decode is ignored with a throttled warning), and needs no
  ``use_sim_time`` (default false: no time-source subscription beside its own).
  ``mode:=realtime`` also asks for ``rt_priority`` (SCHED_FIFO 75, below the controllers) and
  ``cpus`` ([1], beside the controllers) for its executor thread: the reference generator is
  part of the 1 kHz loop, and a starved one lets the reference run out, but its chunks are due
  40-60 ms after it computes them, while the controllers' commands are due within the step;
  above the controllers (85, before), each chunk's computation (1.8 ms on the AMD EPYC
  machine) preempted them and made a run of commands one or two steps old every 20 ms.
"""

from __future__ import annotations

from typing import Optional

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory

from exo_description.model import ACTUATED_JOINTS
from exo_gait.chunks import chunk_from_reference
from exo_gait.gait import BaseGait, GaitReference, load_gait_config, ModeSwitch
from exo_gait.messages import gait_mode_msg
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph import realtime
from exo_graph.codecs import decode_clock, JointTrajectoryCodec
from exo_graph.contract import STEP_NS
from exo_graph.runtime import (declare_realtime, declare_scenario, log_outcome, ProcessExit,
                               run_nodes)
from exo_graph.throttle import shorten, Throttle
from exo_msgs.msg import GaitMode

#: Minimum wall time between two log lines of one cause (s).
LOG_PERIOD_S = 1.0


class GaitNode(Node):
    """Thin adapter publishing :class:`exo_gait.gait.GaitReference` in chunks."""

    def __init__(self, *, parameter_overrides=None, context=None):
        super().__init__(contract.GAIT_NODE, parameter_overrides=parameter_overrides or [],
                         context=context)
        self.log_throttle = Throttle(LOG_PERIOD_S)
        d = ParameterDescriptor
        self.declare_parameter('switch_at', -1.0, d(
            description='scripted switch time Ts in sim seconds (negative: wait for intention)'))
        self.declare_parameter('chunk_steps', 20, d(description='samples per reference chunk'))
        self.declare_parameter('lookahead_chunks', 3, d(
            description='chunks published ahead of sim time (look-ahead = chunk_steps * '
                        'lookahead_chunks steps; must stay below 100 ms)'))
        self.scenario = declare_scenario(self, 'the gait, unless gait_file is set')
        self.declare_parameter('gait_file', '', d(
            description="gait YAML (default: the scenario's)"))
        self.declare_parameter('blend', '', d(description='transient blend: printed|smooth'))
        self.declare_parameter('mode', 'lockstep', d(
            description="the simulator's stepping mode: lockstep | realtime (in realtime the "
                        'process asks for rt_priority and cpus)'))
        self.rt = declare_realtime(self, priority=75, cpus=[1], what='the executor thread')
        self.stepping_mode = self.get_parameter('mode').value
        graph_qos.joint_states_qos(self.stepping_mode)  # a bad mode: one line, exit 2
        self.chunk_steps = int(self.get_parameter('chunk_steps').value)
        self.lookahead = int(self.get_parameter('lookahead_chunks').value)
        if self.chunk_steps < 1 or self.lookahead < 1:
            raise ValueError('parameters chunk_steps and lookahead_chunks: must be >= 1')
        if self.chunk_steps * self.lookahead * STEP_NS >= 100_000_000:
            raise ValueError('parameters chunk_steps * lookahead_chunks: the look-ahead must '
                             'stay below 100 ms so an intention takes effect within 100 ms')
        params, self.switch_defaults = load_gait_config(self.get_parameter('gait_file').value
                                                        or self.scenario.gait_path)
        blend = self.get_parameter('blend').value
        if blend:
            self.switch_defaults = {**self.switch_defaults, 'blend': blend}
            ModeSwitch(switch_time=0.0, **self.switch_defaults)
        self.reference = GaitReference(BaseGait(params))
        self.next_chunk_ns = 0
        #: sim time: the newest /clock stamp received
        self.now_ns = 0
        self.mode: Optional[str] = None
        self.ref_pub = self.create_publisher(JointTrajectory, contract.REFERENCE_TOPIC,
                                             graph_qos.REFERENCE_QOS)
        # the chunks as raw CDR (the bytes of exo_gait.messages.chunk_to_msg; tested)
        self._chunk_codec = JointTrajectoryCodec(ACTUATED_JOINTS, self.chunk_steps, STEP_NS)
        #: the scheduled slow-to-fast switch (None before one is)
        self.switch: Optional[ModeSwitch] = None
        self.mode_pub = self.create_publisher(GaitMode, contract.MODE_TOPIC, graph_qos.MODE_QOS)
        switch_at = float(self.get_parameter('switch_at').value)
        if switch_at >= 0.0:
            self._schedule(int(round(switch_at * 1e9)), 'parameter switch_at')
        self.create_subscription(String, contract.INTENTION_TOPIC, self._on_intention,
                                 graph_qos.INTENTION_QOS)
        self.create_subscription(Clock, contract.CLOCK_TOPIC, self._on_clock,
                                 graph_qos.CLOCK_LATEST_QOS, raw=True)
        self._publish_mode(0)
        self._fill(0)

    def _schedule(self, ts_ns: int, why: str) -> None:
        switch = ModeSwitch(switch_time=ts_ns / 1e9, **self.switch_defaults)
        self.reference = self.reference.with_switch(switch)
        self.switch = switch
        self.get_logger().info(f'switch to fast mode scheduled at t = {ts_ns / 1e9:.3f} s '
                               f'({why}); transient until {switch.end_time:.3f} s')

    def _log(self, level: str, cause: str, line: str) -> None:
        """Log a per-message ``line`` at ``level``, throttled per ``cause``."""
        text = self.log_throttle.text(cause, line)
        if text is not None:
            getattr(self.get_logger(), level)(text)

    def log_suppressed(self) -> None:
        """Log how many lines of each cause are still suppressed (at shutdown)."""
        for cause, count in self.log_throttle.pending().items():
            self.get_logger().info(f'{cause}: {count} more line(s) suppressed since the last one')

    def _on_intention(self, msg: String) -> None:
        value = msg.data
        if value not in contract.INTENTIONS:
            self._log('warning', 'refusing intention',
                      f'refusing intention {shorten(value)}: accepted values are '
                      f'{", ".join(contract.INTENTIONS)} (exactly, case-sensitive); nothing '
                      'changes')
            return
        now = self.now_ns
        if value == 'slow':
            if self.reference.switch is None:
                self._log('info', 'intention slow', 'intention slow: already in slow mode')
            else:
                self._log('warning', 'intention slow',
                          'intention slow: returning from the fast mode is not part of eqs. '
                          '(25)-(26); nothing changes')
            return
        if self.reference.switch is not None:
            self._log('info', 'intention fast', f'intention fast: the switch is already '
                      f'scheduled at t = {self.reference.switch.switch_time:.3f} s')
            return
        ts = max(self.next_chunk_ns, now)
        self._schedule(ts, f'intention received at t = {now / 1e9:.3f} s')

    def _on_clock(self, data: bytes) -> None:
        try:
            now = decode_clock(data)  # raw: 1000 a second, no Python message for each
        except ValueError as exc:
            self._log('warning', 'bad clock', f'ignoring a bad /clock message: '
                                              f'{shorten(str(exc))}')
            return
        if now < self.now_ns:
            return  # an older time (another publisher, or a restarted simulator): ignored
        self.now_ns = now
        self._fill(now)
        self._publish_mode(now)

    def _fill(self, now_ns: int) -> None:
        horizon = now_ns + self.lookahead * self.chunk_steps * STEP_NS
        while self.next_chunk_ns <= horizon:
            chunk = chunk_from_reference(self.reference, self.next_chunk_ns, STEP_NS,
                                         self.chunk_steps, ACTUATED_JOINTS)
            self.ref_pub.publish(self._chunk_codec.encode(chunk.start_ns, chunk.positions,
                                                          chunk.velocities, chunk.accelerations))
            self.next_chunk_ns = chunk.end_ns

    def _publish_mode(self, now_ns: int) -> None:
        mode = self.reference.mode(now_ns / 1e9)
        if mode != self.mode:
            self.mode = mode
            self.mode_pub.publish(gait_mode_msg(now_ns, mode, self.switch))
            self.get_logger().info(f'gait mode: {mode} at t = {now_ns / 1e9:.3f} s')


def build_nodes(args, exit_: ProcessExit):
    """Build the gait node of this process (in realtime, with its realtime settings)."""
    node = GaitNode()
    if node.stepping_mode == 'realtime':
        for setting in realtime.apply(**node.rt):
            log_outcome(node.get_logger(), setting.ok, f'realtime: {setting.text}')
    return [node]


def _on_shutdown(nodes) -> None:
    for node in nodes:
        node.log_suppressed()


def main(args=None) -> int:
    """Entry point of ``gait_node``."""
    return run_nodes(build_nodes, args, on_shutdown=_on_shutdown)


if __name__ == '__main__':
    raise SystemExit(main())
