"""Tests of :mod:`exo_graph.codecs`: byte for byte against rclpy's serialization.

The reference of every encoder is ``exo_bag.cdr.normalized(serialize_message(msg), plan)`` of
the message the project's builders make (what a subscriber in another process receives); the
decoders read that and rclpy's raw output (junk in the padding and after the end).
"""

import math
import os
import random
import struct
import subprocess
import sys

import numpy as np
import numpy.testing as npt
import pytest

from exo_graph import codecs
from exo_graph.codecs import (ControllerStateCodec, decode_clock, decode_controller_state,
                              decode_effort_command, decode_float64_multi_array,
                              decode_joint_state, EffortCommandCodec, encode_clock,
                              decode_joint_trajectory, Float64MultiArrayCodec, JointEffortCodec,
                              JointStateCodec, JointStateDecoder, JointStateView,
                              JointTrajectoryCodec)

rclpy = pytest.importorskip('rclpy')
from builtin_interfaces.msg import Time  # noqa: E402
from exo_msgs.msg import ControllerState  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint  # noqa: E402

from exo_bag.cdr import cdr_plan, normalized  # noqa: E402
from exo_control.laws import FIELDS, StepRecord  # noqa: E402
from exo_control.messages import (CONTROLLER_STATE_FIELDS, CONTROLLER_STATE_LABEL,  # noqa: E402
                                  controller_state_msg, effort_command_msg,
                                  float64_multi_array_state_msg)
from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS  # noqa: E402
from exo_graph.stamps import time_msg  # noqa: E402
from exo_sim.messages import clock_msg, JOINT_STATES_FRAME, joint_state_msg  # noqa: E402

PLANS = {cls: cdr_plan(cls) for cls in (JointState, Float64MultiArray, Clock, JointTrajectory,
                                        ControllerState)}

NS = 1_000_000_000
STAMP_MIN = -2 ** 31 * NS
STAMP_MAX = (2 ** 31 - 1) * NS + NS - 1
EDGE_STAMPS = [0, 1, NS - 1, NS, NS + 1, -1, -NS, -NS + 1, -NS - 1, STAMP_MIN, STAMP_MIN + 1,
               STAMP_MAX, STAMP_MAX - 1, (2 ** 31 - 1) * NS, 1_700_000_000 * NS + 123_456_789]

SPECIAL = [0.0, -0.0, math.inf, -math.inf, math.nan, -math.nan, 5e-324, -5e-324,
           2.2250738585072009e-308, -2.225073858507201e-308, 1.7976931348623157e308,
           -1.7976931348623157e308, 1e-310, 1.0, -1.0,
           struct.unpack('<d', struct.pack('<Q', 0x7ff8_0000_dead_beef))[0],  # NaN payload
           struct.unpack('<d', struct.pack('<Q', 0xfff0_0000_0000_0001))[0]]   # signalling NaN

ODD_NAMES = ['a', 'bc', 'def', 'ghij', 'klmno', 'p' * 6, 'q' * 7, 'knée', 'r' * 9]
NAME_SETS = {
    'all': list(ALL_JOINTS),
    'actuated': list(ACTUATED_JOINTS),
    'odd': ODD_NAMES,
    'one_odd': ['abc'],
    'one_even': ['abcd'],
    'empty': [],
}


def wire(msg) -> bytes:
    """What a subscriber in another process receives for ``msg``."""
    return normalized(serialize_message(msg), PLANS[type(msg)])


def bits(values) -> bytes:
    """The float64 bit patterns of ``values`` (to compare NaNs and -0.0 exactly)."""
    return struct.pack(f'<{len(values)}d', *values)


def random_double(rng: random.Random) -> float:
    r = rng.random()
    if r < 0.25:
        return rng.choice(SPECIAL)
    if r < 0.5:  # any bit pattern: NaN payloads, subnormals, huge and tiny values
        return struct.unpack('<d', rng.getrandbits(64).to_bytes(8, 'little'))[0]
    return rng.uniform(-1e3, 1e3)


def random_stamp(rng: random.Random) -> int:
    r = rng.random()
    if r < 0.2:
        return rng.choice(EDGE_STAMPS)
    if r < 0.6:
        return rng.randint(STAMP_MIN, STAMP_MAX)
    return rng.randint(0, 100 * NS)


def samples(seed: int, count: int, n: int):
    rng = random.Random(seed)
    for _ in range(count):
        yield (random_stamp(rng), [random_double(rng) for _ in range(n)],
               [random_double(rng) for _ in range(n)], [random_double(rng) for _ in range(n)])


def joint_state(stamp_ns, names, position, velocity, effort, frame_id=JOINT_STATES_FRAME):
    msg = joint_state_msg(stamp_ns, names, position, velocity, effort)
    msg.header.frame_id = frame_id
    return msg


def assert_view(view, msg):
    assert isinstance(view, JointStateView)
    assert view.stamp_ns == msg.header.stamp.sec * NS + msg.header.stamp.nanosec
    assert view.frame_id == msg.header.frame_id
    assert view.name == tuple(msg.name)
    for field in ('position', 'velocity', 'effort'):
        got = getattr(view, field)
        assert isinstance(got, tuple)
        assert bits(got) == bits(list(getattr(msg, field))), field


