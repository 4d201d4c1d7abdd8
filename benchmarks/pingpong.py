#!/usr/bin/env python3
"""A bare rclpy ping-pong of the lockstep graph's message pattern: no physics, no control law.

Two roles, run as separate processes in the same ROS domain:

``pingpong.py sim --steps N``
    One node, ``pingpong_sim``. Per step k it publishes ``/clock`` (rosgraph_msgs/Clock) and
    ``/joint_states`` (sensor_msgs/JointState, the 12 joints, stamp k ms) and waits for the
    step-k replies of every expected joint: ``/<joint>/effort_command`` (JointState, 1 joint)
    and, with ``--state-replies wait`` (default), ``/<joint>/controller_state``
    (exo_msgs/ControllerState: the stamp, the joint, 11 doubles). Then it publishes step k+1. Like the graph's
    simulator it starts after discovery (every controller node subscribed to /joint_states and
    publishing its replies) and logs ``discovery complete: simulation starts`` and ``run
    complete: N steps``; it exits 0 after N steps, 1 if a step waits longer than
    ``--stall-limit`` wall seconds (the missing replies are logged).
``pingpong.py controllers [--joints j1,j2,...]``
    One node per joint, ``pingpong_<joint>``, all on one executor: each answers every
    ``/joint_states`` sample at once with the two messages above, stamped with the sample's
    stamp (zero effort, zero record). With ``--sim-time`` (default, like the graph's
    controllers) every node also runs on /clock (rclpy's time source subscribes to it).

``bench_graph.py``'s ``bare`` case (the bare message pattern the graph is compared against) is
``pingpong.py sim --state-replies ignore`` with ``pingpong.py controllers --no-sim-time``: one
/joint_states sample per step to 10 nodes (10 subscriptions) in one process, 10 effort commands
back, no /clock subscribers. Its ``pingpong`` / ``pingpong_separate`` cases use the defaults
(the pattern of the graph before its controllers left /clock).

Same topics, types, QoS profiles (:mod:`exo_graph.contract`, :mod:`exo_graph.qos`), message builders
(:mod:`exo_sim.messages`, :mod:`exo_control.messages`), executor and spin loop
(:func:`exo_graph.runtime.run_nodes`, i.e. ``make_executor()`` + ``spin_once``) as the
graph's nodes. Ctrl-C (SIGINT) ends either role with exit 0.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import List, Optional, Sequence

STEP_NS = 1_000_000
ZERO_RECORD = (0.0,) * 11


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='pingpong.py', description='rclpy ping-pong of the lockstep graph message pattern')
    sub = parser.add_subparsers(dest='role', required=True)
    sim = sub.add_parser('sim', help='the stepping side (publishes states, waits for replies)')
    sim.add_argument('--steps', type=int, default=3000, help='steps to run (default 3000)')
    sim.add_argument('--state-replies', choices=('wait', 'ignore'), default='wait',
                     help='wait: also subscribe to and wait for the 10 controller_state '
                          'replies (default); ignore: do not subscribe to them (the unrecorded '
                          "graph's pattern)")
    sim.add_argument('--stall-limit', type=float, default=10.0,
                     help='exit 1 when a step waits longer than this, wall s (default 10)')
    sim.add_argument('--joints', default=None,
                     help='comma-separated joints expected (default: the 10 actuated joints)')
    sim.add_argument('--resend-after', type=float, default=0.0,
                     help='diagnostic: republish the waited-for state after this many wall s '
                          'without all replies (default 0: never, as the graph simulator)')
    ctl = sub.add_parser('controllers', help='the answering side (one node per joint)')
    ctl.add_argument('--joints', default=None,
                     help='comma-separated joints, one node each (default: the 10 actuated)')
    ctl.add_argument('--sim-time', dest='sim_time', action='store_true', default=True,
                     help='nodes use /clock (default, as the graph controllers)')
    ctl.add_argument('--no-sim-time', dest='sim_time', action='store_false',
                     help='nodes on the wall clock (no /clock subscriptions)')
    for role in (sim, ctl):
        role.add_argument('--executor', choices=('default', 'single'), default='default',
                          help='default: exo_graph.runtime.make_executor() (the '
                               "graph's EventsExecutor); single: rclpy's "
                               'SingleThreadedExecutor (diagnostic)')
    return parser


def _joints(text: Optional[str]) -> List[str]:
    from exo_description.model import ACTUATED_JOINTS
    if text is None:
        return list(ACTUATED_JOINTS)
    joints = [j.strip() for j in text.split(',') if j.strip()]
    bad = [j for j in joints if j not in ACTUATED_JOINTS]
    if bad or not joints or len(set(joints)) != len(joints):
        raise ValueError(f'--joints: unknown, duplicate or empty {bad or joints}; known: '
                         f'{", ".join(ACTUATED_JOINTS)}')
    return joints


def _make_sim_node(joints: Sequence[str], steps: int, wait_states: bool, stall_limit: float,
                   resend_after: float, exit_):
    from rclpy.clock import Clock as RosClock, ClockType
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from exo_graph import contract
    from exo_graph import qos as graph_qos
    from exo_graph.stamps import stamp_ns_of
    from exo_description.model import ALL_JOINTS
    from exo_msgs.msg import ControllerState
    from exo_sim.messages import clock_msg, joint_state_msg

    class PingPongSim(Node):
        """Publishes a state per step and waits for every reply of that step."""

        def __init__(self):
            super().__init__('pingpong_sim', parameter_overrides=[
                Parameter('use_sim_time', Parameter.Type.BOOL, False)])
            self.joints = tuple(joints)
            self.k = 0
            self.started = False
            self.finished = False
            self.commands: set = set()
            self.states: set = set()
            self.stray = 0
            self.resent = 0
            self.resent_at = None
            self.wait_started = None
            self.max_wait = 0.0
            self.max_wait_step = -1
            self.first_wait = None
            self.q = tuple(0.0 for _ in ALL_JOINTS)
            self.clock_pub = self.create_publisher(Clock, contract.CLOCK_TOPIC, graph_qos.CLOCK_QOS)
            self.state_pub = self.create_publisher(JointState, contract.JOINT_STATES_TOPIC,
                                                   graph_qos.JOINT_STATES_QOS)
            self.cmd_subs = []
            self.st_subs = []
            for j in self.joints:
                self.cmd_subs.append(self.create_subscription(
                    JointState, contract.effort_command_topic(j), self._on_command,
                    graph_qos.EFFORT_COMMAND_QOS))
                if wait_states:
                    self.st_subs.append(self.create_subscription(
                        ControllerState, contract.controller_state_topic(j),
                        lambda msg, j=j: self._on_state(j, msg), graph_qos.CONTROLLER_STATE_QOS))
            steady = RosClock(clock_type=ClockType.STEADY_TIME)
            self.create_timer(0.02, self._watchdog, clock=steady)
            self.get_logger().info(f'ping-pong sim: {steps} steps, {len(self.joints)} joints, '
                                   f'controller_state replies: '
                                   f'{"waited for" if wait_states else "not subscribed"}')

        def _discovered(self) -> bool:
            subs = {i.node_name for i in
                    self.get_subscriptions_info_by_topic(contract.JOINT_STATES_TOPIC)}
            if not all('pingpong_' + j in subs for j in self.joints):
                return False
            if self.state_pub.get_subscription_count() < len(self.joints):
                return False
            return all(s.get_publisher_count() >= 1 for s in self.cmd_subs + self.st_subs)

        def _publish(self) -> None:
            stamp = self.k * STEP_NS
            self.clock_pub.publish(clock_msg(stamp))
            self.state_pub.publish(joint_state_msg(stamp, ALL_JOINTS, self.q, self.q, self.q))
            self.wait_started = time.monotonic()
            self.resent_at = self.wait_started

        def _on_command(self, msg) -> None:
            if not self.started or self.finished:
                return
            if stamp_ns_of(msg.header.stamp) != self.k * STEP_NS:
                self.stray += 1
                return
            self.commands.add(msg.name[0])
            self._try_advance()

        def _on_state(self, joint: str, msg) -> None:
            if not self.started or self.finished:
                return
            # counted for the step being waited for (its stamp is that step's)
            self.states.add(joint)
            self._try_advance()

        def _try_advance(self) -> None:
            if len(self.commands) < len(self.joints):
                return
            if wait_states and len(self.states) < len(self.joints):
                return
            waited = time.monotonic() - self.wait_started
            if self.k == 0:
                self.first_wait = waited
            if waited > self.max_wait:
                self.max_wait, self.max_wait_step = waited, self.k
            self.commands.clear()
            self.states.clear()
            self.k += 1
            if self.k >= steps:
                self.finished = True
                self.get_logger().info(f'run complete: {self.k} steps')
                self.get_logger().info(f'ping-pong counters: stray_replies={self.stray}, '
                                       f'resent_states={self.resent}, '
                                       f'first_step_wait_ms={self.first_wait * 1e3:.2f}, '
                                       f'max_step_wait_ms={self.max_wait * 1e3:.2f}, '
                                       f'max_wait_step={self.max_wait_step}')
                exit_.request(0)
                return
            self._publish()

        def _watchdog(self) -> None:
            if not self.started:
                if self._discovered():
                    self.started = True
                    self.get_logger().info('discovery complete: simulation starts')
                    self._publish()
                return
            if self.finished:
                return
            now = time.monotonic()
            waited = now - self.wait_started
            if resend_after > 0 and now - self.resent_at > resend_after and \
                    waited <= stall_limit:
                missing = [j for j in self.joints if j not in self.commands]
                self.get_logger().warning(f'step {self.k}: no reply from '
                                          f'{", ".join(missing) or "(states only)"} after '
                                          f'{now - self.resent_at:.2f} s: republishing the state')
                self.resent += 1
                stamp = self.k * STEP_NS
                self.clock_pub.publish(clock_msg(stamp))
                self.state_pub.publish(joint_state_msg(stamp, ALL_JOINTS, self.q, self.q,
                                                       self.q))
                self.resent_at = now
                return
            if waited > stall_limit:
                missing_c = [j for j in self.joints if j not in self.commands]
                missing_s = [j for j in self.joints if j not in self.states] if wait_states \
                    else []
                self.get_logger().error(
                    f'stalled at step {self.k} for {waited:.1f} s; missing effort_command: '
                    f'{", ".join(missing_c) or "none"}; missing controller_state: '
                    f'{", ".join(missing_s) or "none"}')
                self.finished = True
                exit_.request(1)

    return PingPongSim()


def _make_controller_nodes(joints: Sequence[str], sim_time: bool) -> list:
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from exo_control.messages import controller_state_msg, effort_command_msg
    from exo_msgs.msg import ControllerState
    from exo_graph import contract
    from exo_graph import qos as graph_qos
    from exo_graph.stamps import stamp_ns_of

    class PingPongController(Node):
        """Answers each /joint_states sample with an effort command and a controller state."""

        def __init__(self, joint: str):
            super().__init__('pingpong_' + joint, parameter_overrides=[
                Parameter('use_sim_time', Parameter.Type.BOOL, sim_time)])
            self.joint = joint
            self.cmd_pub = self.create_publisher(JointState, contract.effort_command_topic(joint),
                                                 graph_qos.EFFORT_COMMAND_QOS)
            self.state_pub = self.create_publisher(ControllerState,
                                                   contract.controller_state_topic(joint),
                                                   graph_qos.CONTROLLER_STATE_QOS)
            self.create_subscription(JointState, contract.JOINT_STATES_TOPIC, self._on_state,
                                     graph_qos.JOINT_STATES_QOS)

        def _on_state(self, msg) -> None:
            stamp = stamp_ns_of(msg.header.stamp)
            self.cmd_pub.publish(effort_command_msg(stamp, self.joint, 0.0))
            self.state_pub.publish(controller_state_msg(stamp, self.joint, ZERO_RECORD))

    return [PingPongController(j) for j in joints]


def main(args: Optional[Sequence[str]] = None) -> int:
    """Entry point: ``pingpong.py {sim,controllers} ...``."""
    argv = list(sys.argv[1:] if args is None else args)
    ros_args: List[str] = []
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        argv, ros_args = argv[:i], argv[i:]
    ns = _parser().parse_args(argv)
    try:
        joints = _joints(ns.joints)
    except ValueError as exc:
        print(f'pingpong.py: error: {exc}', file=sys.stderr)
        return 2
    if ns.role == 'sim' and ns.steps < 1:
        print(f'pingpong.py: error: --steps: must be >= 1, got {ns.steps}', file=sys.stderr)
        return 2
    if ns.role == 'sim' and not ns.resend_after >= 0:
        print(f'pingpong.py: error: --resend-after: must be >= 0, got {ns.resend_after}',
              file=sys.stderr)
        return 2
    if ns.role == 'sim' and not ns.stall_limit > 0:
        print(f'pingpong.py: error: --stall-limit: must be > 0, got {ns.stall_limit}',
              file=sys.stderr)
        return 2

    from exo_graph import runtime

    if ns.executor == 'single':
        # run_nodes() looks make_executor up in its module: swap in the classic executor
        from rclpy.executors import SingleThreadedExecutor
        runtime.make_executor = lambda context=None: SingleThreadedExecutor(context=context)

    def build(_args, exit_):
        if ns.role == 'sim':
            return [_make_sim_node(joints, ns.steps, ns.state_replies == 'wait',
                                   ns.stall_limit, ns.resend_after, exit_)]
        return _make_controller_nodes(joints, ns.sim_time)

    return runtime.run_nodes(build, [sys.argv[0]] + ros_args)


if __name__ == '__main__':
    raise SystemExit(main())
