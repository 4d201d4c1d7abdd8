"""
Replay-driven regression: drive a fresh controller layer from a recorded bag, compare efforts.

``replay BAG [--controller NAME] [--joints J ...] [--tolerance 0] [--switch-at S]
[--timeout 10] [--startup-timeout 60] [--ros-args ...]``

``BAG`` is a graph recording (``ros2 launch exo_bringup exo.launch.yaml record:=true bag:=DIR``,
a folder) or the in-process experiment's ``DIR/run.mcap``. Everything after ``--ros-args`` goes
to the controller process (e.g. ``--ros-args -p gain_kp:=12.0``).

What it does, in sim time and in lockstep:

1. reads the recorded ``/joint_states`` (the steps), each joint's
   ``/<joint>/effort_command`` (the expected answers) and the reference (below);
2. starts ``exo_control mfanftsmc_node -p controller:=NAME -p joints:=[...]`` (a fresh law
   state), and waits until discovery shows every ``mfanftsmc_<joint>`` subscribed to
   ``/joint_states`` and ``/gait/reference`` and publishing its command;
3. for each step k: publishes the reference chunks that reach 60 ms ahead (transient-local, as
   the gait node does), ``/clock`` = stamp k and the recorded ``/joint_states`` bytes (raw,
   unchanged), waits for every joint's ``/<joint>/effort_command`` stamped k and compares its
   effort with the recorded one: the float64 bit patterns by default (``--tolerance 0``), else
   ``|recorded - replayed| <= tolerance``; a live gain change the bag records for step k
   (``/<joint>/gain_changes``, stamped with the first state the new gains answered) is first
   set on the joint's fresh controller through its ``set_parameters_atomically`` service, and
   step k's state is published once every such set has succeeded, so the new gains take
   effect at the same step as in the recorded run (a refused set ends the replay, exit 1);
4. on the first difference prints one line (step, sim time, joint, recorded and replayed
   values), stops the controllers (SIGINT) and exits 1; when every step is equal prints a
   summary (steps, joints, max abs difference) and exits 0.

The reference, in this order of preference:

* ``recorded``: the bag's ``/gait/reference`` chunks (graph bags), published as recorded.
* ``regenerated`` (``--switch-at S``; negative S: no switch): bags without ``/gait/reference``
  (the in-process experiment's) get the reference rebuilt by exo_gait with the default gait
  file, through the experiment's own code path (:func:`exo_control.experiment.build_gait`,
  :func:`exo_gait.chunks.chunk_from_reference`); every regenerated ``q_d``/``qdot_d`` is first
  checked bit for bit against the recorded ``/<joint>/controller_state``, so a wrong ``S``
  is reported as bad input, not as a controller regression. Needed for ``tde2``.
* ``controller_state``: otherwise the chunks are rebuilt from the recorded
  ``controller_state`` ``q_d``/``qdot_d`` with ``qddot_d = 0``. That is exact for a law
  that declares it never reads ``qddot_d`` (``uses_qddot_d = False`` on its class in
  :mod:`exo_control.laws`: the first-order laws ``mfc``, ``nftsmc``, ``mfanftsmc``); any other
  law is refused with a message asking for ``--switch-at``.

Exit codes: 0 all equal; 1 a difference, a controller that does not answer within
``--timeout`` (naming the joints) or refuses a recorded gain change, or a controller layer that
never became ready / died;
2 bad input (missing, truncated, non-MCAP or non-ros2 bag, no ``/joint_states`` or effort
commands, unknown controller or joint, bad option), one line, no traceback; 130 interrupted.
The process uses the ``ROS_DOMAIN_ID`` of its environment, and so does the controller process
it starts; no other graph may run on that domain (a second ``/joint_states`` publisher is
refused).
"""

from __future__ import annotations

import argparse
from collections import deque
from dataclasses import dataclass, field
import math
import os
import signal
import struct
import subprocess
import sys
import threading
from typing import Dict, List, Optional, Sequence, Tuple

from exo_description.model import ACTUATED_JOINTS
from exo_graph.contract import STEP_NS
from exo_graph.runtime import quiet_when_stdout_closed

PROG = 'replay'
#: Reference chunks are published this far ahead of the replayed stamp (the gait node's
#: default look-ahead: 3 chunks of 20 steps).
LOOKAHEAD_NS = 60_000_000
#: Samples per chunk when the reference is rebuilt or regenerated (the gait node's default).
CHUNK_STEPS = 20
DEFAULT_TIMEOUT_S = 10.0
DEFAULT_STARTUP_TIMEOUT_S = 60.0
DEFAULT_PROGRESS_S = 1.0
#: Period of the watchdog (readiness, step timeout, progress, controller process alive), s.
WATCHDOG_PERIOD_S = 0.05
#: How long the controller process gets to exit after SIGINT (then SIGTERM, SIGKILL), s.
STOP_GRACE_S = 10.0
_F64 = struct.Struct('<d')