def assert_msg_fields(msg, stamp_ns, frame_id, names, position, velocity, effort):
    assert msg.header.stamp.sec * NS + msg.header.stamp.nanosec == stamp_ns
    assert msg.header.frame_id == frame_id
    assert list(msg.name) == list(names)
    for field, want in (('position', position), ('velocity', velocity), ('effort', effort)):
        assert bits(list(getattr(msg, field))) == bits(want), field


# ------------------------------------------------------------------------------------------
# the reference itself


def test_rclpy_keeps_the_bit_patterns_of_doubles():
    # The comparison below is only meaningful if rclpy carries NaN payloads through.
    msg = joint_state(0, ['a'] * len(SPECIAL), SPECIAL, SPECIAL, SPECIAL)
    back = deserialize_message(serialize_message(msg), JointState)
    assert bits(list(back.position)) == bits(SPECIAL)


def test_time_accepts_the_int32_edges():
    assert time_msg(STAMP_MIN) == Time(sec=-2 ** 31, nanosec=0)
    assert time_msg(STAMP_MAX) == Time(sec=2 ** 31 - 1, nanosec=NS - 1)


# ------------------------------------------------------------------------------------------
# JointState


@pytest.mark.parametrize('frame_id', [JOINT_STATES_FRAME, '', 'ab', 'abcd', 'world_frame'])
@pytest.mark.parametrize('names', sorted(NAME_SETS))
def test_joint_state_encode_is_the_wire_bytes(names, frame_id):
    names = NAME_SETS[names]
    codec = JointStateCodec(names, frame_id=frame_id)
    for stamp, q, qd, tau in samples(hash((len(names), frame_id)) & 0xffff, 150, len(names)):
        msg = joint_state(stamp, names, q, qd, tau, frame_id)
        assert codec.encode(stamp, q, qd, tau) == wire(msg)


def test_joint_state_codec_default_frame_is_the_simulators():
    codec = JointStateCodec(ALL_JOINTS)
    assert codec.frame_id == JOINT_STATES_FRAME
    q = [0.1 * i for i in range(12)]
    assert codec.encode(5, q, q, q) == wire(joint_state_msg(5, ALL_JOINTS, q, q, q))


def test_joint_state_encode_edge_stamps():
    codec = JointStateCodec(ACTUATED_JOINTS)
    values = [1.5] * 10
    for stamp in EDGE_STAMPS:
        data = codec.encode(stamp, values, values, values)
        assert data == wire(joint_state_msg(stamp, ACTUATED_JOINTS, values, values, values))
        assert decode_joint_state(data).stamp_ns == stamp


def test_joint_state_encode_accepts_tuples_numpy_and_ints():
    codec = JointStateCodec(ALL_JOINTS)
    q = np.linspace(-1.0, 1.0, 12)
    ref = wire(joint_state_msg(7, ALL_JOINTS, q, q, q))
    assert codec.encode(7, q, q, q) == ref
    assert codec.encode(7, tuple(q), q.tolist(), q.astype(np.float64)) == ref
    assert codec.encode(np.int64(7), q, q, q) == ref
    ints = list(range(12))
    assert codec.encode(7, ints, ints, ints) == wire(joint_state_msg(7, ALL_JOINTS, ints, ints,
                                                                     ints))
    f32 = np.linspace(-1.0, 1.0, 12, dtype=np.float32)
    assert codec.encode(7, f32, f32, f32) == wire(joint_state_msg(7, ALL_JOINTS, f32, f32, f32))


def test_joint_state_encode_float_stamp_is_truncated_like_time_msg():
    codec = JointStateCodec(['a'])
    for stamp in (1.7e9, -1.5, 2.0):
        assert codec.encode(stamp, [1.0], [2.0], [3.0]) == wire(
            joint_state_msg(stamp, ['a'], [1.0], [2.0], [3.0]))


@pytest.mark.parametrize('names', sorted(NAME_SETS))
def test_joint_state_encoded_bytes_deserialize_in_rclpy(names):
    names = NAME_SETS[names]
    codec = JointStateCodec(names)
    for stamp, q, qd, tau in samples(3, 40, len(names)):
        msg = deserialize_message(codec.encode(stamp, q, qd, tau), JointState)
        assert_msg_fields(msg, stamp, JOINT_STATES_FRAME, names, q, qd, tau)


@pytest.mark.parametrize('names', sorted(NAME_SETS))
def test_decode_joint_state_of_rclpy_bytes(names):
    names = NAME_SETS[names]
    for stamp, q, qd, tau in samples(11, 60, len(names)):
        msg = joint_state(stamp, names, q, qd, tau, frame_id='odd')
        raw = serialize_message(msg)
        assert_view(decode_joint_state(raw), msg)
        assert_view(decode_joint_state(wire(msg)), msg)
        assert_view(decode_joint_state(bytearray(raw)), msg)
        assert_view(decode_joint_state(memoryview(raw)), msg)


