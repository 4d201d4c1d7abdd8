"""
The controller layer: one rclpy node per actuated joint, all in one process and one executor.

``ros2 run exo_control mfanftsmc_node [--ros-args -p controller:=mfc -p joints:="[left_knee_fe]"]``

Each node ``mfanftsmc_<joint>`` reacts to every ``/joint_states`` sample: it looks up the gait
reference for that sample's stamp (from the ``/gait/reference`` chunks), asks its input guard
(:class:`exo_control.guard.InputGuard`) what to do, runs its law (:mod:`exo_control.laws`) and
publishes ``/<joint>/effort_command`` (stamped with the state's stamp) and
``/<joint>/controller_state`` (the 11 step-record fields). The node holds no control code and no
knowledge of any particular law of its own: it is an adapter between ROS and those two classes.

Parameters come from the law's declaration: ``gain_<key>`` (lower-cased) for every key of the
law's gains (:meth:`exo_control.laws.JointController.gain_parameters`, i.e. its ``gains_type``
fields with their YAML names), none hand-listed; a ``gain_<key>`` set for a key the chosen law
does not have is a one-line error (exit 2).

Safety (the guard's decisions): until it has a state and a reference it publishes nothing (and
logs once what it is waiting for). A stale state (older than ``max_state_age`` on the node's
clock), a NaN/inf input, or a reference that has run out make it command zero torque and log why;
when the inputs are good again it resets its law and recovers.

Start-up checks: each law declares its own
(:meth:`~exo_control.laws.JointController.startup_checks`, logged once per node: info when a
check holds, a warning otherwise). A law that needs the joint's
effective inertia J (``needs_joint_inertia``, e.g. ``tde2``'s ``M_bar < 2*J``) gets it from the
model, not from a simulator: :func:`exo_description.inertia.effective_inertia` (the URDF of the
node's ``body_mass``/``body_height`` at the neutral pose q = 0, plus the reflected rotor inertia
of the ``scenario``'s drives), equal to what :meth:`exo_sim.plant.ExoPlant.effective_inertia`
gives for the same plant.
"""

from __future__ import annotations

import math
from typing import Dict, Mapping, Optional, Tuple

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from exo_control.gains import gains_for, load_gains
from exo_control.guard import InputGuard, Step, Zero
from exo_control.laws import controller_names, CONTROLLERS, make_controller, StepRecord
from exo_control.messages import controller_state_msg, effort_command_msg
from exo_description.model import ACTUATED_JOINTS
from exo_description.scenario import DEFAULT_SCENARIO, load_scenario
from exo_gait.chunks import ReferenceBuffer
from exo_gait.messages import msg_to_chunk
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.runtime import declare_scenario, ProcessExit, run_nodes, sim_time_overrides
from exo_graph.stamps import stamp_ns_of

NODE_PREFIX = 'mfanftsmc_'
_LOG_THROTTLE_S = 1.0
#: Where the start-up checks take J (the text of their log lines).
_INERTIA_CONTEXT = 'effective inertia at the neutral pose, wearer {mass:g} kg / {height:g} m'


