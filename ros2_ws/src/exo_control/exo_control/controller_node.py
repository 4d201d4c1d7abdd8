"""
The controller layer: one rclpy node per actuated joint, all in one process and one executor.

``ros2 run exo_control mfanftsmc_node [--ros-args -p controller:=mfc -p joints:="[left_knee_fe]"]``

Each node ``mfanftsmc_<joint>`` reacts to every ``/joint_states`` sample: it looks up the gait
reference for that sample's stamp (from the ``/gait/reference`` chunks), asks its input guard
(:class:`exo_control.guard.InputGuard`) what to do, runs its law (:mod:`exo_control.laws`) and
publishes ``/<joint>/effort_command`` (stamped with the state's stamp) and then
``/<joint>/controller_state`` (``exo_msgs/msg/ControllerState``: the stamp, the joint and the 11
step-record fields). The node holds no control code and no
knowledge of any particular law of its own: it is an adapter between ROS and those two classes.

The hot path (what intra-process communication would give, with rclpy's Python message
conversion taken out):

* one raw ``/joint_states`` and one raw ``/gait/reference`` subscription per process
  (:class:`InputFanout`, on the process's first joint node), each message decoded once with
  :mod:`exo_graph.codecs` and handed to every joint node of the process; each node keeps its own
  name, parameters and publishers;
* the command and the controller state are encoded by precompiled codecs and published as
  serialized bytes (byte for byte what rclpy would send; tested);
* the controllers are off ``/clock``: a node's time is the newest state's stamp (the state age
  check compares stamps), in both modes, so ``use_sim_time`` defaults to false here.

``mode`` (``lockstep`` | ``realtime``, as the simulator's) chooses the QoS of ``/joint_states``
and the commands (:func:`exo_graph.qos.joint_states_qos`): in realtime, best effort keep-last 1
(the newest sample wins), and the process's executor thread asks for ``rt_priority``
(SCHED_FIFO 80), ``cpus`` (affinity) and ``lock_memory`` (:mod:`exo_graph.realtime`; a warning
where not permitted), with the garbage collector disabled; its Fast DDS shared-memory receive
threads, which take each state off the transport and wake the executor, run at SCHED_FIFO
``rt_receive_priority`` (82) on the same CPUs: at the default scheduler they waited behind
every ordinary thread of the machine (a recorder compressing a chunk); with that and the gait
node above the controllers, 15-17 % of the commands were two or more steps old on the AMD EPYC
machine.

Parameters come from the law's declaration: ``gain_<key>`` (lower-cased) for every key of the
law's gains (:meth:`exo_control.laws.JointController.gain_parameters`, i.e. its ``gains_type``
fields with their YAML names), none hand-listed; a ``gain_<key>`` set for a key the chosen law
does not have is a one-line error (exit 2), whether it is set for every node (``-p gain_kp:=``,
a ``/**`` section of a params file) or for one (``-p mfanftsmc_<joint>:gain_kp:=``, a
``mfanftsmc_<joint>`` section).

Live gains: every ``gain_<key>`` can be set while the node runs (``SetParameters``, e.g.
``ros2 param set /mfanftsmc_left_knee_fe gain_kp 4.0``). The parameter callback builds the new
gains through the start-up path (:func:`exo_control.gains.gains_for` with every ``gain_<key>``
that has a value, the gains type's own checks); a value it refuses is refused, with the reason in
the ``SetParametersResult``, and the law keeps its gains. Accepted gains wait for a step
boundary: the next state the law answers uses them (:meth:`exo_control.laws.JointController.retune`
keeps the law's state), the node logs ``gain_kp = 4.0 from step k (t = ... s)`` and publishes the
change on ``/<joint>/gain_changes`` (``rcl_interfaces/msg/ParameterEvent`` stamped with that
state's stamp: what a recorder keeps and replay applies at the same step). The per-step cost is
one attribute test.

Safety (the guard's decisions): until it has a state and a reference it publishes nothing (and
logs once what it is waiting for). A stale state (``max_state_age`` behind the newest state
received), a NaN/inf input, or a reference that has run out make it command zero torque and log
why (throttled); when the inputs are good again it resets its law and recovers. A sample the
process's :class:`~exo_control.guard.StateGate` refuses (not the expected next stamp, or a
physically impossible value) is answered by no node at all (:class:`InputFanout`).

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

import gc
import math
import re
from typing import Dict, List, Mapping, NamedTuple, Optional, Sequence, Tuple

from rcl_interfaces.msg import ParameterDescriptor, ParameterEvent, SetParametersResult
from rclpy.exceptions import InvalidParameterTypeException, ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from exo_control.gains import gains_for, GainsError, load_gains
from exo_control.guard import Bounds, InputGuard, StateGate, Step, Zero
from exo_control.laws import controller_names, CONTROLLERS, make_controller, StepRecord
from exo_description.model import ACTUATED_JOINTS
from exo_description.scenario import DEFAULT_SCENARIO, load_scenario
from exo_gait.chunks import Chunk, ReferenceBuffer
from exo_gait.messages import raw_to_chunk
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph import realtime
from exo_graph.codecs import ControllerStateCodec, EffortCommandCodec, JointStateDecoder
from exo_graph.runtime import (all_acknowledged, declare_realtime, declare_scenario,
                               log_outcome, ProcessExit, run_nodes)
from exo_graph.stamps import time_msg
from exo_graph.throttle import shorten, Throttle
from exo_msgs.msg import ControllerState

#: At most one line per this many seconds per cause of a per-message warning.
_LOG_THROTTLE_S = 1.0
#: Realtime: a controller asks for subscribers of its state topic every this many records (a
#: new reader misses at most that many milliseconds of records).
STATE_READERS_EVERY = 50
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
    context : rclpy.context.Context, optional
        The node's context (default: rclpy's default context).

    """

    def __init__(self, *, joint: str, controller: str, table: dict,
                 parameter_overrides: Optional[list] = None, scenario: str = DEFAULT_SCENARIO,
                 mode: str = 'lockstep', context=None):
        super().__init__(contract.controller_node_name(joint),
                         parameter_overrides=parameter_overrides or [], context=context)
        self.joint = joint
        self.declare_parameter('max_state_age', 0.05, ParameterDescriptor(
            description='a state older than this (s of sim time, behind the newest state '
                        'received) commands zero torque'))
        self.declare_parameter('reference_grace', 0.05, ParameterDescriptor(
            description='a state this far (s) beyond the received reference waits for the next '
                        'chunk; further beyond, the reference has run out: zero torque'))
        law_class = CONTROLLERS[controller]
        self._gain_parameters = law_class.gain_parameters()
        for name, key in self._gain_parameters.items():
            try:
                self.declare_parameter(name, Parameter.Type.DOUBLE, ParameterDescriptor(
                    description=f'override of the gains YAML "{key}" for this joint (may be '
                                'set while running: the next step uses it)',
                    dynamic_typing=False))
            except InvalidParameterTypeException as exc:  # e.g. gain_kp:=4 (an integer)
                got = re.search(r"to '(.*)' of type '(\w+)'", str(exc.args[0]))
                got = f'{got.group(1)[:200]} ({got.group(2).lower()})' if got else \
                    shorten(str(exc.args[0]))
                raise ValueError(f'parameter {name}: expected a double (e.g. 4.0), got '
                                 f'{got}') from None
        overrides = self._gain_values()  # not overridden: the YAML value stands
        self.body_mass = _positive_param(self, 'body_mass', 75.0,
                                         "wearer's mass (kg) of the model of the TDE check")
        self.body_height = _positive_param(self, 'body_height', 1.75,
                                           "wearer's height (m) of the model of the TDE check")
        self.scenario = scenario
        self.guard = InputGuard(int(self.get_parameter('max_state_age').value * 1e9),
                                int(self.get_parameter('reference_grace').value * 1e9))
        self._pending = None
        self.law = make_controller(controller, gains_for(controller, joint, table,
                                                         overrides or None))
        self.controller_name = controller
        self._table = table
        #: gains a live set validated, applied by the next state the law answers:
        #: ``(gains, {parameter: value})``; None when there are none (the per-step test)
        self._new_gains = None
        #: J of the law's start-up checks (kg m^2; set by :func:`run_startup_checks`)
        self.inertia: Optional[float] = None
        self.reference = ReferenceBuffer()
        self._column: Optional[int] = None
        self._state_index = {}
        self._throttle = Throttle(_LOG_THROTTLE_S)
        self.commands_sent = 0
        self._record: Optional[StepRecord] = None
        #: the newest state stamp the process has received (set by its InputFanout)
        self.now_ns = 0
        self._cmd_codec = EffortCommandCodec(joint)
        #: the wire bytes of the last command (its first 12 bytes: the record's header and stamp)
        self._record_cmd = b''
        self._state_codec = ControllerStateCodec(joint)
        self.cmd_pub = self.create_publisher(JointState, contract.effort_command_topic(joint),
                                             graph_qos.effort_command_writer_qos(mode))
        self.state_pub = self.create_publisher(ControllerState,
                                               contract.controller_state_topic(joint),
                                               graph_qos.controller_state_qos(mode))
        self.gain_pub = self.create_publisher(ParameterEvent, contract.gain_changes_topic(joint),
                                              graph_qos.GAIN_CHANGES_QOS)
        self._states_always = mode == 'lockstep'
        self._readers_asked = 0
        self._has_readers = False
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.get_logger().info(f'{controller} controller for {joint} ready '
                               f'(gains: {self.law.gains})')

    # ------------------------------------------------------------------ live gains
    def _gain_values(self) -> Dict[str, float]:
        """Gain key -> value of every ``gain_<key>`` parameter that has a value."""
        out = {}
        for name, key in self._gain_parameters.items():
            try:
                out[key] = float(self.get_parameter(name).value)
            except ParameterUninitializedException:
                continue
        return out

    def _on_set_parameters(self, params) -> SetParametersResult:
        """
        Validate a live set of ``gain_<key>`` parameters; keep the new gains for the next step.

        The gains are built as at start (:func:`exo_control.gains.gains_for` with every gain
        parameter that has a value, the set ones replacing theirs); a value the law refuses is
        refused with the reason (the gains in use stay). rclpy has already checked the type
        (double) before this callback runs.
        """
        names = self._gain_parameters
        changed = {p.name: p.value for p in params if p.name in names}
        if not changed:
            return SetParametersResult(successful=True)
        values = self._gain_values()
        values.update({names[name]: value for name, value in changed.items()})
        try:
            gains = gains_for(self.controller_name, self.joint, self._table, values)
        except GainsError as exc:
            what = ', '.join(f'{name} = {value!r}' for name, value in changed.items())
            self._warn('gain_refused', f'refusing {what}: {exc} (the gains in use stay)')
            return SetParametersResult(successful=False, reason=str(exc))
        if self._new_gains is not None:  # two sets before one step: one change, both values
            changed = {**self._new_gains[1], **changed}
        self._new_gains = (gains, changed)
        return SetParametersResult(successful=True)

    def _apply_gains(self) -> tuple:
        """Retune the law with the pending gains; return them and the changed values."""
        gains, changed = self._new_gains
        self._new_gains = None
        self.law.retune(gains)
        return gains, changed

    def _report_gains(self, stamp: int, gains, changed) -> None:
        """Publish and log a gain change that took effect at the state ``stamp``."""
        event = ParameterEvent(stamp=time_msg(stamp), node=self.get_fully_qualified_name())
        event.changed_parameters = [Parameter(name, Parameter.Type.DOUBLE, value)
                                    .to_parameter_msg() for name, value in changed.items()]
        self.gain_pub.publish(event)
        what = ', '.join(f'{name} = {value!r}' for name, value in changed.items())
        self.get_logger().info(f'{what} from step {stamp // contract.STEP_NS} '
                               f'(t = {stamp / 1e9:.3f} s)')
        self.log_checks(gains)

    def log_checks(self, gains) -> None:
        """Log the law's start-up checks of ``gains`` (info when one holds, else a warning)."""
        law = type(self.law)
        if law.needs_joint_inertia and self.inertia is None:
            return  # J not known (run_startup_checks gives it)
        context = _INERTIA_CONTEXT.format(mass=self.body_mass, height=self.body_height)
        for check in law.startup_checks(gains, self.inertia, joint=self.joint, context=context):
            if check.ok:
                self.get_logger().info(check.message)
            else:
                self.get_logger().warning(check.message)

    # ------------------------------------------------------------------ inputs
    def on_chunk(self, chunk: Chunk) -> None:
        """
        Take one ``/gait/reference`` chunk (decoded once per process by :class:`InputFanout`).

        A state that was waiting for the reference is answered now.
        """
        if self._column is None or chunk.joint_names[self._column:self._column + 1] != \
                (self.joint,):
            if self.joint not in chunk.joint_names:
                self._warn('no_joint', f'/gait/reference has no joint {self.joint}')
                return
            self._column = chunk.joint_names.index(self.joint)
        self.reference.add(chunk)
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self.on_state(pending)
            self.flush_state()

    def on_state(self, msg) -> None:
        """
        Answer one ``/joint_states`` sample (a :class:`exo_graph.codecs.JointStateView`).

        Called by the process's :class:`InputFanout` for every sample it accepts. The command
        is published at once; the step record waits for :meth:`flush_state`, so that the
        process publishes every joint's command before any controller state (the simulator
        waits for the commands only).
        """
        self._pending = None
        stamp = msg.stamp_ns
        names = msg.name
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
        decision = self.guard.check(stamp, q, qdot, ref, covered, self.now_ns)
        if type(decision) is Step:
            retuned = None
            if self._new_gains is not None:  # a live gain change: from this step on
                retuned = self._apply_gains()
            if decision.recovered_from is not None:
                self.get_logger().info(f'inputs good again after: {decision.recovered_from}; '
                                       'resetting the law')
                self.law.reset()
            rec = self.law.step(decision.q_d, decision.qdot_d, decision.qddot_d, decision.q,
                                decision.qdot)
            self._publish(stamp, rec)
            if retuned is not None:  # reported after the command the simulator waits for
                self._report_gains(stamp, *retuned)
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
        # the command now: the simulator waits for it; the record later (flush_state)
        self.cmd_pub.publish(cmd := self._cmd_codec.encode(stamp, rec.tau))
        self._record = rec
        self._record_cmd = cmd
        self.commands_sent += 1

    def flush_state(self) -> None:
        """
        Publish the step record of the last command, if not yet published.

        In realtime only while someone subscribes (a recorder, ``ros2 topic echo``): nobody
        else reads it, and ten records a step cost the controller process about a third of its
        CPU. In lockstep always: a recorder's subscription may be seen by the simulator (which
        then lets step 0 go) before this publisher has matched it, and the bag needs step 0.
        """
        rec = self._record
        if rec is not None:
            self._record = None
            if self._states_always or self._state_readers():
                self.state_pub.publish(self._state_codec.encode_stamped(self._record_cmd, rec))

    def _state_readers(self) -> bool:
        """Whether someone subscribes to the controller state (asked every 50th record)."""
        self._readers_asked = (self._readers_asked + 1) % STATE_READERS_EVERY
        if self._readers_asked == 1 or STATE_READERS_EVERY == 1:
            self._has_readers = self.state_pub.get_subscription_count() > 0
        return self._has_readers

    def _zero(self, stamp: int, decision: Zero) -> None:
        if decision.new:
            self._warn('zero', f'commanding zero torque: {decision.reason}')
        self.cmd_pub.publish(self._cmd_codec.encode(stamp, 0.0))
        self.commands_sent += 1

    def _warn(self, key: str, text: str) -> None:
        line = self._throttle.text(key, text)
        if line is not None:
            self.get_logger().warning(line)