def test_decode_joint_state_with_arrays_of_other_lengths():
    msg = JointState()
    msg.header.stamp = Time(sec=3, nanosec=4)
    msg.name = ['a', 'bb', 'ccc']
    msg.effort = [1.0, -0.0]
    msg.velocity = [math.nan]
    for data in (serialize_message(msg), wire(msg)):
        assert_view(decode_joint_state(data), msg)
        decoder = JointStateDecoder()
        assert_view(decoder.decode(data), msg)
        assert_view(decoder.decode(data), msg)


def test_decode_joint_state_nanosec_beyond_one_second():
    msg = JointState()
    msg.header.stamp = Time(sec=-2, nanosec=2 ** 32 - 1)
    msg.name = ['x']
    assert decode_joint_state(wire(msg)).stamp_ns == -2 * NS + 2 ** 32 - 1


@pytest.mark.parametrize('names', sorted(NAME_SETS))
def test_joint_state_round_trip(names):
    names = NAME_SETS[names]
    codec = JointStateCodec(names, frame_id='f')
    decoder = JointStateDecoder()
    for stamp, q, qd, tau in samples(5, 100, len(names)):
        data = codec.encode(stamp, q, qd, tau)
        for view in (decode_joint_state(data), decoder.decode(data)):
            assert view.stamp_ns == stamp and view.frame_id == 'f' and view.name == tuple(names)
            assert bits(view.position) == bits(q)
            assert bits(view.velocity) == bits(qd)
            assert bits(view.effort) == bits(tau)
    assert decoder.misses == 1 and decoder.hits == 99


def test_joint_state_decoder_cache_miss_when_names_differ():
    decoder = JointStateDecoder()
    codecs_ = [JointStateCodec(ALL_JOINTS), JointStateCodec(ACTUATED_JOINTS),
               JointStateCodec(ODD_NAMES), JointStateCodec(ALL_JOINTS, frame_id='world'),
               JointStateCodec(list(ALL_JOINTS[:-1]) + ['right_ankle_ab'])]
    rng = random.Random(2)
    expected_misses = 0
    last = None
    for _ in range(300):
        k = rng.randrange(len(codecs_))
        codec = codecs_[k]
        n = len(codec.names)
        stamp, q, qd, tau = next(samples(rng.randrange(1 << 30), 1, n))
        view = decoder.decode(codec.encode(stamp, q, qd, tau))
        expected_misses += k != last
        last = k
        assert view.name == codec.names and view.frame_id == codec.frame_id
        assert view.stamp_ns == stamp
        assert bits(view.position + view.velocity + view.effort) == bits(q + qd + tau)
    assert decoder.misses == expected_misses
    assert decoder.hits == 300 - expected_misses


def test_joint_state_decoder_same_names_other_lengths_is_a_miss():
    names = ['a', 'b']
    full = wire(joint_state_msg(1, names, [1.0, 2.0], [3.0, 4.0], [5.0, 6.0]))
    short = JointState(name=names, effort=[7.0, 8.0])
    short.header.frame_id = JOINT_STATES_FRAME
    decoder = JointStateDecoder()
    assert decoder.decode(full).effort == (5.0, 6.0)
    view = decoder.decode(wire(short))
    assert view.position == () and view.velocity == () and view.effort == (7.0, 8.0)
    assert decoder.misses == 2
    assert decoder.decode(full).position == (1.0, 2.0)


def test_joint_state_decoder_raw_rclpy_bytes():
    decoder = JointStateDecoder()
    for stamp, q, qd, tau in samples(8, 100, 12):
        msg = joint_state_msg(stamp, ALL_JOINTS, q, qd, tau)
        assert_view(decoder.decode(serialize_message(msg)), msg)
        assert_view(decoder.decode(wire(msg)), msg)


# ------------------------------------------------------------------------------------------
# the effort command


@pytest.mark.parametrize('joint', list(ACTUATED_JOINTS) + ['a', 'ab', 'abc', 'abcd', 'knée'])
def test_effort_command_encode_is_the_wire_bytes(joint):
    codec = EffortCommandCodec(joint)
    rng = random.Random(joint)
    for stamp in EDGE_STAMPS + [random_stamp(rng) for _ in range(100)]:
        effort = random_double(rng)
        msg = effort_command_msg(stamp, joint, effort)
        data = codec.encode(stamp, effort)
        assert data == wire(msg)
        back = deserialize_message(data, JointState)
        assert_msg_fields(back, stamp, '', [joint], [], [], [effort])
        got = decode_effort_command(data)
        assert got[:2] == (stamp, joint) and bits([got[2]]) == bits([effort])
        for other in (serialize_message(msg), bytearray(data), memoryview(data)):
            got = decode_effort_command(other)
            assert got[:2] == (stamp, joint) and bits([got[2]]) == bits([effort])


