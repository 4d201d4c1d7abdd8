"""The controller layer: one rclpy node per actuated joint, all in one process and one executor.

``ros2 run exo_control mfanftsmc_node [--ros-args -p controller:=mfc -p joints:="[left_knee_fe]"]``

Each node ``mfanftsmc_<joint>`` reacts to every ``/joint_states`` sample: it looks up the gait
reference for that sample's stamp (from the ``/gait/reference`` chunks), runs its law
(:mod:`exo_control.laws`) and publishes ``/<joint>/effort_command`` (stamped with the state's
stamp) and ``/<joint>/controller_state`` (the 11 step-record fields). The node holds no control
code of its own.

Safety: until it has a state and a reference it publishes nothing (and logs once what it is
waiting for). A stale state (older than ``max_state_age`` on the node's clock), a NaN/inf
input, or a reference that has run out make it command zero torque and log why (throttled);
when the inputs are good again it resets its law and recovers.

Start-up check (``tde2`` only): the second-order TDE needs ``M_bar < 2*J``
(:func:`exo_control.laws.tde_stability_ok`); each node compares its ``m_bar`` with its joint's
effective inertia J of the plant model (:meth:`exo_sim.plant.ExoPlant.effective_inertia` with
the node's ``body_mass``/``body_height`` at the neutral pose q = 0) and logs a warning naming
the joint, M_bar and J when the condition is violated, an info line otherwise.
"""

from __future__ import annotations

import math
from typing import Dict, Mapping, Optional, Tuple

from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import ParameterDescriptor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from exo_control.gains import gains_for, load_gains
from exo_control.laws import StepRecord, controller_names, make_controller, tde_stability_ok
from exo_control.messages import controller_state_msg, effort_command_msg
from exo_description.scenario import DEFAULT_SCENARIO, load_scenario
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.stamps import stamp_ns_of
from exo_description.model import ACTUATED_JOINTS
from exo_graph.runtime import ProcessExit, run_nodes, sim_time_overrides
from exo_gait.chunks import ReferenceBuffer
from exo_gait.messages import msg_to_chunk

NODE_PREFIX = 'mfanftsmc_'
#: Gain keys that can be overridden per node with ``-p <key>:=value`` (double parameters).
OVERRIDABLE = ('alpha', 'Kp', 'Ki', 'p', 'l', 'phi', 'sigma1', 'sigma2', 'lambda', 'E',
               'gamma', 'E_hat0', 'E_hat_max', 'leakage', 'dead_zone', 'tau_max', 'm_bar')
_LOG_THROTTLE_S = 1.0