class InputFanout:
    """
    The process's one ``/joint_states`` and one ``/gait/reference`` subscription, for all nodes.

    Parameters
    ----------
    nodes : sequence of JointControllerNode
        The process's joint nodes; the subscriptions are created on the first one.
    qos : rclpy.qos.QoSProfile
        The ``/joint_states`` subscription's profile (the stepping mode's,
        :func:`exo_graph.qos.joint_states_qos`); ``/gait/reference`` has
        :data:`exo_graph.qos.REFERENCE_QOS`.
    gate : exo_control.guard.StateGate
        Which samples the process accepts at all.

    Notes
    -----
    Both are taken raw and decoded once per process: a state sample with
    :class:`exo_graph.codecs.JointStateDecoder`, a reference chunk with
    :func:`exo_gait.messages.raw_to_chunk` (rclpy's conversion of a 20-point JointTrajectory,
    once per node, took longer than a step). A chunk that does not decode is logged (throttled)
    and ignored; every node takes a good one (:meth:`JointControllerNode.on_chunk`).
    A state sample that does not decode, or that the gate refuses (not the expected next stamp,
    or a physically impossible value), is answered by no node and logged (throttled, per reason);
    a byte-identical repeat of the last accepted sample (the realtime simulator repeats state 0
    until every joint has answered it) is dropped silently. Each node answers an accepted
    sample in the process's node order, which is the order the commands are published in.

    """

    def __init__(self, nodes: Sequence[JointControllerNode], qos, gate: StateGate) -> None:
        if not nodes:
            raise ValueError('nodes: the process has no joint nodes')
        self.nodes: List[JointControllerNode] = list(nodes)
        self.host = self.nodes[0]
        self.gate = gate
        self.decoder = JointStateDecoder()
        self.samples = 0
        self.repeats = 0
        self._last_data = b''
        self._throttle = Throttle(_LOG_THROTTLE_S)
        self.chunks = 0
        self.subscription = self.host.create_subscription(
            JointState, contract.JOINT_STATES_TOPIC, self._on_raw, qos, raw=True)
        self.reference_subscription = self.host.create_subscription(
            JointTrajectory, contract.REFERENCE_TOPIC, self._on_raw_reference,
            graph_qos.REFERENCE_QOS, raw=True)

    def _refuse(self, cause: str, text: str) -> None:
        line = self._throttle.text(cause, f'refusing a /joint_states sample: {text}')
        if line is not None:
            self.host.get_logger().warning(line)

    def _on_raw_reference(self, data: bytes) -> None:
        try:
            chunk = raw_to_chunk(data)
        except ValueError as exc:
            line = self._throttle.text('bad_reference', 'ignoring a bad /gait/reference '
                                                        f'message: {shorten(str(exc))}')
            if line is not None:
                self.host.get_logger().warning(line)
            return
        self.chunks += 1
        for node in self.nodes:
            node.on_chunk(chunk)

    def _on_raw(self, data: bytes) -> None:
        if data == self._last_data:
            self.repeats += 1
            return
        try:
            msg = self.decoder.decode(data)
        except ValueError as exc:
            self._refuse('undecodable', f'it does not decode: {shorten(str(exc))}')
            return
        refusal = self.gate.check(msg.stamp_ns, msg.name, msg.position, msg.velocity)
        if refusal is not None:
            self._refuse(refusal.cause, shorten(refusal.reason, 300))
            return
        self._last_data = data
        self.samples += 1
        now = msg.stamp_ns
        nodes = self.nodes
        for node in nodes:
            node.now_ns = now
            node.on_state(msg)
        for node in nodes:  # off the critical path: after every command of the process
            node.flush_state()