class JointControllerNode(Node):
    """
    One joint's controller: a thin adapter around :mod:`exo_control.laws`.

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
                 parameter_overrides: Optional[list] = None, scenario: str = DEFAULT_SCENARIO):
        super().__init__(NODE_PREFIX + joint, parameter_overrides=parameter_overrides or [])
        self.joint = joint
        self.declare_parameter('max_state_age', 0.05, ParameterDescriptor(
            description='a state older than this (s, node clock) commands zero torque'))
        self.declare_parameter('reference_grace', 0.05, ParameterDescriptor(
            description='a state this far (s) beyond the received reference waits for the next '
                        'chunk; further beyond, the reference has run out: zero torque'))
        law_class = CONTROLLERS[controller]
        overrides = {}
        for name, key in law_class.gain_parameters().items():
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
        self.scenario = scenario
        self.guard = InputGuard(int(self.get_parameter('max_state_age').value * 1e9),
                                int(self.get_parameter('reference_grace').value * 1e9))
        self._pending: Optional[JointState] = None
        self.law = make_controller(controller, gains_for(controller, joint, table,
                                                         overrides or None))
        self.controller_name = controller
        self.reference = ReferenceBuffer()
        self._column: Optional[int] = None
        self._state_index = {}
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
        position, velocity = msg.position, msg.velocity
        q = position[index] if index < len(position) else None
        qdot = velocity[index] if index < len(velocity) else None
        reference = self.reference
        covered = reference.covered_until_ns
        ref = None if covered is None or q is None or qdot is None else \
            reference.lookup(stamp, self._column)
        decision = self.guard.check(stamp, q, qdot, ref, covered,
                                    self.get_clock().now().nanoseconds)
        if type(decision) is Step:
            if decision.recovered_from is not None:
                self.get_logger().info(f'inputs good again after: {decision.recovered_from}; '
                                       'resetting the law')
                self.law.reset()
            rec = self.law.step(decision.q_d, decision.qdot_d, decision.qddot_d, decision.q,
                                decision.qdot)
            self._publish(stamp, rec)
            if self.commands_sent % 1000 == 0:
                reference.drop_before(stamp)
        elif type(decision) is Zero:
            self._zero(stamp, decision)
        else:  # Wait: answered as soon as the next chunk arrives
            if decision.first:
                self.get_logger().info('waiting for /gait/reference (have /joint_states)')
            self._pending = msg

    # ------------------------------------------------------------------ outputs
    def _publish(self, stamp: int, rec: StepRecord) -> None:
        self.cmd_pub.publish(effort_command_msg(stamp, self.joint, rec.tau))
        self.state_pub.publish(controller_state_msg(rec))
        self.commands_sent += 1

    def _zero(self, stamp: int, decision: Zero) -> None:
        if decision.new:
            self.get_logger().warning(f'commanding zero torque: {decision.reason}')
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


def joint_inertia(joints, *, body_mass: float = 75.0, body_height: float = 1.75,
                  scenario: str = DEFAULT_SCENARIO,
                  positions: Optional[Mapping[str, float]] = None) -> Dict[str, float]:
    """
    Effective inertia J (kg m^2) of ``joints`` from the model, as the start-up checks use it.

    :func:`exo_description.inertia.effective_inertia` with the wearer's URDF and the drives of
    ``scenario`` (its actuator YAML); ``positions`` default to the neutral pose q = 0. No
    PyBullet and no exo_sim: the value equals :meth:`exo_sim.plant.ExoPlant.effective_inertia`
    of the same plant (tested).
    """
    from exo_description.inertia import effective_inertia
    try:
        actuators = load_scenario(scenario).actuators_path
    except ValueError as exc:
        raise ValueError(f'parameter scenario: {exc}') from None
    inertia = effective_inertia(actuators, body_mass=body_mass, body_height=body_height,
                                positions=positions)
    return {j: inertia[j] for j in joints}


def run_startup_checks(nodes) -> None:
    """
    Log each node's law's start-up checks once (info when a check holds, else a warning).

    The law declares them (:meth:`exo_control.laws.JointController.startup_checks`); J is
    computed (once per wearer and scenario) only for laws that declare ``needs_joint_inertia``.
    """
    inertia: Dict[Tuple[float, float, str], Dict[str, float]] = {}
    for node in nodes:
        law = type(node.law)
        j = None
        if law.needs_joint_inertia:
            key = (node.body_mass, node.body_height, node.scenario)
            if key not in inertia:
                inertia[key] = joint_inertia(ACTUATED_JOINTS, body_mass=node.body_mass,
                                             body_height=node.body_height,
                                             scenario=node.scenario)
            j = inertia[key][node.joint]
        context = _INERTIA_CONTEXT.format(mass=node.body_mass, height=node.body_height)
        for check in law.startup_checks(node.law.gains, j, joint=node.joint, context=context):
            if check.ok:
                node.get_logger().info(check.message)
            else:
                node.get_logger().warning(check.message)


def _bootstrap_parameters(args, overrides):
    """
    Read ``joints`` and ``controller`` with a short-lived node.

    They decide which nodes exist.
    """
    boot = Node('mfanftsmc_node', parameter_overrides=overrides)
    try:
        boot.declare_parameter('joints', list(ACTUATED_JOINTS), ParameterDescriptor(
            description='actuated joints to control (one node each)'))
        boot.declare_parameter('controller', 'mfanftsmc', ParameterDescriptor(
            description=f'control law: one of {", ".join(controller_names())}'))
        scenario = declare_scenario(boot, "the law's gains, unless gains_file is set")
        boot.declare_parameter('gains_file', '', ParameterDescriptor(
            description="gains YAML (default: the scenario's gains of the law)"))
        joints = list(boot.get_parameter('joints').value)
        controller = boot.get_parameter('controller').value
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
    _check_gain_parameters(controller, overrides)
    if gains_file is None:
        try:
            gains_file = str(scenario.gains_path(controller))
        except ValueError as exc:
            raise ValueError(f'parameter scenario: {exc}') from None
    return joints, controller, scenario.name, gains_file


def _check_gain_parameters(controller: str, overrides) -> None:
    """
    Reject a ``gain_<key>`` set on the command line for a key the law does not declare.

    An undeclared ROS parameter would otherwise be ignored without a word.
    """
    probe = Node('mfanftsmc_node', parameter_overrides=overrides,
                 automatically_declare_parameters_from_overrides=True)
    try:
        given = sorted(n for n in probe.list_parameters([], 1).names if n.startswith('gain_'))
    finally:
        probe.destroy_node()
    declared = CONTROLLERS[controller].gain_parameters()
    stray = [n for n in given if n not in declared]
    if stray:
        raise ValueError(f'parameter {stray[0]}: law {controller} has no such gain (its gain '
                         f'parameters: {", ".join(declared)})')


def build_nodes(args, exit_: ProcessExit):
    """Build the per-joint nodes of this process."""
    overrides = sim_time_overrides(args)
    joints, controller, scenario, gains_file = _bootstrap_parameters(args, overrides)
    table = load_gains(gains_file)
    nodes = [JointControllerNode(joint=j, controller=controller, table=table,
                                 parameter_overrides=overrides, scenario=scenario)
             for j in joints]
    run_startup_checks(nodes)
    return nodes


def main(args=None) -> int:
    """Entry point of ``mfanftsmc_node``."""
    return run_nodes(build_nodes, args)


if __name__ == '__main__':
    raise SystemExit(main())
