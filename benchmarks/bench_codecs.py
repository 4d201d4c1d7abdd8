#!/usr/bin/env python3
"""Encoding and decoding the graph's hot messages: exo_graph.codecs against rclpy, same run.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_codecs.py [--repeats 7] [--seconds 0.2] [--json F]

Per message of one lockstep step (``/clock``, ``/joint_states`` with the 12 joints, one
``/<joint>/effort_command`` and one ``/<joint>/controller_state`` of the 10 actuated joints, and
``/wearer/torque`` of a scenario with a wearer: 6 joints, efforts only,
:class:`exo_graph.codecs.JointEffortCodec`):

* ``encode/codecs``: the precompiled codec (:class:`exo_graph.codecs.JointStateCodec`
  ``.encode`` etc.), from the stamp and the values to the wire bytes;
* ``encode/rclpy``: the project's message builder (``exo_sim.messages.joint_state_msg``,
  ``exo_control.messages.effort_command_msg`` ...) plus ``rclpy.serialization.serialize_message``
  (what a node's ``publish`` does before the RMW), and ``serialize/rclpy``: the serialization
  of an already built message alone;
* ``decode/codecs`` (for JointState: ``JointStateDecoder.decode`` on a cache hit, and
  ``decode_joint_state``, the full decode) against ``decode/rclpy``:
  ``rclpy.serialization.deserialize_message`` of the same wire bytes.

Before timing, every codec's bytes are checked against ``exo_bag.cdr.normalized`` of rclpy's.
Figures: the median over ``--repeats`` rounds of microseconds per call (each round runs a call
for about ``--seconds``), and the ratio rclpy / codecs. Interleaved rounds on a shared machine
are noisy: no thresholds.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time


def per_call_us(fn, seconds: float) -> float:
    """Microseconds per call of ``fn``, timed in a loop of about ``seconds``."""
    n = 1
    while True:  # calibrate: a batch of at least 10 ms
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        dt = time.perf_counter() - t0
        if dt > 0.01:
            break
        n *= 4
    batch = max(1, int(n * seconds / dt))
    t0 = time.perf_counter()
    for _ in range(batch):
        fn()
    return (time.perf_counter() - t0) / batch * 1e6


def cases():
    """Name -> (check, {variant: callable}) of every measured operation."""
    from rclpy.serialization import deserialize_message, serialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    from exo_bag.cdr import cdr_plan, normalized
    from exo_control.laws import FIELDS
    from exo_control.messages import controller_state_msg, effort_command_msg
    from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
    from exo_graph import codecs
    from exo_sim.messages import clock_msg, joint_state_msg

    from exo_msgs.msg import ControllerState
    plans = {cls: cdr_plan(cls) for cls in (JointState, ControllerState, Clock)}

    def wire(msg):
        return normalized(serialize_message(msg), plans[type(msg)])

    stamp = 1_234_567_891_011
    q = tuple(0.1 * i - 0.3 for i in range(len(ALL_JOINTS)))
    qd = tuple(-0.05 * i for i in range(len(ALL_JOINTS)))
    tau = tuple(1.5 * i for i in range(len(ALL_JOINTS)))
    record = tuple(0.01 * i for i in range(len(FIELDS)))
    joint = ACTUATED_JOINTS[3]

    js = codecs.JointStateCodec(ALL_JOINTS)
    js_msg = joint_state_msg(stamp, ALL_JOINTS, q, qd, tau)
    js_bytes = js.encode(stamp, q, qd, tau)
    decoder = codecs.JointStateDecoder()
    decoder.decode(js_bytes)
    ec = codecs.EffortCommandCodec(joint)
    ec_msg = effort_command_msg(stamp, joint, 12.5)
    ec_bytes = ec.encode(stamp, 12.5)
    cs = codecs.ControllerStateCodec(joint)
    cs_msg = controller_state_msg(stamp, joint, record)
    cs_bytes = cs.encode(stamp, record)
    clock_bytes = codecs.encode_clock(stamp)
    clock = clock_msg(stamp)
    wearer = ('left_hip_fe', 'left_knee_fe', 'left_ankle_fe', 'right_hip_fe', 'right_knee_fe',
              'right_ankle_fe')
    wt = codecs.JointEffortCodec(wearer)
    wt_tau = tau[:len(wearer)]
    wt_bytes = wt.encode(stamp, wt_tau)

    checks = {
        'joint_state': js_bytes == wire(js_msg)
        and decoder.decode(js_bytes) == codecs.decode_joint_state(serialize_message(js_msg)),
        'effort_command': ec_bytes == wire(ec_msg)
        and codecs.decode_effort_command(ec_bytes) == (stamp, joint, 12.5),
        'controller_state': cs_bytes == wire(cs_msg)
        and cs.encode_stamped(ec_bytes, record) == cs_bytes
        and tuple(codecs.decode_controller_state(cs_bytes).values) == record,
        'clock': clock_bytes == wire(clock) and codecs.decode_clock(clock_bytes) == stamp,
        'wearer_torque': wt_bytes == wire(joint_state_msg(stamp, wearer, (), (), wt_tau)),
    }
    return checks, {
        'joint_state': {
            'encode/codecs': lambda: js.encode(stamp, q, qd, tau),
            'encode/rclpy': lambda: serialize_message(joint_state_msg(stamp, ALL_JOINTS, q, qd,
                                                                      tau)),
            'serialize/rclpy': lambda: serialize_message(js_msg),
            'decode/codecs': lambda: decoder.decode(js_bytes),
            'decode/codecs_full': lambda: codecs.decode_joint_state(js_bytes),
            'decode/rclpy': lambda: deserialize_message(js_bytes, JointState),
        },
        'effort_command': {
            'encode/codecs': lambda: ec.encode(stamp, 12.5),
            'encode/rclpy': lambda: serialize_message(effort_command_msg(stamp, joint, 12.5)),
            'serialize/rclpy': lambda: serialize_message(ec_msg),
            'decode/codecs': lambda: codecs.decode_effort_command(ec_bytes),
            'decode/rclpy': lambda: deserialize_message(ec_bytes, JointState),
        },
        'controller_state': {
            'encode/codecs': lambda: cs.encode(stamp, record),
            'encode_stamped/codecs': lambda: cs.encode_stamped(ec_bytes, record),
            'encode/rclpy': lambda: serialize_message(controller_state_msg(stamp, joint, record)),
            'serialize/rclpy': lambda: serialize_message(cs_msg),
            'decode/codecs': lambda: codecs.decode_controller_state(cs_bytes),
            'decode/rclpy': lambda: deserialize_message(cs_bytes, ControllerState),
        },
        'wearer_torque': {
            'encode/codecs': lambda: wt.encode(stamp, wt_tau),
            'encode/rclpy': lambda: serialize_message(joint_state_msg(stamp, wearer, (), (),
                                                                      wt_tau)),
            'decode/codecs_full': lambda: codecs.decode_joint_state(wt_bytes),
            'decode/rclpy': lambda: deserialize_message(wt_bytes, JointState),
        },
        'clock': {
            'encode/codecs': lambda: codecs.encode_clock(stamp),
            'encode/rclpy': lambda: serialize_message(clock_msg(stamp)),
            'serialize/rclpy': lambda: serialize_message(clock),
            'decode/codecs': lambda: codecs.decode_clock(clock_bytes),
            'decode/rclpy': lambda: deserialize_message(clock_bytes, Clock),
        },
    }


#: Messages of one lockstep step: the simulator's two and the 10 controllers' two each.
PER_STEP = {'clock': 1, 'joint_state': 1, 'effort_command': 10, 'controller_state': 10}


def main(argv=None) -> int:
    """Measure, print the table, write ``--json``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--seconds', type=float, default=0.2, help='per call and round')
    parser.add_argument('--json', help='write the figures to this file')
    args = parser.parse_args(argv)

    checks, table = cases()
    bad = [name for name, ok in checks.items() if not ok]
    if bad:
        print(f"codec bytes differ from rclpy's: {bad}", file=sys.stderr)
        return 1
    samples = {(m, v): [] for m, variants in table.items() for v in variants}
    for _ in range(args.repeats):  # interleaved rounds: drift hits every variant alike
        for m, variants in table.items():
            for v, fn in variants.items():
                samples[m, v].append(per_call_us(fn, args.seconds))
    us = {key: statistics.median(vals) for key, vals in samples.items()}

    print(f'{"message":<18}{"operation":<20}{"us/call":>9}{"rclpy/codecs":>14}')
    out = {}
    for m, variants in table.items():
        out[m] = {}
        for v in variants:
            kind = v.split('/')[0]
            ref = us.get((m, 'decode/rclpy' if kind == 'decode' else 'encode/rclpy'))
            ratio = f'{ref / us[m, v]:.1f}x' if v.endswith(('/codecs', '_full')) else ''
            print(f'{m:<18}{v:<20}{us[m, v]:>9.2f}{ratio:>14}')
            out[m][v] = us[m, v]
    print()
    for kind in ('encode', 'decode'):
        mine = sum(n * us[m, f'{kind}/codecs'] for m, n in PER_STEP.items())
        theirs = sum(n * us[m, f'{kind}/rclpy'] for m, n in PER_STEP.items())
        print(f'one step ({sum(PER_STEP.values())} messages) {kind}: codecs {mine:.1f} us, '
              f'rclpy {theirs:.1f} us ({theirs / mine:.1f}x)')
        out[f'step_{kind}'] = {'codecs': mine, 'rclpy': theirs}
    if args.json:
        with open(args.json, 'w', encoding='utf-8') as stream:
            json.dump({'repeats': args.repeats, 'us_per_call': out}, stream, indent=2)
    return 0


if __name__ == '__main__':
    sys.exit(main())
