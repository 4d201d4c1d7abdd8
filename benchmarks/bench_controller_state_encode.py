#!/usr/bin/env python3
"""The controller node's per-step controller_state encode: before and after exo_msgs.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_controller_state_encode.py [--repeats 7] [--number 200000]

What ``ControllerNode.flush_state`` does per step, timed with ``timeit`` on the same
:class:`exo_control.laws.StepRecord`:

* ``before``: ``Float64MultiArrayCodec(CONTROLLER_STATE_LABEL, 11, 11).encode(rec)``, the
  std_msgs/msg/Float64MultiArray of the old contract (one pack of the label run and 11 doubles);
* ``after``: ``ControllerStateCodec(joint).encode_stamped(cmd, rec)``, what the node does now:
  the exo_msgs/msg/ControllerState with the encapsulation header and stamp taken from the
  step's effort command bytes ``cmd`` (one pack of 12 + joint-run bytes and 11 doubles);
  and, for comparison, ``.encode(stamp, rec)`` (the stamp split with ``divmod`` first).

Both are checked first against rclpy's ``serialize_message`` (normalized as a subscriber gets
it). Figures: the best and the median of ``--repeats`` rounds, microseconds per encode. A
loaded machine makes them noisy; compare figures of the same run only.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import timeit


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--number', type=int, default=200_000)
    args = parser.parse_args(argv)

    from rclpy.serialization import serialize_message
    from exo_msgs.msg import ControllerState
    from std_msgs.msg import Float64MultiArray

    from exo_bag.cdr import cdr_plan, normalized
    from exo_control.laws import FIELDS, StepRecord
    from exo_control.messages import (CONTROLLER_STATE_LABEL, controller_state_msg,
                                      float64_multi_array_state_msg)
    from exo_graph.codecs import ControllerStateCodec, EffortCommandCodec, Float64MultiArrayCodec

    joint, stamp = 'left_knee_fe', 1_234_567_000_000
    rec = StepRecord(*(0.1 * (i + 1) for i in range(len(FIELDS))))
    before = Float64MultiArrayCodec(CONTROLLER_STATE_LABEL, len(FIELDS), len(FIELDS))
    after = ControllerStateCodec(joint)
    assert before.encode(rec) == normalized(serialize_message(float64_multi_array_state_msg(rec)),
                                            cdr_plan(Float64MultiArray))
    cmd = EffortCommandCodec(joint).encode(stamp, rec.tau)
    assert after.encode(stamp, rec) == normalized(
        serialize_message(controller_state_msg(stamp, joint, rec)), cdr_plan(ControllerState))
    assert after.encode_stamped(cmd, rec) == after.encode(stamp, rec)

    variants = {'before: Float64MultiArray': lambda: before.encode(rec),
                'after: encode_stamped (node)': lambda: after.encode_stamped(cmd, rec),
                'after: encode(stamp)': lambda: after.encode(stamp, rec)}
    times = {name: [] for name in variants}
    for _ in range(args.repeats):  # interleaved rounds: the machine's load hits all alike
        for name, fn in variants.items():
            times[name].append(timeit.timeit(fn, number=args.number) / args.number * 1e6)
    print(f'controller_state encode, us per call ({args.repeats} x {args.number} calls)')
    for name, ts in times.items():
        print(f'  {name:30s} best {min(ts):.3f}  median {statistics.median(ts):.3f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
