"""
The gait layer's messages.

* /gait/reference chunks as ``trajectory_msgs/msg/JointTrajectory`` (both directions):
  ``header.stamp`` = the chunk's first sim-time stamp; point ``i`` has
  ``time_from_start = i * step``; positions, velocities and accelerations for the 10 actuated
  joints in ``joint_names`` order.
* /gait/mode as ``exo_msgs/msg/GaitMode`` (:func:`gait_mode_msg`): the mode, when it was seen,
  and the scheduled switch's Ts and Ts + T0 (NaN before a switch is scheduled).
"""

from __future__ import annotations

import math
from typing import Optional

from builtin_interfaces.msg import Duration
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from exo_gait.chunks import Chunk
from exo_graph.codecs import decode_joint_trajectory
from exo_graph.contract import STEP_NS
from exo_graph.stamps import stamp_ns_of, time_msg
from exo_msgs.msg import GaitMode


def gait_mode_msg(stamp_ns: int, mode: str, switch=None) -> GaitMode:
    """
    Build the /gait/mode message of ``mode`` seen at sim time ``stamp_ns``.

    ``switch`` is the scheduled :class:`exo_gait.gait.ModeSwitch` (its ``switch_time`` Ts and
    ``end_time`` Ts + T0, s), or None before one is (both times NaN).
    """
    ts: Optional[float] = None if switch is None else float(switch.switch_time)
    return GaitMode(stamp=time_msg(stamp_ns), mode=mode,
                    switch_time=math.nan if ts is None else ts,
                    transient_end=math.nan if switch is None else float(switch.end_time))


def _duration(ns: int) -> Duration:
    sec, nanosec = divmod(int(ns), 1_000_000_000)
    return Duration(sec=sec, nanosec=nanosec)


def chunk_to_msg(chunk: Chunk) -> JointTrajectory:
    """Build the JointTrajectory of a chunk."""
    msg = JointTrajectory()
    msg.header.stamp = time_msg(chunk.start_ns)
    msg.joint_names = list(chunk.joint_names)
    points = []
    for i, (p, v, a) in enumerate(zip(chunk.positions, chunk.velocities, chunk.accelerations)):
        pt = JointTrajectoryPoint()
        pt.positions = list(p)
        pt.velocities = list(v)
        pt.accelerations = list(a)
        pt.time_from_start = _duration(i * chunk.step_ns)
        points.append(pt)
    msg.points = points
    return msg


def msg_to_chunk(msg: JointTrajectory) -> Chunk:
    """Read the chunk of a JointTrajectory (ValueError if points are not evenly spaced)."""
    points = msg.points
    return _chunk(stamp_ns_of(msg.header.stamp), tuple(msg.joint_names),
                  [pt.time_from_start.sec * 1_000_000_000 + pt.time_from_start.nanosec
                   for pt in points],
                  tuple(tuple(pt.positions) for pt in points),
                  tuple(tuple(pt.velocities) for pt in points),
                  tuple(tuple(pt.accelerations) for pt in points))


def raw_to_chunk(data: bytes) -> Chunk:
    """
    Read the chunk of a serialized JointTrajectory (what a raw subscription takes).

    :func:`exo_graph.codecs.decode_joint_trajectory`, then the checks of :func:`msg_to_chunk`
    (ValueError for data that does not decode, and for points not evenly spaced).
    """
    view = decode_joint_trajectory(data)
    points = view.points
    return _chunk(view.stamp_ns, view.joint_names, [pt.time_from_start_ns for pt in points],
                  tuple(pt.positions for pt in points), tuple(pt.velocities for pt in points),
                  tuple(pt.accelerations for pt in points))


def _chunk(start_ns: int, joint_names, offsets, positions, velocities, accelerations) -> Chunk:
    if len(offsets) == 0:
        raise ValueError('reference chunk has no points')
    if offsets[0] != 0:
        raise ValueError('reference chunk: first point must have time_from_start 0')
    step = offsets[1] - offsets[0] if len(offsets) > 1 else STEP_NS
    if any(off != i * step for i, off in enumerate(offsets)):
        raise ValueError('reference chunk: points are not evenly spaced')
    return Chunk(start_ns, step, joint_names, positions, velocities, accelerations)