def test_effort_command_decode_of_a_joint_never_encoded_here():
    joint = 'some_joint_decoded_only_xyz'
    codecs._EFFORT_LAYOUTS.clear()
    msg = effort_command_msg(-5, joint, -0.0)
    for data in (serialize_message(msg), wire(msg), wire(msg)):
        stamp, name, effort = decode_effort_command(data)
        assert (stamp, name) == (-5, joint) and bits([effort]) == bits([-0.0])
    assert any(v[0] == joint for v in codecs._EFFORT_LAYOUTS.values())


def test_effort_command_decode_ignores_frame_position_velocity():
    msg = effort_command_msg(12 * NS + 3, 'left_knee_fe', 2.5)
    msg.header.frame_id = 'pelvis'
    msg.position = [1.0, 2.0, 3.0]
    msg.velocity = [4.0]
    for data in (serialize_message(msg), wire(msg)):
        assert decode_effort_command(data) == (12 * NS + 3, 'left_knee_fe', 2.5)


@pytest.mark.parametrize('names,efforts', [
    (['a', 'b'], [1.0]), (['a', 'b'], [1.0, 2.0]), (['a'], []), (['a'], [1.0, 2.0]), ([], [1.0]),
    ([], []), (list(ALL_JOINTS), [0.0] * 12)])
def test_effort_command_decode_wrong_counts(names, efforts):
    msg = JointState(name=names, effort=efforts)
    for data in (serialize_message(msg), wire(msg)):
        with pytest.raises(ValueError, match='exactly 1 name and 1 effort'):
            decode_effort_command(data)


def test_effort_command_decode_of_a_full_joint_state_is_a_value_error():
    q = [0.0] * 12
    data = JointStateCodec(ALL_JOINTS).encode(1, q, q, q)
    with pytest.raises(ValueError, match=r'got 12 names and 12 efforts'):
        decode_effort_command(data)


# ------------------------------------------------------------------------------------------
# ControllerState (controller_state)

JOINT_NAMES = list(ACTUATED_JOINTS) + ['', 'a', 'ab', 'abc', 'abcd', 'knée', 'x' * 37]


@pytest.mark.parametrize('joint', JOINT_NAMES)
def test_controller_state_encode_is_the_wire_bytes(joint):
    codec = ControllerStateCodec(joint)
    cmd_codec = EffortCommandCodec(joint or 'j')
    rng = random.Random(joint)
    for i in range(120):
        record = [random_double(rng) for _ in FIELDS]
        stamp = EDGE_STAMPS[i] if i < len(EDGE_STAMPS) else random_stamp(rng)
        data = codec.encode(stamp, record)
        msg = controller_state_msg(stamp, joint, record)
        assert data == wire(msg)
        assert data == normalized(serialize_message(msg), PLANS[ControllerState])
        rec = StepRecord(*record)
        assert codec.encode(stamp, rec) == data and codec.encode(stamp, tuple(record)) == data
        # the node's hot path: the stamp taken from the step's effort command
        assert codec.encode_stamped(cmd_codec.encode(stamp, rec.tau), rec) == data
        back = deserialize_message(data, ControllerState)
        assert back.header.stamp == time_msg(stamp) and back.header.frame_id == ''
        assert back.joint == joint
        assert bits([getattr(back, f) for f in CONTROLLER_STATE_FIELDS]) == bits(record)
        view = decode_controller_state(data)
        assert view.stamp_ns == stamp and view.frame_id == '' and view.joint == joint
        assert bits(view.values) == bits(record)
        raw_view = decode_controller_state(serialize_message(msg))  # junk in the padding
        assert raw_view[:3] == view[:3] and bits(raw_view.values) == bits(view.values)


def test_controller_state_fields_are_the_step_record():
    assert CONTROLLER_STATE_FIELDS == tuple(f.lower() for f in FIELDS)
    assert list(ControllerState.get_fields_and_field_types())[2:] == list(CONTROLLER_STATE_FIELDS)


def test_decode_controller_state_with_a_frame_id():
    msg = controller_state_msg(5, 'left_hip_fe', range(11))
    msg.header.frame_id = 'pelvis'
    view = decode_controller_state(wire(msg))
    assert view == (5, 'pelvis', 'left_hip_fe', tuple(float(v) for v in range(11)))


def test_controller_state_bad_values():
    codec = ControllerStateCodec('j')
    with pytest.raises(ValueError, match=r'values\[2\] = None is not a float'):
        codec.encode(1, [1.0, 2.0, None] + [0.0] * 8)
    with pytest.raises(ValueError, match='values has 3 values, expected 11'):
        codec.encode(1, [1.0] * 3)
    with pytest.raises(ValueError, match='outside the int32 seconds'):
        codec.encode(STAMP_MAX + 1, [1.0] * 11)
    with pytest.raises(ValueError, match='not an integer'):
        codec.encode('x', [1.0] * 11)
    with pytest.raises(ValueError, match='has 12 values'):
        codec.encode_stamped(EffortCommandCodec('j').encode(1, 0.0), [1.0] * 12)
    with pytest.raises(ValueError, match='stamped is a str'):
        codec.encode_stamped('abc', [1.0] * 11)
    with pytest.raises(ValueError, match='NUL'):
        ControllerStateCodec('a\x00')
    assert repr(codec) == "ControllerStateCodec('j')"