class JointControllerNode(Node):
    """One joint's controller: a thin adapter around :mod:`exo_control.laws`.

    Parameters
    ----------
    joint : str
        The actuated joint (``left_knee_fe`` ...).
    controller : str
        Registered law name.
    table : dict
        Gains table from :func:`exo_control.gains.load_gains`.
    parameter_overrides : list of Parameter
        Defaults that differ from rclpy's (sim time).
    """

    def __init__(self, *, joint: str, controller: str, table: dict,
                 parameter_overrides: Optional[list] = None):
        super().__init__(NODE_PREFIX + joint, parameter_overrides=parameter_overrides or [])
        self.joint = joint
        self.declare_parameter('max_state_age', 0.05, ParameterDescriptor(
            description='a state older than this (s, node clock) commands zero torque'))
        self.declare_parameter('reference_grace', 0.05, ParameterDescriptor(
            description='a state this far (s) beyond the received reference waits for the next '
                        'chunk; further beyond, the reference has run out: zero torque'))
        overrides = {}
        for key in OVERRIDABLE:
            name = 'gain_' + key.lower()
            self.declare_parameter(name, Parameter.Type.DOUBLE, ParameterDescriptor(
                description=f'override of the gains YAML "{key}" for this joint',
                dynamic_typing=False))
            try:
                overrides[key] = float(self.get_parameter(name).value)
            except ParameterUninitializedException:
                pass  # not overridden: the YAML value stands
        self.body_mass = _positive_param(self, 'body_mass', 75.0,
                                         "wearer's mass (kg) of the model of the TDE check")
        self.body_height = _positive_param(self, 'body_height', 1.75,
                                           "wearer's height (m) of the model of the TDE check")
        self.max_state_age_ns = int(self.get_parameter('max_state_age').value * 1e9)
        self.reference_grace_ns = int(self.get_parameter('reference_grace').value * 1e9)
        self._pending: Optional[JointState] = None
        self.law = make_controller(controller, gains_for(controller, joint, table,
                                                         overrides or None))
        self.controller_name = controller
        self.reference = ReferenceBuffer()
        self._column: Optional[int] = None
        self._state_index = {}
        self._waiting_logged = False
        self._fault: Optional[str] = None
        self._have_state = False
        self._last_log = {}
        self.commands_sent = 0
        self.cmd_pub = self.create_publisher(JointState, contract.effort_command_topic(joint),
                                             graph_qos.EFFORT_COMMAND_QOS)
        self.state_pub = self.create_publisher(Float64MultiArray,
                                               contract.controller_state_topic(joint),
                                               graph_qos.CONTROLLER_STATE_QOS)
        self.create_subscription(JointTrajectory, contract.REFERENCE_TOPIC, self._on_reference,
                                 graph_qos.REFERENCE_QOS)
        self.create_subscription(JointState, contract.JOINT_STATES_TOPIC, self._on_state,
                                 graph_qos.JOINT_STATES_QOS)
        self.get_logger().info(f'{controller} controller for {joint} ready '
                               f'(gains: {self.law.gains})')

    # ------------------------------------------------------------------ inputs
    def _on_reference(self, msg: JointTrajectory) -> None:
        try:
            chunk = msg_to_chunk(msg)
        except ValueError as exc:
            self._warn('bad_ref', f'ignoring a bad /gait/reference message: {exc}')
            return
        if self._column is None or chunk.joint_names[self._column:self._column + 1] != \
                (self.joint,):
            if self.joint not in chunk.joint_names:
                self._warn('no_joint', f'/gait/reference has no joint {self.joint}')
                return
            self._column = chunk.joint_names.index(self.joint)
        self.reference.add(chunk)
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self._on_state(pending)

    def _on_state(self, msg: JointState) -> None:
        self._pending = None
        stamp = stamp_ns_of(msg.header.stamp)
        names = tuple(msg.name)
        index = self._state_index.get(names)
        if index is None:
            if self.joint not in names:
                self._warn('no_state', f'/joint_states has no joint {self.joint}')
                return
            index = names.index(self.joint)
            self._state_index = {names: index}
        self._have_state = True
        if self.reference.empty:
            if not self._waiting_logged:
                self.get_logger().info('waiting for /gait/reference (have /joint_states)')
                self._waiting_logged = True
            self._pending = msg  # answered as soon as the first chunk arrives
            return
        try:
            q = msg.position[index]
            qdot = msg.velocity[index]
        except IndexError:
            self._zero(stamp, '/joint_states lacks position or velocity for this joint')
            return
        ref = self.reference.lookup(stamp, self._column)
        if ref is None:
            covered = self.reference.covered_until_ns
            if covered is not None and covered <= stamp < covered + self.reference_grace_ns:
                self._pending = msg  # the next chunk is on its way: answer when it arrives
                return
            self._zero(stamp, f'the reference has run out (no point at t={stamp / 1e9:.3f} s)')
            return
        if not all(math.isfinite(v) for v in (q, qdot, *ref)):
            self._zero(stamp, 'NaN/inf in the inputs')
            return
        now = self.get_clock().now().nanoseconds
        if now - stamp > self.max_state_age_ns:
            self._zero(stamp, f'stale state ({(now - stamp) / 1e6:.1f} ms old)')
            return
        if self._fault is not None:
            self.get_logger().info(f'inputs good again after: {self._fault}; resetting the law')
            self._fault = None
            self.law.reset()
        rec = self.law.step(ref[0], ref[1], ref[2], q, qdot)
        self._publish(stamp, rec)
        if self.commands_sent % 1000 == 0:
            self.reference.drop_before(stamp)

    # ------------------------------------------------------------------ outputs
    def _publish(self, stamp: int, rec: StepRecord) -> None:
        self.cmd_pub.publish(effort_command_msg(stamp, self.joint, rec.tau))
        self.state_pub.publish(controller_state_msg(rec))
        self.commands_sent += 1

    def _zero(self, stamp: int, why: str) -> None:
        if self._fault != why:
            self.get_logger().warning(f'commanding zero torque: {why}')
        self._fault = why
        self.cmd_pub.publish(effort_command_msg(stamp, self.joint, 0.0))
        self.commands_sent += 1

    def _warn(self, key: str, text: str) -> None:
        now = self.get_clock().now().nanoseconds
        last = self._last_log.get(key)
        if last is None or now - last > _LOG_THROTTLE_S * 1e9 or now < last:
            self._last_log[key] = now
            self.get_logger().warning(text)


def _positive_param(node: Node, name: str, default: float, description: str) -> float:
    """Declare a double parameter (an integer is accepted too) that must be finite and > 0."""
    node.declare_parameter(name, default, ParameterDescriptor(description=description,
                                                              dynamic_typing=True))
    value = node.get_parameter(name).value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(float(value)) or value <= 0:
        raise ValueError(f'parameter {name}: expected a number > 0, got {value!r}')
    return float(value)