def state_gate(joints: Sequence[str], *, mode: str, margin: float, speed_factor: float,
               max_skip: float) -> StateGate:
    """
    Build the process's :class:`~exo_control.guard.StateGate` from the model's joint limits.

    Parameters
    ----------
    joints : sequence of str
        The process's joints.
    mode : str
        ``lockstep`` (every step's stamp, in order) or ``realtime`` (skips up to ``max_skip``).
    margin : float
        rad added on both sides of the URDF range (Table 1's limitation column, the plant's
        hard stops).
    speed_factor : float
        Multiple of the documented speed limit (Table 1) that is still plausible.
    max_skip : float
        Realtime: the largest accepted stamp increment (s).

    """
    from exo_description.model import load_joint_limits
    limits = load_joint_limits()
    bounds = {}
    for j in joints:
        lim = limits.get(j)
        bounds[j] = Bounds(lim.lower - margin, lim.upper + margin, lim.velocity * speed_factor)
    skip = contract.STEP_NS if mode == 'lockstep' else max(int(round(max_skip * 1e9)),
                                                           contract.STEP_NS)
    return StateGate(bounds, step_ns=contract.STEP_NS, max_skip_ns=skip)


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
        if law.needs_joint_inertia:
            key = (node.body_mass, node.body_height, node.scenario)
            if key not in inertia:
                inertia[key] = joint_inertia(ACTUATED_JOINTS, body_mass=node.body_mass,
                                             body_height=node.body_height,
                                             scenario=node.scenario)
            node.inertia = inertia[key][node.joint]  # also for the checks of live gains
        node.log_checks(node.law.gains)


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
        boot.declare_parameter('mode', 'lockstep', ParameterDescriptor(
            description="the simulator's stepping mode: lockstep | realtime (QoS and, in "
                        'realtime, the scheduling below)'))
        rt = declare_realtime(boot, priority=80, cpus=[1], lock_memory=True,
                              what='the executor thread', receive_priority=82)
        boot.declare_parameter('state_margin', 0.1, ParameterDescriptor(
            description='rad beyond the joint range (URDF hard stops) a measured q is refused'))
        # 4: the plant reaches 2.6x the documented ankle speed under Table 3's unstable gains on
        # rehab's drives (a real state: refused, it stalled the lockstep graph); a forged 500
        # rad/s is still refused
        boot.declare_parameter('state_speed_factor', 4.0, ParameterDescriptor(
            description='a measured speed beyond this multiple of the documented joint speed '
                        'limit is refused'))
        boot.declare_parameter('max_state_skip', 0.05, ParameterDescriptor(
            description='realtime mode: largest accepted jump of the state stamp (s); '
                        'lockstep accepts only the next step'))
        joints = list(boot.get_parameter('joints').value)
        controller = boot.get_parameter('controller').value
        gains_file = boot.get_parameter('gains_file').value or None
        mode = boot.get_parameter('mode').value
        gate = {'margin': float(boot.get_parameter('state_margin').value),
                'speed_factor': float(boot.get_parameter('state_speed_factor').value),
                'max_skip': float(boot.get_parameter('max_state_skip').value)}
    finally:
        boot.destroy_node()
    graph_qos.joint_states_qos(mode)  # a bad mode: one line, exit 2
    unknown = [j for j in joints if j not in ACTUATED_JOINTS]
    if unknown or not joints:
        raise ValueError(f'parameter joints: unknown or empty {unknown or joints}; known: '
                         f'{", ".join(ACTUATED_JOINTS)}')
    if len(set(joints)) != len(joints):
        raise ValueError(f'parameter joints: duplicates in {joints}')
    if controller not in controller_names():
        raise ValueError(f'parameter controller: unknown {controller!r}; choose from '
                         f'{", ".join(controller_names())}')
    for name, key in (('state_margin', 'margin'), ('state_speed_factor', 'speed_factor'),
                      ('max_state_skip', 'max_skip')):
        if not (math.isfinite(gate[key]) and gate[key] >= 0):
            raise ValueError(f'parameter {name}: expected a number >= 0, got {gate[key]}')
    _check_gain_parameters(controller, overrides)
    if gains_file is None:
        try:
            gains_file = str(scenario.gains_path(controller))
        except ValueError as exc:
            raise ValueError(f'parameter scenario: {exc}') from None
    return Bootstrap(joints, controller, scenario.name, gains_file, mode, rt, gate)