# ------------------------------------------------------------------------------------------
# Float64MultiArray (controller_state of bags written before exo_msgs)


def controller_state_codec():
    return Float64MultiArrayCodec(CONTROLLER_STATE_LABEL, len(FIELDS), len(FIELDS))


def test_old_controller_state_encode_is_the_wire_bytes():
    codec = controller_state_codec()
    rng = random.Random(4)
    for _ in range(300):
        record = [random_double(rng) for _ in FIELDS]
        data = codec.encode(record)
        assert data == wire(float64_multi_array_state_msg(record))
        rec = StepRecord(*record)
        assert codec.encode(rec) == data
        assert codec.encode(tuple(record)) == data
        back = deserialize_message(data, Float64MultiArray)
        assert [(d.label, d.size, d.stride) for d in back.layout.dim] == [
            (CONTROLLER_STATE_LABEL, 11, 11)]
        assert back.layout.data_offset == 0 and bits(list(back.data)) == bits(record)
        view = decode_float64_multi_array(data)
        assert view.dim == ((CONTROLLER_STATE_LABEL, 11, 11),) and view.data_offset == 0
        assert bits(view.data) == bits(record)
        raw_view = decode_float64_multi_array(
            serialize_message(float64_multi_array_state_msg(record)))
        assert raw_view == view or bits(raw_view.data) == bits(view.data)


@pytest.mark.parametrize('label', ['', 'a', 'ab', 'abc', 'abcd', 'abcde', 'x' * 37])
@pytest.mark.parametrize('count', [0, 1, 2, 11, 30])
def test_float64_multi_array_other_labels_and_lengths(label, count):
    codec = Float64MultiArrayCodec(label, 11, 3)
    rng = random.Random(count)
    for _ in range(20):
        values = [random_double(rng) for _ in range(count)]
        msg = Float64MultiArray(data=values)
        msg.layout.dim = [MultiArrayDimension(label=label, size=11, stride=3)]
        data = codec.encode(values)
        assert data == wire(msg)
        view = decode_float64_multi_array(data)
        assert view.dim == ((label, 11, 3),) and bits(view.data) == bits(values)
        assert decode_float64_multi_array(serialize_message(msg)).dim == view.dim


def test_decode_float64_multi_array_general_layout():
    msg = Float64MultiArray(data=[1.0, 2.0, 3.0])
    msg.layout.dim = [MultiArrayDimension(label='rows', size=3, stride=3),
                      MultiArrayDimension(label='c', size=1, stride=1)]
    msg.layout.data_offset = 7
    view = decode_float64_multi_array(wire(msg))
    assert view.dim == (('rows', 3, 3), ('c', 1, 1))
    assert view.data_offset == 7 and view.data == (1.0, 2.0, 3.0)
    empty = Float64MultiArray()
    assert decode_float64_multi_array(wire(empty)) == ((), 0, ())


# ------------------------------------------------------------------------------------------
# Clock


def test_clock_encode_is_the_wire_bytes():
    rng = random.Random(6)
    for stamp in EDGE_STAMPS + [random_stamp(rng) for _ in range(500)]:
        data = encode_clock(stamp)
        assert data == wire(clock_msg(stamp))
        assert decode_clock(data) == stamp
        assert decode_clock(serialize_message(clock_msg(stamp))) == stamp
        assert deserialize_message(data, Clock).clock == time_msg(stamp)
    assert encode_clock(2.5e9) == wire(clock_msg(2.5e9))


# ------------------------------------------------------------------------------------------
# JointTrajectory (decode only: the /gait/reference chunks)


def trajectory(rng: random.Random, names, points, frame_id=''):
    msg = JointTrajectory()
    msg.header.stamp = time_msg(random_stamp(rng))
    msg.header.frame_id = frame_id
    msg.joint_names = list(names)
    for i in range(points):
        pt = JointTrajectoryPoint()
        width = len(names) if rng.random() < 0.7 else rng.randint(0, 4)
        pt.positions = [random_double(rng) for _ in range(width)]
        pt.velocities = [random_double(rng) for _ in range(width if rng.random() < 0.8 else 0)]
        pt.accelerations = [random_double(rng) for _ in range(rng.choice((0, 1, width)))]
        pt.effort = [random_double(rng) for _ in range(rng.choice((0, 0, 3)))]
        pt.time_from_start.sec = rng.randint(-2 ** 31, 2 ** 31 - 1) if rng.random() < 0.2 \
            else i // 1000
        pt.time_from_start.nanosec = rng.randint(0, NS - 1)
        msg.points.append(pt)
    return msg


def assert_trajectory_view(view, msg):
    assert view.stamp_ns == msg.header.stamp.sec * NS + msg.header.stamp.nanosec
    assert view.frame_id == msg.header.frame_id
    assert view.joint_names == tuple(msg.joint_names)
    assert len(view.points) == len(msg.points)
    for got, pt in zip(view.points, msg.points):
        for field in ('positions', 'velocities', 'accelerations', 'effort'):
            assert isinstance(getattr(got, field), tuple)
            assert bits(getattr(got, field)) == bits(list(getattr(pt, field))), field
        assert got.time_from_start_ns == \
            pt.time_from_start.sec * NS + pt.time_from_start.nanosec