class ReplayError(Exception):
    """Bad input (exit code 2); the message is one line naming the input and the problem."""


# --------------------------------------------------------------------------------------------
# The recording (plain Python: no rclpy.init, no DDS)
# --------------------------------------------------------------------------------------------

@dataclass
class Recording:
    """
    What a replay needs from a bag.

    Attributes
    ----------
    path : str
        The bag as given.
    stamps : list of int
        Stamps (ns) of the replayed steps, strictly increasing.
    states : list of bytes
        The recorded ``/joint_states`` CDR of each step.
    efforts : dict
        Joint -> recorded effort of each step (aligned with ``stamps``).
    chunks : list of (int, int, object)
        Reference chunks in publication order: ``(start_ns, end_ns, payload)``, the payload a
        recorded CDR ``bytes`` or a ``JointTrajectory``.
    reference : str
        ``recorded``, ``regenerated`` or ``controller_state``.
    notes : list of str
        Things worth telling the user (e.g. steps left out at the end).
    gain_changes : dict
        Step index -> ``{joint: [rcl_interfaces/msg/Parameter, ...]}``: the recorded live gain
        changes that took effect at that step (``/<joint>/gain_changes``).

    """

    path: str
    stamps: List[int]
    states: List[bytes]
    efforts: Dict[str, List[float]]
    chunks: List[Tuple[int, int, object]]
    reference: str
    notes: List[str] = field(default_factory=list)
    gain_changes: Dict[int, Dict[str, list]] = field(default_factory=dict)

    @property
    def joints(self) -> Tuple[str, ...]:
        return tuple(self.efforts)


def efforts_equal(recorded: float, replayed: float, tolerance: float = 0.0) -> bool:
    """
    Whether a replayed effort equals the recorded one.

    ``tolerance == 0``: the float64 bit patterns are equal (``0.0`` and ``-0.0`` differ, a
    NaN equals only the same NaN). ``tolerance > 0``: ``|recorded - replayed| <= tolerance``,
    and a NaN equals only a NaN.
    """
    if tolerance == 0.0:
        return _F64.pack(recorded) == _F64.pack(replayed)
    if math.isnan(recorded) or math.isnan(replayed):
        return math.isnan(recorded) and math.isnan(replayed)
    return abs(recorded - replayed) <= tolerance