def _check_gain_parameters(controller: str, overrides, node_name: str = 'mfanftsmc_node') \
        -> None:
    """
    Reject a ``gain_<key>`` given for a key the law does not declare.

    An undeclared ROS parameter would otherwise be ignored without a word. A probe node named
    ``node_name`` sees what the command line and the params files give a node of that name: the
    process's bootstrap name (every node's parameters: ``-p gain_kp:=``, ``/**``), or a joint
    node's (``-p mfanftsmc_<joint>:gain_kp:=``, a ``mfanftsmc_<joint>`` section), whose stray
    gains are named ``<node>:<parameter>``.
    """
    probe = Node(node_name, parameter_overrides=overrides,
                 automatically_declare_parameters_from_overrides=True,
                 start_parameter_services=False, enable_rosout=False)
    try:
        given = sorted(n for n in probe.list_parameters([], 1).names if n.startswith('gain_'))
    finally:
        probe.destroy_node()
    declared = CONTROLLERS[controller].gain_parameters()
    stray = [n for n in given if n not in declared]
    if stray:
        where = '' if node_name == 'mfanftsmc_node' else f'{node_name}:'
        raise ValueError(f'parameter {where}{stray[0]}: law {controller} has no such gain (its '
                         f'gain parameters: {", ".join(declared)})')