def tde_stability_check(m_bars: Mapping[str, float], *, body_mass: float = 75.0,
                        body_height: float = 1.75, positions: Optional[Mapping[str, float]] = None
                        ) -> Dict[str, Tuple[float, float, bool]]:
    """The TDE stability condition ``M_bar < 2*J`` per joint on the plant model.

    Parameters
    ----------
    m_bars : mapping
        Actuated joint -> the controller's inertia estimate M_bar (kg m^2).
    body_mass, body_height : float
        Wearer of the model (kg, m).
    positions : mapping, optional
        Joint angles (rad) of the pose at which J is taken; default the neutral pose q = 0.

    Returns
    -------
    dict
        Joint -> ``(m_bar, J, ok)``: J the effective inertia (kg m^2,
        :meth:`exo_sim.plant.ExoPlant.effective_inertia`: links plus reflected rotor inertia)
        and ok = :func:`exo_control.laws.tde_stability_ok`.
    """
    from exo_sim.plant import ExoPlant
    out = {}
    with ExoPlant(body_mass=body_mass, body_height=body_height,
                  initial_positions=positions) as plant:
        for joint, m_bar in m_bars.items():
            inertia = plant.effective_inertia(joint)
            out[joint] = (float(m_bar), inertia, tde_stability_ok(m_bar, inertia))
    return out


def log_tde_stability(nodes) -> None:
    """Run :func:`tde_stability_check` for ``tde2`` nodes and log the result on each node."""
    groups: Dict[Tuple[float, float], list] = {}
    for node in nodes:
        if node.controller_name == 'tde2':
            groups.setdefault((node.body_mass, node.body_height), []).append(node)
    for (mass, height), members in groups.items():
        result = tde_stability_check({n.joint: n.law.gains.m_bar for n in members},
                                     body_mass=mass, body_height=height)
        for node in members:
            m_bar, inertia, ok = result[node.joint]
            where = f'effective inertia at the neutral pose, wearer {mass:g} kg / {height:g} m'
            if ok:
                node.get_logger().info(
                    f'TDE stability condition M_bar < 2 J holds for {node.joint}: M_bar = '
                    f'{m_bar:.4g} kg m^2, J = {inertia:.4g} kg m^2 ({where})')
            else:
                node.get_logger().warning(
                    f'TDE stability condition M_bar < 2 J violated for {node.joint}: M_bar = '
                    f'{m_bar:.4g} kg m^2 >= 2 J = {2 * inertia:.4g} kg m^2 (J = {inertia:.4g} '
                    f'kg m^2, {where}): the TDE loop is expected to diverge')


def _bootstrap_parameters(args, overrides):
    """Read ``joints`` and ``controller`` with a short-lived node (they decide which nodes
    exist)."""
    boot = Node('mfanftsmc_node', parameter_overrides=overrides)
    try:
        boot.declare_parameter('joints', list(ACTUATED_JOINTS), ParameterDescriptor(
            description='actuated joints to control (one node each)'))
        boot.declare_parameter('controller', 'mfanftsmc', ParameterDescriptor(
            description=f'control law: one of {", ".join(controller_names())}'))
        boot.declare_parameter('scenario', DEFAULT_SCENARIO, ParameterDescriptor(
            description="scenario (rehab | paper): the law's gains, unless gains_file is set"))
        boot.declare_parameter('gains_file', '', ParameterDescriptor(
            description="gains YAML (default: the scenario's gains of the law)"))
        joints = list(boot.get_parameter('joints').value)
        controller = boot.get_parameter('controller').value
        scenario = boot.get_parameter('scenario').value
        gains_file = boot.get_parameter('gains_file').value or None
    finally:
        boot.destroy_node()
    unknown = [j for j in joints if j not in ACTUATED_JOINTS]
    if unknown or not joints:
        raise ValueError(f'parameter joints: unknown or empty {unknown or joints}; known: '
                         f'{", ".join(ACTUATED_JOINTS)}')
    if len(set(joints)) != len(joints):
        raise ValueError(f'parameter joints: duplicates in {joints}')
    if controller not in controller_names():
        raise ValueError(f'parameter controller: unknown {controller!r}; choose from '
                         f'{", ".join(controller_names())}')
    if gains_file is None:
        try:
            gains_file = str(load_scenario(scenario).gains_path(controller))
        except ValueError as exc:
            raise ValueError(f'parameter scenario: {exc}') from None
    return joints, controller, gains_file


def build_nodes(args, exit_: ProcessExit):
    """The per-joint nodes of this process."""
    overrides = sim_time_overrides(args)
    joints, controller, gains_file = _bootstrap_parameters(args, overrides)
    table = load_gains(gains_file)
    nodes = [JointControllerNode(joint=j, controller=controller, table=table,
                                 parameter_overrides=overrides) for j in joints]
    log_tde_stability(nodes)
    return nodes


def main(args=None) -> int:
    """Entry point of ``mfanftsmc_node``."""
    return run_nodes(build_nodes, args)


if __name__ == '__main__':
    raise SystemExit(main())
