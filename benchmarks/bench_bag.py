#!/usr/bin/env python3
"""Reading and writing MCAP bags: the ``mcap`` library against exo_bag's own code, same run.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_bag.py [--bag RUN.mcap] [--repeats 3] [--json F]

Without ``--bag`` an 8 s experiment bag is made first (``ros2 run exo_control experiment
--duration 8 --out TMP``, which writes ``TMP/run.mcap``). Per repeat, in one interleaved round:

Reading (what ``report`` and ``replay`` do: every message of the bag, in log-time order):

* ``read/exo_bag``: :func:`exo_bag.open_bag` ``.messages()`` (the mcap library for header,
  summary and metadata, :func:`exo_bag.records.chunk_messages` for the chunk contents);
* ``read/mcap``: the library alone, ``make_reader(f, validate_crcs=True).iter_messages()``;
* ``chunks/exo_bag`` vs ``chunks/mcap``: only the chunk decoding, every chunk once
  (``records.chunk_messages`` against ``Chunk.read`` + ``breakup_chunk``);
* ``decode/rclpy`` vs ``decode/mcap_ros2``: deserializing the ``/joint_states`` messages with
  ``rclpy.serialization.deserialize_message`` against mcap-ros2-support's decoder.

Writing (the recorder's path: raw CDR bytes of every message of the bag, zstd chunks of 1 MiB):

* ``write/exo_bag``: :class:`exo_bag.BagWriter` ``.write``;
* ``write/mcap``: ``mcap.writer.Writer.add_message`` (same schemas, channels, chunk size and
  compression).

Reported: medians over the repeats (seconds and microseconds per message) and the ratios
library / own of the same round. Timing is noisy on a shared 2-core machine: no pass/fail
thresholds.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def make_bag(out: Path) -> Path:
    exe = Path(os.environ.get('EXO_ROOT', '.')) / 'ros2_ws/install/exo_control/lib/exo_control/experiment'
    subprocess.run([str(exe), '--duration', '8', '--out', str(out), '--quiet'], check=True,
                   stdout=subprocess.DEVNULL)
    return out / 'run.mcap'


def read_exo_bag(path):
    from exo_bag import open_bag
    n = 0
    with open_bag(path) as reader:
        for _ in reader.messages():
            n += 1
    return n


def read_mcap(path):
    from mcap.reader import make_reader
    n = 0
    with open(path, 'rb') as stream:
        for _ in make_reader(stream, validate_crcs=True).iter_messages(log_time_order=True):
            n += 1
    return n


def _chunk_indexes(path):
    from mcap.reader import make_reader
    with open(path, 'rb') as stream:
        return make_reader(stream).get_summary().chunk_indexes


def chunks_exo_bag(path):
    from exo_bag.records import chunk_messages
    n = 0
    with open(path, 'rb') as stream:
        for index in _chunk_indexes(path):
            stream.seek(index.chunk_start_offset)
            n += len(chunk_messages(stream.read(index.chunk_length)))
    return n


def chunks_mcap(path):
    from mcap.data_stream import ReadDataStream
    from mcap.records import Chunk, Message
    from mcap.stream_reader import breakup_chunk
    n = 0
    with open(path, 'rb') as stream:
        for index in _chunk_indexes(path):
            stream.seek(index.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(stream))
            n += sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True))
    return n


def _joint_states(path):
    from exo_bag import open_bag
    with open_bag(path) as reader:
        return [m.data for m in reader.messages(topics=['/joint_states'])]


def decode_rclpy(datas):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    for data in datas:
        deserialize_message(data, JointState)
    return len(datas)


def decode_mcap_ros2(datas, schema):
    from mcap_ros2.decoder import DecoderFactory
    decoder = DecoderFactory().decoder_for('cdr', schema)
    for data in datas:
        decoder(data)
    return len(datas)


def _contents(path):
    """(topic -> (type, schema encoding, schema data, channel metadata)), [(topic, data, log, pub)]."""
    from mcap.reader import make_reader
    topics, messages = {}, []
    with open(path, 'rb') as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            topics.setdefault(channel.topic, (schema.name, schema.encoding, schema.data,
                                              dict(channel.metadata)))
            messages.append((channel.topic, message.data, message.log_time,
                             message.publish_time))
    return topics, messages


def write_exo_bag(out, topics, messages):
    from exo_bag import BagWriter
    with BagWriter(out, compression='zstd', chunk_size=1024 * 1024) as writer:
        for topic, (type_name, encoding, data, meta) in topics.items():
            writer.add_topic(topic, type_name, qos_yaml=meta.get('offered_qos_profiles'),
                             type_hash=meta.get('topic_type_hash', ''), schema=(encoding, data))
        write = writer.write
        for topic, data, log_time, publish_time in messages:
            write(topic, data, log_time, publish_time)
    return len(messages)


def write_mcap(out, topics, messages):
    from mcap.writer import CompressionType, Writer
    with open(out, 'wb') as stream:
        writer = Writer(stream, chunk_size=1024 * 1024, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='bench')
        ids = {}
        for topic, (type_name, encoding, data, meta) in topics.items():
            schema_id = writer.register_schema(type_name, encoding, data)
            ids[topic] = writer.register_channel(topic, 'cdr', schema_id, meta)
        add = writer.add_message
        for topic, data, log_time, publish_time in messages:
            add(ids[topic], log_time, data, publish_time)
        writer.finish()
    return len(messages)


def timed(fn, *args):
    t0 = time.perf_counter()
    n = fn(*args)
    return time.perf_counter() - t0, n


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--bag', help='an experiment bag (default: make an 8 s one)')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--json', help='write the figures here')
    ns = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        path = Path(ns.bag) if ns.bag else make_bag(tmp / 'exp')
        datas = _joint_states(path)
        topics, messages = _contents(path)
        schema = next(_schema for name, (_t, _e, _schema, _m) in topics.items()
                      if name == '/joint_states')
        from mcap.records import Schema
        js_schema = Schema(id=1, name='sensor_msgs/msg/JointState', encoding='ros2msg',
                           data=schema)
        cases = {
            'read/exo_bag': lambda: timed(read_exo_bag, path),
            'read/mcap': lambda: timed(read_mcap, path),
            'chunks/exo_bag': lambda: timed(chunks_exo_bag, path),
            'chunks/mcap': lambda: timed(chunks_mcap, path),
            'decode/rclpy': lambda: timed(decode_rclpy, datas),
            'decode/mcap_ros2': lambda: timed(decode_mcap_ros2, datas, js_schema),
            'write/exo_bag': lambda: timed(write_exo_bag, tmp / 'w1.mcap', topics, messages),
            'write/mcap': lambda: timed(write_mcap, tmp / 'w2.mcap', topics, messages),
        }
        runs = {key: [] for key in cases}
        for _ in range(ns.repeats):
            for key, case in cases.items():
                for leftover in ('w1.mcap', 'w2.mcap'):
                    (tmp / leftover).unlink(missing_ok=True)
                runs[key].append(case())
    print(f'bag: {path.name if ns.bag else "8 s experiment"}, {len(messages)} messages, '
          f'{len(datas)} /joint_states; {ns.repeats} repeats (medians)')
    summary = {'messages': len(messages), 'cases': {}, 'ratios': {}}
    for key, values in runs.items():
        wall = statistics.median(v[0] for v in values)
        count = values[0][1]
        summary['cases'][key] = {'wall_s': wall, 'us_per_message': wall / count * 1e6,
                                 'messages': count}
        print(f'{key:<18} {wall:8.3f} s  {wall / count * 1e6:7.2f} us/message')
    for what, lib, own in (('read', 'read/mcap', 'read/exo_bag'),
                           ('chunks', 'chunks/mcap', 'chunks/exo_bag'),
                           ('decode', 'decode/mcap_ros2', 'decode/rclpy'),
                           ('write', 'write/mcap', 'write/exo_bag')):
        ratio = statistics.median(a[0] / b[0] for a, b in zip(runs[lib], runs[own]))
        summary['ratios'][what] = ratio
        print(f'{what:<18} {lib} / {own} = {ratio:.2f}x (same round, median)')
    if ns.json:
        Path(ns.json).write_text(json.dumps(summary, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