@pytest.mark.parametrize('names', sorted(NAME_SETS))
def test_decode_joint_trajectory_of_wire_and_rclpy_bytes(names):
    rng = random.Random(names)
    for points in (0, 1, 2, 20, 37):
        for frame_id in ('', 'a', 'dh_base'):
            msg = trajectory(rng, NAME_SETS[names], points, frame_id)
            assert_trajectory_view(decode_joint_trajectory(wire(msg)), msg)
            raw = serialize_message(msg)
            assert_trajectory_view(decode_joint_trajectory(raw), msg)
            assert_trajectory_view(decode_joint_trajectory(bytearray(raw) + b'junk'), msg)


def test_decode_joint_trajectory_of_a_gait_chunk():
    from exo_gait.chunks import Chunk
    from exo_gait.messages import chunk_to_msg
    rows = tuple(tuple(0.1 * i + 0.01 * j for j in range(10)) for i in range(20))
    chunk = Chunk(1_234_000_000, 1_000_000, tuple(ACTUATED_JOINTS), rows, rows[::-1], rows)
    view = decode_joint_trajectory(wire(chunk_to_msg(chunk)))
    assert view.stamp_ns == chunk.start_ns and view.joint_names == chunk.joint_names
    assert tuple(p.positions for p in view.points) == rows
    assert tuple(p.velocities for p in view.points) == rows[::-1]
    assert [p.time_from_start_ns for p in view.points] == [i * 1_000_000 for i in range(20)]
    assert all(p.effort == () for p in view.points)


@pytest.mark.parametrize('names', sorted(NAME_SETS))
def test_joint_trajectory_encode_is_the_wire_bytes_of_a_chunk(names):
    from exo_gait.chunks import Chunk
    from exo_gait.messages import chunk_to_msg
    rng = random.Random(names)
    joints = NAME_SETS[names]
    for points, step in ((1, 1_000_000), (20, 1_000_000), (3, 1_500_000_000)):
        rows = [tuple(rng.uniform(-3, 3) for _ in joints) for _ in range(3 * points)]
        pos, vel, acc = rows[:points], rows[points:2 * points], rows[2 * points:]
        for stamp in (0, 1_234_000_000, -5, (2 ** 31 - 1) * NS):
            chunk = Chunk(stamp, step, tuple(joints), tuple(pos), tuple(vel), tuple(acc))
            codec = JointTrajectoryCodec(joints, points, step)
            data = codec.encode(stamp, pos, vel, acc)
            assert data == wire(chunk_to_msg(chunk)), (points, stamp)
            assert deserialize_message(data, JointTrajectory) == chunk_to_msg(chunk)


def test_joint_trajectory_encode_keeps_doubles_and_refuses_bad_rows():
    codec = JointTrajectoryCodec(['a', 'b'], 2, 1_000_000)
    odd = [(-0.0, float('inf')), (float('nan'), 5e-324)]
    view = decode_joint_trajectory(codec.encode(7, odd, odd, odd))
    assert bits(view.points[0].positions + view.points[1].positions) == bits(odd[0] + odd[1])
    with pytest.raises(ValueError, match=r'velocities\[1\] has 1 values, expected 2'):
        codec.encode(7, odd, [(1.0, 2.0), (1.0,)], odd)
    with pytest.raises(ValueError, match='expected 2 rows'):
        codec.encode(7, odd[:1], odd, odd)
    with pytest.raises(ValueError, match=r"accelerations\[0\]\[1\] = 'x' is not a float"):
        codec.encode(7, odd, odd, [(1.0, 'x'), (1.0, 2.0)])
    with pytest.raises(ValueError, match='int32 seconds'):
        codec.encode(2 ** 31 * NS, odd, odd, odd)
    for points, step in ((0, 1), (2, -1), (1.5, 1)):
        with pytest.raises(ValueError, match='JointTrajectoryCodec'):
            JointTrajectoryCodec(['a'], points, step)


# ------------------------------------------------------------------------------------------
# malformed input


def all_decoders():
    cached = JointStateDecoder()
    return {'decode_joint_state': decode_joint_state, 'JointStateDecoder': cached.decode,
            'decode_effort_command': decode_effort_command,
            'decode_float64_multi_array': decode_float64_multi_array,
            'decode_controller_state': decode_controller_state,
            'decode_clock': decode_clock, 'decode_joint_trajectory': decode_joint_trajectory}