class Bootstrap(NamedTuple):
    """The process-wide parameters read before the joint nodes exist."""

    joints: List[str]
    controller: str
    scenario: str
    gains_file: str
    mode: str
    rt: dict
    gate: dict


def build_nodes(args, exit_: ProcessExit):
    """
    Build the per-joint nodes of this process and its shared input subscriptions.

    In realtime mode the calling (executor) thread also gets its realtime settings, and the
    garbage collector is disabled for the rest of the process.
    """
    boot = _bootstrap_parameters(args, [])
    for joint in boot.joints:  # a stray gain given for one joint's node only
        _check_gain_parameters(boot.controller, [], contract.controller_node_name(joint))
    table = load_gains(boot.gains_file)
    nodes = [JointControllerNode(joint=j, controller=boot.controller, table=table,
                                 scenario=boot.scenario, mode=boot.mode)
             for j in boot.joints]
    run_startup_checks(nodes)
    InputFanout(nodes, graph_qos.joint_states_qos(boot.mode),
                state_gate(boot.joints, mode=boot.mode, **boot.gate))
    gc.collect()
    gc.freeze()  # the start-up objects: out of every later collection
    if boot.mode == 'realtime':
        log = nodes[0].get_logger()
        # the executor thread only: with every thread of the process SCHED_FIFO on one CPU (the
        # DDS threads too), a recorded realtime run stopped commanding after about 2 s and the
        # process no longer answered SIGINT or SIGTERM (see the README's realtime notes)
        for setting in realtime.apply(**boot.rt):
            log_outcome(log, setting.ok, f'realtime: {setting.text}')
        gc.disable()
    return nodes


#: Wall s the controller process may wait at shutdown for its last messages' acknowledgements:
#: inside the launch's 5 s ``sigterm_timeout`` after its SIGINT (2 s lost the end of a
#: recorder's controller_state with two test suites on the 2 cores).
ACK_TIMEOUT_S = 4.5


def _flush(nodes) -> None:
    """
    Wait (bounded) until every reliable reader has acknowledged the last commands and states.

    The launch stops the controllers right after the simulator's last step; a recorder still
    catching up would otherwise lose the end of the per-joint topics.
    """
    if nodes and not all_acknowledged([pub for node in nodes
                                       for pub in (node.cmd_pub, node.state_pub, node.gain_pub)],
                                      ACK_TIMEOUT_S):
        nodes[0].get_logger().warning(
            f'not every reader acknowledged the last commands and states within '
            f'{ACK_TIMEOUT_S:g} s: a recorder may miss the end of the run')


def main(args=None) -> int:
    """Entry point of ``mfanftsmc_node``."""
    return run_nodes(build_nodes, args, on_shutdown=_flush)


if __name__ == '__main__':
    raise SystemExit(main())