def _stamp_of(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def _fmt_t(stamp_ns: int) -> str:
    return f'{stamp_ns / 1e9:.3f} s'


def _check_type(path: str, topics: dict, topic: str, type_name: str, *old: str) -> None:
    """Refuse a topic of another type than ``type_name`` (or an ``old`` one of older bags)."""
    info = topics.get(topic)
    if info is not None and info.type != type_name and info.type not in old:
        raise ReplayError(f'{path}: {topic} has type {info.type}, expected {type_name}')


def load_recording(path, *, joints: Optional[Sequence[str]] = None,
                   controller: str = 'mfanftsmc',
                   switch_at: Optional[float] = None, gait_config=None) -> Recording:
    """
    Read the steps, the recorded efforts and the reference of a bag.

    Parameters
    ----------
    path : str or os.PathLike
        Bag folder or ``.mcap`` file.
    joints : sequence of str, optional
        Actuated joints to replay (default: every joint with an effort-command topic).
    controller : str
        The law that will be replayed (decides whether a reference rebuilt from
        ``controller_state`` is exact).
    switch_at : float, optional
        Regenerate the reference with exo_gait and this switch time (s; negative: no switch);
        only for bags without ``/gait/reference``.
    gait_config : path, optional
        The gait YAML of that regeneration (default: the gait of the bag's scenario, from its
        metadata, else of the default scenario).

    Returns
    -------
    Recording

    Raises
    ------
    ReplayError
        One line naming the bag (or option) and the problem.

    """
    from exo_bag import BagError, open_bag

    path = os.fspath(path)
    try:
        reader = open_bag(path)
    except BagError as err:
        raise ReplayError(str(err)) from None
    with reader:
        if gait_config is None and switch_at is not None:
            from exo_description.scenario import ScenarioError, load_scenario
            try:
                gait_config = load_scenario(reader.custom_data.get('scenario')).gait_path
            except ScenarioError as exc:
                raise ReplayError(f'{path}: {exc}') from None
        topics = reader.topics
        selected = _select_joints(path, topics, joints)
        mode, has_reference = _reference_mode(path, topics, switch_at, controller)
        steps, efforts, ctrl_rows, cmd_order, raw_chunks, gain_events = _read_messages(
            reader, path, topics, selected, mode, has_reference)

    n, notes = _answered_prefix(path, steps, efforts, selected)
    stamps = [s for s, _ in steps[:n]]
    recording = Recording(path, stamps, [data for _, data in steps[:n]],
                          {j: [efforts[j][s] for s in stamps] for j in selected}, [], mode,
                          notes)
    recording.gain_changes = _gain_changes(path, stamps, [s for s, _ in steps], gain_events,
                                           notes)
    if mode == 'recorded':
        recording.chunks = _recorded_chunks(path, raw_chunks)
    else:
        from exo_graph import contract
        typed = {j for j in selected
                 if getattr(topics.get(contract.controller_state_topic(j)), 'type', None)
                 == contract.CONTROLLER_STATE_TYPE}
        rows = _reference_rows(path, selected, stamps, cmd_order, ctrl_rows,
                               required=mode == 'controller_state', typed=typed)
        if mode == 'controller_state':
            recording.chunks = _rebuilt_chunks(path, selected, stamps, rows)
        else:
            recording.chunks = _regenerated_chunks(path, selected, stamps, rows, switch_at,
                                                   gait_config)
    _check_coverage(path, recording)
    return recording


def _select_joints(path, topics, joints) -> List[str]:
    """Return the joints to replay (canonical order): those asked for, else all with commands."""
    from exo_graph import contract
    _check_type(path, topics, contract.JOINT_STATES_TOPIC, contract.JOINT_STATES_TYPE)
    _check_type(path, topics, contract.REFERENCE_TOPIC, contract.REFERENCE_TYPE)
    if not topics.get(contract.JOINT_STATES_TOPIC, None) or \
            not topics[contract.JOINT_STATES_TOPIC].count:
        raise ReplayError(f'{path}: no /joint_states messages (not a recording of the exo '
                          'graph)')
    available = [j for j in ACTUATED_JOINTS
                 if topics.get(contract.effort_command_topic(j)) is not None
                 and topics[contract.effort_command_topic(j)].count]
    if joints:
        missing = [j for j in joints if j not in available]
        if missing:
            raise ReplayError(f'{path}: no recorded {contract.effort_command_topic(missing[0])}'
                              f' (joints with effort commands: '
                              f'{", ".join(available) or "none"})')
        selected = [j for j in ACTUATED_JOINTS if j in joints]
    else:
        selected = available
    if not selected:
        raise ReplayError(f'{path}: no /<joint>/effort_command messages (not a recording '
                          'of the controller layer)')
    for j in selected:
        _check_type(path, topics, contract.effort_command_topic(j),
                    contract.EFFORT_COMMAND_TYPE)
        _check_type(path, topics, contract.controller_state_topic(j),
                    contract.CONTROLLER_STATE_TYPE, contract.LEGACY_CONTROLLER_STATE_TYPE)
        _check_type(path, topics, contract.gain_changes_topic(j), contract.GAIN_CHANGES_TYPE)
    return selected


def _reference_mode(path, topics, switch_at, controller) -> Tuple[str, bool]:
    """
    Return ``(mode, has_reference)``.

    The reference is ``recorded``, ``regenerated`` or rebuilt from ``controller_state``.
    """
    from exo_control.laws import CONTROLLERS
    from exo_graph import contract
    has_reference = bool(topics.get(contract.REFERENCE_TOPIC)) and \
        topics[contract.REFERENCE_TOPIC].count > 0
    if has_reference and switch_at is not None:
        raise ReplayError(f'--switch-at: {path} records /gait/reference, which is replayed '
                          'as recorded (leave --switch-at out)')
    mode = 'recorded' if has_reference else (
        'regenerated' if switch_at is not None else 'controller_state')
    # a reference rebuilt from controller_state lacks qddot_d: exact only for a law that
    # declares it never reads it
    if mode == 'controller_state' and CONTROLLERS[controller].uses_qddot_d:
        raise ReplayError(f'--controller {controller}: {path} has no /gait/reference and '
                          f'its controller_state does not record qddot_d, which {controller}'
                          ' uses; give --switch-at S to regenerate the reference with '
                          'exo_gait')
    return mode, has_reference


def _read_messages(reader, path, topics, selected, mode, has_reference):
    """
    Return the recorded messages a replay needs.

    ``(steps, efforts, controller_state rows, command order, reference chunks, gain changes)``,
    the gain changes as ``(stamp, joint, ParameterEvent)`` in recorded order.
    """
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from exo_bag import BagError
    from exo_graph import contract
    state_topics = {contract.controller_state_topic(j): j for j in selected}
    cmd_topics = {contract.effort_command_topic(j): j for j in selected}
    gain_topics = {contract.gain_changes_topic(j): j for j in selected
                   if contract.gain_changes_topic(j) in topics}
    wanted = [contract.JOINT_STATES_TOPIC, *cmd_topics, *gain_topics]
    if has_reference:
        wanted.append(contract.REFERENCE_TOPIC)
    if mode != 'recorded':
        wanted += [t for t in state_topics if t in topics]
    steps: List[Tuple[int, bytes]] = []
    efforts: Dict[str, Dict[int, float]] = {j: {} for j in selected}
    ctrl_rows: Dict[str, List[bytes]] = {j: [] for j in selected}
    cmd_order: Dict[str, List[int]] = {j: [] for j in selected}
    raw_chunks: List[bytes] = []
    gain_events: List[tuple] = []
    try:
        for message in reader.messages(topics=wanted):
            topic = message.topic
            if topic == contract.JOINT_STATES_TOPIC:
                msg = deserialize_message(message.data, JointState)
                steps.append((_stamp_of(msg.header), message.data))
            elif topic in gain_topics:
                event = deserialize_message(message.data, ParameterEvent)
                gain_events.append((event.stamp.sec * 1_000_000_000 + event.stamp.nanosec,
                                    gain_topics[topic], event))
            elif topic in cmd_topics:
                joint = cmd_topics[topic]
                msg = deserialize_message(message.data, JointState)
                if list(msg.name) != [joint] or len(msg.effort) != 1:
                    raise ReplayError(f'{path}: a {topic} message does not hold exactly '
                                      f'one effort for {joint}')
                stamp = _stamp_of(msg.header)
                efforts[joint].setdefault(stamp, msg.effort[0])
                cmd_order[joint].append(stamp)
            elif topic == contract.REFERENCE_TOPIC:
                raw_chunks.append(message.data)
            else:
                ctrl_rows[state_topics[topic]].append(message.data)
    except BagError as err:
        raise ReplayError(str(err)) from None
    except ReplayError:
        raise
    except Exception as err:  # noqa: BLE001 - undecodable CDR
        raise ReplayError(f'{path}: a recorded message cannot be decoded ({err})') from None
    return steps, efforts, ctrl_rows, cmd_order, raw_chunks, gain_events


def _gain_changes(path, stamps, all_stamps, events, notes) -> Dict[int, Dict[str, list]]:
    """
    Step index -> ``{joint: [Parameter msg, ...]}`` of the recorded gain changes.

    A change stamped with a recorded state after the replayed steps is left out (a note); one
    whose stamp is no recorded state is bad input. Two events of one joint for one step (not
    written by the controller node, which sends one) merge, the later values winning.
    """
    from rcl_interfaces.msg import ParameterType
    from exo_graph import contract
    index = {stamp: k for k, stamp in enumerate(stamps)}
    recorded = set(all_stamps)
    out: Dict[int, Dict[str, dict]] = {}
    left_out = 0
    for stamp, joint, event in events:
        topic = contract.gain_changes_topic(joint)
        if stamp not in recorded:
            raise ReplayError(f'{path}: a {topic} message is stamped t = {stamp / 1e9:.9g} '
                              's, which is no recorded /joint_states')
        if stamp not in index:
            left_out += 1
            continue
        params = list(event.new_parameters) + list(event.changed_parameters)
        for param in params:
            if param.value.type != ParameterType.PARAMETER_DOUBLE:
                raise ReplayError(f'{path}: a {topic} message sets {param.name} to a value of '
                                  f'type {param.value.type}, not a double')
        out.setdefault(index[stamp], {}).setdefault(joint, {}).update(
            {param.name: param for param in params})
    if left_out:
        notes.append(f'{left_out} recorded gain change(s) after the replayed steps: not '
                     'applied')
    return {k: {j: list(params.values()) for j, params in by_joint.items()}
            for k, by_joint in sorted(out.items())}


def _answered_prefix(path, steps, efforts, selected) -> Tuple[int, List[str]]:
    """``(n, notes)``: the longest prefix of /joint_states answered by every selected joint."""
    stamps = [s for s, _ in steps]
    for i in range(1, len(stamps)):
        if stamps[i] <= stamps[i - 1]:
            raise ReplayError(f'{path}: /joint_states stamps are not increasing at message {i} '
                              f'(t = {_fmt_t(stamps[i - 1])} then {_fmt_t(stamps[i])})')
    n = 0
    while n < len(stamps) and all(stamps[n] in efforts[j] for j in selected):
        n += 1
    if n == 0:
        unanswered = [j for j in selected if stamps[0] not in efforts[j]]
        raise ReplayError(f'{path}: the first /joint_states (t = {_fmt_t(stamps[0])}) has no '
                          f'recorded effort command from {", ".join(unanswered)}')
    notes = []
    if n < len(stamps):
        unanswered = [j for j in selected if stamps[n] not in efforts[j]]
        notes.append(f'replaying {n} of {len(stamps)} recorded /joint_states: from t = '
                     f'{_fmt_t(stamps[n])} on, no recorded command of {", ".join(unanswered)}')
    return n, notes


def _recorded_chunks(path: str, raw_chunks: List[bytes]) -> List[Tuple[int, int, object]]:
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import JointTrajectory
    from exo_gait.messages import msg_to_chunk
    out = []
    for i, data in enumerate(raw_chunks):
        try:
            chunk = msg_to_chunk(deserialize_message(data, JointTrajectory))
        except Exception as err:  # noqa: BLE001 - ValueError of msg_to_chunk or bad CDR
            raise ReplayError(f'{path}: /gait/reference message {i} is not a reference chunk '
                              f'({err})') from None
        out.append((chunk.start_ns, chunk.end_ns, data))
    return out


def _reference_rows(path, joints, stamps, cmd_order, ctrl_rows, *, required: bool,
                    typed=frozenset()):
    """
    Per joint, ``(q_d, qdot_d)`` of each replayed step from the recorded controller_state.

    The i-th controller_state of a joint belongs to its i-th effort command (both are published
    by the same step). Returns None for a joint without controller_state when not ``required``.
    ``typed``: the joints whose controller_state is an ``exo_msgs/msg/ControllerState`` (its
    header stamp says the step); the others are the Float64MultiArray of older bags.
    """
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    from exo_control.laws import FIELDS
    from exo_graph import contract
    from exo_graph.codecs import decode_controller_state
    rows = {}
    for joint in joints:
        raw = ctrl_rows[joint]
        topic = contract.controller_state_topic(joint)
        if raw and joint in typed:  # exo_msgs/msg/ControllerState: the stamp is in the header
            by_stamp = {}
            for data in raw:
                try:
                    view = decode_controller_state(data)
                except ValueError as exc:
                    raise ReplayError(f'{path}: {topic}: {exc}') from None
                by_stamp.setdefault(view.stamp_ns, (view.values[0], view.values[1]))
            missing = [s for s in stamps if s not in by_stamp]
            if missing:
                raise ReplayError(f'{path}: {topic} has no message for the step at t = '
                                  f'{_fmt_t(missing[0])}: cannot rebuild its reference')
            rows[joint] = [by_stamp[s] for s in stamps]
            continue
        if not raw:
            if required:
                raise ReplayError(f'{path}: no /gait/reference and no {topic} to rebuild the '
                                  'reference from')
            rows[joint] = None
            continue
        if len(raw) != len(cmd_order[joint]):
            raise ReplayError(f'{path}: {topic} has {len(raw)} messages for '
                              f'{len(cmd_order[joint])} effort commands (a zero-torque step?): '
                              'cannot pair them with the steps')
        by_stamp = {}
        index_qd = index_qdotd = None
        for stamp, data in zip(cmd_order[joint], raw):
            msg = deserialize_message(data, Float64MultiArray)
            if index_qd is None:
                label = msg.layout.dim[0].label if msg.layout.dim else ''
                names = label.split(',') if label else list(FIELDS)
                if 'q_d' not in names or 'qdot_d' not in names:
                    raise ReplayError(f'{path}: {topic} does not name q_d and qdot_d in its '
                                      f'layout label {label!r}')
                index_qd, index_qdotd = names.index('q_d'), names.index('qdot_d')
            if len(msg.data) <= max(index_qd, index_qdotd):
                raise ReplayError(f'{path}: a {topic} message has {len(msg.data)} values')
            by_stamp.setdefault(stamp, (msg.data[index_qd], msg.data[index_qdotd]))
        rows[joint] = [by_stamp[s] for s in stamps]
    return rows


def _uniform_step(path: str, stamps: List[int]) -> int:
    step = stamps[1] - stamps[0] if len(stamps) > 1 else STEP_NS
    for i in range(1, len(stamps)):
        if stamps[i] - stamps[i - 1] != step:
            raise ReplayError(f'{path}: /joint_states stamps are not evenly spaced (at t = '
                              f'{_fmt_t(stamps[i])}): cannot rebuild reference chunks')
    return step


def _rebuilt_chunks(path, joints, stamps, rows) -> List[Tuple[int, int, object]]:
    from exo_gait.chunks import Chunk
    from exo_gait.messages import chunk_to_msg
    step = _uniform_step(path, stamps)
    out = []
    zeros = (0.0,) * len(joints)
    for first in range(0, len(stamps), CHUNK_STEPS):
        idx = range(first, min(first + CHUNK_STEPS, len(stamps)))
        chunk = Chunk(stamps[first], step, tuple(joints),
                      tuple(tuple(rows[j][i][0] for j in joints) for i in idx),
                      tuple(tuple(rows[j][i][1] for j in joints) for i in idx),
                      tuple(zeros for _ in idx))
        out.append((chunk.start_ns, chunk.end_ns, chunk_to_msg(chunk)))
    return out


def _regenerated_chunks(path, joints, stamps, rows, switch_at,
                        gait_config=None) -> List[Tuple[int, int, object]]:
    from exo_control.experiment import build_gait
    from exo_gait.chunks import chunk_from_reference
    from exo_gait.messages import chunk_to_msg
    step = _uniform_step(path, stamps)
    try:
        gait = build_gait(None if switch_at < 0 else switch_at, gait_config=gait_config)
    except ValueError as err:
        raise ReplayError(f'--switch-at {switch_at:g}: {err}') from None
    columns = [ACTUATED_JOINTS.index(j) for j in joints]
    out = []
    count = len(stamps)
    for first in range(0, count, CHUNK_STEPS):
        chunk = chunk_from_reference(gait, stamps[0] + first * step, step, CHUNK_STEPS,
                                     ACTUATED_JOINTS)
        for i in range(CHUNK_STEPS):
            k = first + i
            if k >= count:
                break
            for joint, col in zip(joints, columns):
                want = rows.get(joint)
                if want is None:
                    continue
                got = (chunk.positions[i][col], chunk.velocities[i][col])
                if not (efforts_equal(got[0], want[k][0]) and efforts_equal(got[1], want[k][1])):
                    raise ReplayError(
                        f'--switch-at {switch_at:g}: the regenerated reference differs from '
                        f'the recorded one of {joint} at step {k} (t = {_fmt_t(stamps[k])}): '
                        f'q_d {want[k][0]!r} recorded, {got[0]!r} regenerated (another switch '
                        'time or gait file?)')
        out.append((chunk.start_ns, chunk.end_ns, chunk_to_msg(chunk)))
    return out


def _check_coverage(path: str, recording: Recording) -> None:
    """Every replayed stamp must fall on a point of the latest chunk starting at or before it."""
    latest: Dict[int, Tuple[int, int]] = {}
    for start, end, _ in recording.chunks:
        latest[start] = (end, start)  # a later chunk with the same start replaces the older
    starts = sorted(latest)
    i = -1
    for stamp in recording.stamps:
        while i + 1 < len(starts) and starts[i + 1] <= stamp:
            i += 1
        if i < 0 or latest[starts[i]][0] <= stamp:
            raise ReplayError(f'{path}: /gait/reference does not cover t = {_fmt_t(stamp)} '
                              '(recording incomplete)')


# --------------------------------------------------------------------------------------------
# The controller process
# --------------------------------------------------------------------------------------------

def controller_command(controller: str, joints: Sequence[str],
                       ros_args: Sequence[str] = (), scenario: Optional[str] = None) -> List[str]:
    """Return the command line of the controller process (what ``ros2 run`` would execute)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix('exo_control')
    except PackageNotFoundError:
        raise ReplayError('package exo_control is not installed (build the workspace and '
                          'source env.sh)') from None
    exe = os.path.join(prefix, 'lib', 'exo_control', 'mfanftsmc_node')
    if not os.access(exe, os.X_OK):
        raise ReplayError(f'{exe}: the controller executable is missing (build the workspace)')
    cmd = [exe, '--ros-args', '-p', f'controller:={controller}',
           '-p', f'joints:=[{",".join(joints)}]']
    if scenario:
        cmd += ['-p', f'scenario:={scenario}']
    return cmd + list(ros_args)


class ControllerProcess:
    """
    The controller layer under test: a child process whose output goes to our stderr.

    It stays in this process's group, so a terminal Ctrl-C or a kill of the group reaches it.
    """

    def __init__(self, cmd: Sequence[str]):
        env = dict(os.environ, PYTHONUNBUFFERED='1')
        self.popen = subprocess.Popen(list(cmd), stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                      text=True, errors='replace', bufsize=1, env=env)
        self.tail: deque = deque(maxlen=20)
        self._reader = threading.Thread(target=self._forward, daemon=True)
        self._reader.start()

    def _forward(self) -> None:
        for line in self.popen.stdout:
            line = line.rstrip('\n')
            self.tail.append(line)
            print(f'[mfanftsmc_node] {line}', file=sys.stderr, flush=True)

    def poll(self) -> Optional[int]:
        return self.popen.poll()

    def error_line(self) -> str:
        """Return the child's last line that looks like an error (else its last line)."""
        self._reader.join(timeout=1.0)
        lines = [line for line in self.tail if line.strip()]
        for line in reversed(lines):
            if 'error' in line.lower():
                return line.strip()
        return lines[-1].strip() if lines else '(no output)'

    def stop(self) -> Optional[int]:
        """SIGINT, then SIGTERM, then SIGKILL; the exit code."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.popen.poll() is not None:
                break
            self.popen.send_signal(sig)
            try:
                self.popen.wait(timeout=STOP_GRACE_S)
            except subprocess.TimeoutExpired:
                continue
        code = self.popen.wait()
        self._reader.join(timeout=2.0)
        return code


# --------------------------------------------------------------------------------------------
# The replay node
# --------------------------------------------------------------------------------------------

@dataclass
class Outcome:
    """How a replay ended: exit ``code`` and the final line (stdout for 0/1 verdicts)."""

    code: int
    line: str
    verdict: bool = False


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

class _Parser(argparse.ArgumentParser):

    def error(self, message):  # one line, exit 2 (argparse prints the usage too)
        raise ReplayError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description='Drive a fresh controller layer from a recorded bag '
                     'and compare its effort commands with the recorded ones (everything after '
                     '--ros-args goes to the controller process).')
    parser.add_argument('bag', metavar='BAG', help="graph bag folder or the experiment's "
                        'DIR/run.mcap')
    parser.add_argument('--controller', default=None,
                        help="control law of the replayed controllers (default: the bag's, "
                             'from its metadata, else mfanftsmc)')
    parser.add_argument('--scenario', default=None,
                        help='scenario whose gains (and gait, for --switch-at) the replay uses '
                             "(default: the bag's, from its metadata, else rehab)")
    parser.add_argument('--joints', nargs='+', metavar='JOINT',
                        help='replay only these actuated joints (default: all recorded)')
    parser.add_argument('--tolerance', type=float, default=0.0,
                        help='allowed |recorded - replayed| (default 0: bit for bit)')
    parser.add_argument('--switch-at', type=float, default=None, metavar='S',
                        help='bags without /gait/reference: regenerate it with exo_gait and '
                             'this switch time (s; negative: no switch)')
    parser.add_argument('--timeout', type=float, default=DEFAULT_TIMEOUT_S,
                        help="wall seconds to wait for a step's commands (default 10)")
    parser.add_argument('--startup-timeout', type=float, default=DEFAULT_STARTUP_TIMEOUT_S,
                        help='wall seconds to wait for the controllers (default 60)')
    parser.add_argument('--progress', type=float, default=DEFAULT_PROGRESS_S,
                        help='wall seconds between progress lines (default 1)')
    return parser


def split_ros_args(argv: Sequence[str]) -> Tuple[List[str], List[str]]:
    """
    Return ``(own arguments, controller ROS arguments)``.

    Everything from ``--ros-args`` on goes to the controller process.
    """
    argv = list(argv)
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        return argv[:i], argv[i:]
    return argv, []


def parse_args(argv: Sequence[str]):
    """Parse and check the command line; ReplayError (exit 2) on a usage error."""
    from exo_control.laws import controller_names
    from exo_graph.runtime import cli_sets_parameter
    own, ros_args = split_ros_args(argv)
    ns = build_parser().parse_args(own)
    if ns.controller is not None and ns.controller not in controller_names():
        raise ReplayError(f'--controller: unknown controller {ns.controller!r}; choose from '
                          f'{", ".join(controller_names())}')
    if ns.joints:
        bad = [j for j in ns.joints if j not in ACTUATED_JOINTS]
        if bad:
            raise ReplayError(f'--joints: unknown joint {bad[0]!r}; actuated joints: '
                              f'{", ".join(ACTUATED_JOINTS)}')
        if len(set(ns.joints)) != len(ns.joints):
            raise ReplayError(f'--joints: duplicates in {" ".join(ns.joints)}')
    for name, value in (('--tolerance', ns.tolerance), ('--timeout', ns.timeout),
                        ('--startup-timeout', ns.startup_timeout), ('--progress', ns.progress)):
        if not math.isfinite(value) or value < 0 or (value == 0 and name != '--tolerance'):
            raise ReplayError(f'{name} {value:g}: must be a positive number'
                              + (' or 0' if name == '--tolerance' else ''))
    if ns.switch_at is not None and not math.isfinite(ns.switch_at):
        raise ReplayError(f'--switch-at {ns.switch_at}: must be a number of seconds')
    if ns.scenario is not None:
        from exo_description.scenario import ScenarioError, load_scenario
        try:
            load_scenario(ns.scenario)
        except ScenarioError as exc:
            raise ReplayError(f'--scenario: {exc}') from None
    for param, option in (('controller', '--controller'), ('joints', '--joints'),
                          ('scenario', '--scenario')):
        if cli_sets_parameter(ros_args, param):
            raise ReplayError(f'--ros-args -p {param}: use {option} instead')
    return ns, ros_args


def recorded_setup(path, controller: Optional[str], scenario: Optional[str]):
    """
    Return ``(law, Scenario, note)`` of a replay.

    From the options, else the bag's metadata, else the defaults; ``note`` says when the bag named
    no scenario.
    """
    from exo_bag import BagError, open_bag
    from exo_control.laws import controller_names
    from exo_description.scenario import DEFAULT_SCENARIO, ScenarioError, load_scenario
    try:
        with open_bag(os.fspath(path)) as reader:
            custom = dict(reader.custom_data)
    except BagError as err:
        raise ReplayError(str(err)) from None
    if controller is None:
        controller = custom.get('controller') or 'mfanftsmc'
        if controller not in controller_names():
            raise ReplayError(f'{path}: the bag was recorded with the law {controller!r}, '
                              f'which is not installed (choose with --controller)')
    name = scenario or custom.get('scenario') or DEFAULT_SCENARIO
    try:
        resolved = load_scenario(name)
    except ScenarioError as exc:
        raise ReplayError(f'--scenario: {exc}' if scenario else f'{path}: {exc}') from None
    note = '' if scenario or 'scenario' in custom else ' (the bag does not name one)'
    return controller, resolved, note


def run(ns, ros_args: Sequence[str]) -> int:
    """Load the bag, start the controllers, replay; the exit code."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from exo_bag.recorder import StopRequest
    from exo_graph.runtime import make_executor

    controller, scenario, note = recorded_setup(ns.bag, ns.controller, ns.scenario)
    recording = load_recording(ns.bag, joints=ns.joints, controller=controller,
                               switch_at=ns.switch_at, gait_config=scenario.gait_path)
    print(f'{PROG}: replaying {controller} in the {scenario.name} scenario{note}',
          file=sys.stderr, flush=True)
    cmd = controller_command(controller, recording.joints, ros_args, scenario=scenario.name)
    stop = StopRequest()
    stop.install()
    controllers = None
    node = None
    outcome: Optional[Outcome] = None
    try:
        from exo_graph.runtime import init_rclpy
        init_rclpy(args=[PROG], signal_handler_options=SignalHandlerOptions.NO)
        controllers = ControllerProcess(cmd)
        from exo_bringup.replay_node import ReplayNode
        node = ReplayNode(recording, controllers, tolerance=ns.tolerance,
                          timeout_s=ns.timeout, startup_timeout_s=ns.startup_timeout,
                          progress_s=ns.progress)
        from exo_graph.runtime import check_exposure
        check_exposure(node)
        node.stopping = lambda: stop.requested
        executor = make_executor()
        executor.add_node(node)
        try:
            while node.outcome is None and not stop.requested:
                executor.spin_once(timeout_sec=0.1)
        finally:
            executor.remove_node(node)
            executor.shutdown()
        if node.outcome is not None:
            outcome = node.outcome
        else:
            done = max(node.k, 0)
            outcome = Outcome(130, f'{PROG}: interrupted at step {done} / '
                                   f'{len(recording.stamps)}')
    finally:
        stop.restore()
        if outcome is not None:  # the verdict first: stopping the controllers takes a while
            print(outcome.line, file=sys.stdout if outcome.verdict else sys.stderr, flush=True)
        code = controllers.stop() if controllers is not None else None
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code not in (None, 0) and outcome.verdict:
        print(f'{PROG}: warning: the controller process exited with code {code} after SIGINT',
              file=sys.stderr)
    return outcome.code


@quiet_when_stdout_closed
def main(args: Optional[Sequence[str]] = None) -> int:
    """Entry point ``replay``."""
    argv = list(sys.argv[1:] if args is None else args)
    from exo_graph.runtime import DdsProfileError
    try:
        ns, ros_args = parse_args(argv)
        return run(ns, ros_args)
    except (ReplayError, DdsProfileError) as err:
        print(f'{PROG}: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before the stop handler was installed
        print(f'{PROG}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