def wire_examples():
    q = [0.5] * 12
    js = JointStateCodec(ALL_JOINTS).encode(10, q, q, q)
    odd = JointStateCodec(ODD_NAMES, frame_id='abc').encode(-10, [1.0] * 9, [2.0] * 9,
                                                             [3.0] * 9)
    return {
        'decode_joint_state': [js, odd],
        'JointStateDecoder': [js, odd],
        'decode_effort_command': [EffortCommandCodec('left_knee_fe').encode(3, 1.0),
                                  wire(effort_command_msg(3, 'abcde', 1.0))],
        'decode_float64_multi_array': [controller_state_codec().encode([1.0] * 11)],
        'decode_controller_state': [ControllerStateCodec('left_knee_fe').encode(3, [1.0] * 11),
                                    ControllerStateCodec('abcd').encode(-3, [2.0] * 11)],
        'decode_clock': [encode_clock(5)],
        'decode_joint_trajectory': [wire(trajectory(random.Random(7), ['ab', 'cde'], 3, 'f'))],
    }


@pytest.mark.parametrize('decoder', sorted(all_decoders()))
def test_truncated_data_is_a_value_error(decoder):
    decode = all_decoders()[decoder]
    for data in wire_examples()[decoder]:
        decode(data)  # the whole message decodes (and warms the caches)
        for size in range(len(data)):
            with pytest.raises(ValueError) as info:
                decode(data[:size])
            assert '\n' not in str(info.value)


@pytest.mark.parametrize('decoder', sorted(all_decoders()))
def test_corrupted_data_is_a_value_error_or_decodes(decoder):
    decode = all_decoders()[decoder]
    rng = random.Random(decoder)
    for data in wire_examples()[decoder]:
        for _ in range(1500):
            bad = bytearray(data)
            for _ in range(rng.randint(1, 3)):
                bad[rng.randrange(len(bad))] = rng.randrange(256)
            if rng.random() < 0.3:
                del bad[rng.randrange(len(bad)):]
            try:
                decode(bytes(bad))
            except ValueError as e:
                assert str(e) and '\n' not in str(e)


@pytest.mark.parametrize('decoder', sorted(all_decoders()))
def test_wrong_encapsulation_is_a_value_error(decoder):
    decode = all_decoders()[decoder]
    for data in wire_examples()[decoder]:
        decode(data)
        for header in (b'\x00\x00\x00\x00', b'\x00\x07\x00\x00', b'\x01\x01\x00\x00'):
            with pytest.raises(ValueError, match='encapsulation'):
                decode(header + data[4:])


def test_huge_counts_are_value_errors():
    q = [1.0] * 12
    data = bytearray(JointStateCodec(ALL_JOINTS).encode(10, q, q, q))
    names_count_at = 12 + 4 + 8  # after 'pelvis\0' and its padding
    assert data[names_count_at:names_count_at + 4] == struct.pack('<I', 12)
    data[names_count_at:names_count_at + 4] = struct.pack('<I', 2 ** 32 - 1)
    with pytest.raises(ValueError, match='name count 4294967295 is beyond the data'):
        decode_joint_state(bytes(data))
    record = bytearray(controller_state_codec().encode([1.0] * 11))
    at = len(record) - 88 - 8  # the count, then 4 bytes of padding before the doubles
    assert record[at:at + 8] == struct.pack('<II', 11, 0)
    record[at:at + 4] = struct.pack('<I', 10 ** 6)
    with pytest.raises(ValueError, match='data count 1000000 is beyond the data'):
        decode_float64_multi_array(bytes(record))


def test_strings_without_nul_or_utf8_are_value_errors():
    data = bytearray(JointStateCodec(['abc']).encode(1, [1.0], [1.0], [1.0]))
    at = data.index(b'abc\x00')
    data[at + 3] = ord('d')
    with pytest.raises(ValueError, match=r'name\[0\] does not end with a NUL'):
        decode_joint_state(bytes(data))
    data[at:at + 4] = b'\xff\xfe\x00\x00'
    with pytest.raises(ValueError, match=r'name\[0\] is not UTF-8'):
        decode_joint_state(bytes(data))
    data[at - 4:at] = b'\x00\x00\x00\x00'
    with pytest.raises(ValueError, match='length 0'):
        decode_joint_state(bytes(data))


def test_decoders_reject_what_is_not_bytes():
    for decode in all_decoders().values():
        with pytest.raises(TypeError):
            decode('not bytes')


# ------------------------------------------------------------------------------------------
# encoder errors


# ------------------------------------------------------------------------------------------
# JointState of efforts only (/wearer/torque)


@pytest.mark.parametrize('frame_id', [JOINT_STATES_FRAME, '', 'ab', 'abcd', 'world_frame'])
@pytest.mark.parametrize('names', sorted(NAME_SETS))
def test_joint_effort_encode_is_the_wire_bytes(names, frame_id):
    names = NAME_SETS[names]
    codec = JointEffortCodec(names, frame_id=frame_id)
    for stamp, _, _, tau in samples(hash((len(names), frame_id, 'effort')) & 0xffff, 100,
                                    len(names)):
        assert codec.encode(stamp, tau) == wire(joint_state(stamp, names, (), (), tau, frame_id))


