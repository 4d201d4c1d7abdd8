"""The /gait/reference chunks as JointTrajectory: built, read back, and read raw (exo_gait.messages)."""

import pytest

pytest.importorskip('rclpy')
from rclpy.serialization import serialize_message  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from exo_description.model import ACTUATED_JOINTS  # noqa: E402
from exo_gait.chunks import Chunk, chunk_from_reference  # noqa: E402
from exo_gait.gait import BaseGait, GaitReference, ModeSwitch  # noqa: E402
from exo_gait.messages import chunk_to_msg, msg_to_chunk, raw_to_chunk  # noqa: E402


def gait_chunk(start_ns=40_000_000, count=20):
    reference = GaitReference(BaseGait()).with_switch(ModeSwitch(switch_time=0.05))
    return chunk_from_reference(reference, start_ns, 1_000_000, count, ACTUATED_JOINTS)


@pytest.mark.parametrize('count', [1, 2, 20])
def test_raw_and_message_round_trips_give_the_chunk_bit_for_bit(count):
    chunk = gait_chunk(count=count)
    msg = chunk_to_msg(chunk)
    assert msg_to_chunk(msg) == chunk
    assert raw_to_chunk(serialize_message(msg)) == chunk


def test_a_chunk_of_another_step_and_negative_start():
    rows = ((1.0, 2.0),) * 3
    chunk = Chunk(-5_000_000, 2_500_000, ('a', 'b'), rows, rows, rows)
    assert raw_to_chunk(serialize_message(chunk_to_msg(chunk))) == chunk


def bad_messages():
    chunk = gait_chunk(count=3)
    empty = chunk_to_msg(chunk)
    empty.points = []
    late = chunk_to_msg(chunk)
    late.points[0].time_from_start.nanosec = 5
    uneven = chunk_to_msg(chunk)
    uneven.points[2].time_from_start.nanosec = 2_500_000
    narrow = chunk_to_msg(chunk)
    narrow.points[1].velocities = [0.0]
    return {'reference chunk has no points': empty,
            'first point must have time_from_start 0': late,
            'points are not evenly spaced': uneven,
            'a point has 1 values for 10 joints': narrow}


@pytest.mark.parametrize('reason', sorted(bad_messages()))
def test_raw_and_message_readers_refuse_the_same_chunks(reason):
    msg = bad_messages()[reason]
    with pytest.raises(ValueError, match=reason):
        msg_to_chunk(msg)
    with pytest.raises(ValueError, match=reason):
        raw_to_chunk(serialize_message(msg))


def test_raw_reader_refuses_data_that_does_not_decode():
    data = serialize_message(chunk_to_msg(gait_chunk(count=2)))
    with pytest.raises(ValueError, match='JointTrajectory: data ends inside'):
        raw_to_chunk(data[:len(data) // 2])
    with pytest.raises(ValueError, match='encapsulation'):
        raw_to_chunk(b'\x01\x00\x00\x00' + data[4:])
    assert msg_to_chunk(JointTrajectory(points=chunk_to_msg(gait_chunk(count=2)).points,
                                        joint_names=list(ACTUATED_JOINTS))).start_ns == 0