def test_joint_effort_encode_deserializes_in_rclpy_with_empty_position_and_velocity():
    names = ('left_hip_fe', 'left_knee_fe', 'left_ankle_fe')
    codec = JointEffortCodec(names)
    assert codec.frame_id == JOINT_STATES_FRAME
    for stamp, _, _, tau in samples(11, 40, 3):
        msg = deserialize_message(codec.encode(stamp, tau), JointState)
        assert_msg_fields(msg, stamp, JOINT_STATES_FRAME, names, [], [], tau)
    for stamp in EDGE_STAMPS:
        assert decode_joint_state(codec.encode(stamp, [1.0, 2.0, 3.0])).stamp_ns == stamp
    q = np.array([0.5, -1.0, 2.0])
    assert codec.encode(7, q) == codec.encode(7, tuple(q)) == codec.encode(np.int64(7), [0.5, -1, 2])


def test_joint_effort_encode_bad_input():
    codec = JointEffortCodec(['a', 'b'])
    with pytest.raises(ValueError, match='effort has 1 values, expected 2'):
        codec.encode(1, [1.0])
    with pytest.raises(ValueError, match=r'effort\[1\] = None is not a float'):
        codec.encode(1, [1.0, None])
    for stamp in (STAMP_MAX + 1, STAMP_MIN - 1, math.nan):
        with pytest.raises(ValueError, match='stamp'):
            codec.encode(stamp, [1.0, 2.0])
    with pytest.raises(ValueError, match='NUL'):
        JointEffortCodec(['a\x00b'])
    assert repr(codec) == "JointEffortCodec(['a', 'b'], frame_id='pelvis')"


def test_joint_state_encode_wrong_lengths():
    codec = JointStateCodec(ALL_JOINTS)
    q = [0.0] * 12
    for args, field in (((q[:-1], q, q), 'position'), ((q, q + [1.0], q), 'velocity'),
                        ((q, q, q[:3]), 'effort'), ((q + [0.0], q[:-1], q), 'position')):
        with pytest.raises(ValueError, match=f'{field} has .* values, expected 12'):
            codec.encode(1, *args)
    with pytest.raises(ValueError, match=r'velocity\[3\] = None is not a float'):
        codec.encode(1, q, q[:3] + [None] + q[4:], q)
    with pytest.raises(ValueError, match=r'effort\[0\] = .* is not a float'):
        codec.encode(1, q, q, ['x'] + q[1:])


@pytest.mark.parametrize('stamp', [STAMP_MAX + 1, STAMP_MIN - 1, 10 ** 30, math.inf, math.nan])
def test_stamps_out_of_range_are_value_errors(stamp):
    q = [0.0]
    with pytest.raises(ValueError, match='stamp'):
        JointStateCodec(['a']).encode(stamp, q, q, q)
    with pytest.raises(ValueError, match='stamp'):
        EffortCommandCodec('a').encode(stamp, 1.0)
    with pytest.raises(ValueError, match='stamp'):
        encode_clock(stamp)


def test_effort_and_multi_array_bad_values():
    with pytest.raises(ValueError, match='not a float'):
        EffortCommandCodec('a').encode(1, 'x')
    codec = controller_state_codec()
    with pytest.raises(ValueError, match=r'values\[2\] = None is not a float'):
        codec.encode([1.0, 2.0, None] + [0.0] * 8)
    with pytest.raises(TypeError):
        codec.encode(3.0)
    with pytest.raises(ValueError, match='values is a generator, not a sequence'):
        codec.encode(float(v) for v in range(3))


def test_bad_names_are_value_errors():
    with pytest.raises(ValueError, match='NUL'):
        JointStateCodec(['a\x00b'])
    with pytest.raises(ValueError, match='expected a str'):
        JointStateCodec(['a', 3])
    with pytest.raises(ValueError, match='NUL'):
        EffortCommandCodec('x\x00')
    with pytest.raises(ValueError, match='uint32'):
        Float64MultiArrayCodec('a', -1, 1)


def test_reprs():
    assert repr(JointStateCodec(['a'], frame_id='f')) == "JointStateCodec(['a'], frame_id='f')"
    assert repr(EffortCommandCodec('k')) == "EffortCommandCodec('k')"
    assert repr(Float64MultiArrayCodec('l', 2, 3)) == "Float64MultiArrayCodec('l', 2, 3)"


# ------------------------------------------------------------------------------------------
# the module stays ROS-free


def test_module_imports_no_ros():
    code = ('import sys, exo_graph.codecs\n'
            'ros = [m for m in sys.modules if m.split(".")[0] in {"rclpy", "sensor_msgs", '
            '"std_msgs", "rosgraph_msgs", "builtin_interfaces", "rosidl_parser", "numpy"}]\n'
            'assert not ros, ros\n')
    subprocess.run([sys.executable, '-c', code], check=True, env=dict(os.environ))


def test_numpy_testing_agrees_on_a_decoded_array():
    q = np.linspace(0.0, 1.0, 12)
    data = JointStateCodec(ALL_JOINTS).encode(0, q, -q, 2 * q)
    view = JointStateDecoder().decode(data)
    npt.assert_array_equal(view.position, q)
    npt.assert_array_equal(view.velocity, -q)
    npt.assert_array_equal(view.effort, 2 * q)
