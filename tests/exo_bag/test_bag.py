"""exo_bag: rosbag2-compatible MCAP writing, reading, recovery, QoS YAML, definitions.

Files written by BagWriter are decoded by independent readers: mcap (+ mcap-ros2-support) and
the pure-Python rosbags library.
"""

import os
import struct
import time
from pathlib import Path

import pytest
import yaml

import exo_bag as bag
from exo_bag import cdr
from exo_bag import (BagError, BagWriter, message_definition, open_bag, qos_from_yaml,
                             qos_profiles_yaml, recover)

rclpy = pytest.importorskip('rclpy')
from builtin_interfaces.msg import Time  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy)
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import Imu, JointState  # noqa: E402
from std_msgs.msg import Empty, String  # noqa: E402

SEP = '=' * 80 + '\n'
JS_QOS = QoSProfile(depth=7, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _share_text(pkg, name):
    from exo_bag.interfaces import share_dir
    with open(os.path.join(share_dir(pkg), 'msg', name + '.msg'), encoding='utf-8') as stream:
        return stream.read()


def _joint_state(i):
    msg = JointState()
    msg.header.stamp = Time(sec=i // 1000, nanosec=(i % 1000) * 1_000_000)
    msg.header.frame_id = 'base'
    msg.name = ['left_hip_aa', 'left_knee_fe']
    msg.position = [0.001 * i, -0.002 * i]
    msg.velocity = [float(i), 2.0]
    return msg


def _wire(msg):
    """The bytes DDS would carry for ``msg`` (exact length, zero padding)."""
    return cdr.normalized(serialize_message(msg), cdr.cdr_plan(type(msg)))


def _write_sample(path, n=300, **kwargs):
    """Three topics, n messages each (the /clock one starts later); returns expectations."""
    expected = []
    with BagWriter(path, chunk_size=2048, **kwargs) as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState',
                         qos_yaml=qos_profiles_yaml([JS_QOS]))
        for i in range(n):
            t = 1_700_000_000_000_000_000 + i * 1_000_000
            js = _joint_state(i)
            writer.write_message('/joint_states', js, t + 10, t)
            expected.append(('/joint_states', t + 10, t, _wire(js)))
            text = String(data=f'step {i}')
            writer.write_message('/chatter', text, t + 20)
            expected.append(('/chatter', t + 20, t + 20, _wire(text)))
            if i >= n // 2:  # a topic that appears while recording
                clock = Clock(clock=Time(sec=i, nanosec=5))
                writer.write_message('/clock', clock, t + 30, t + 1)
                expected.append(('/clock', t + 30, t + 1, _wire(clock)))
        counts = writer.message_counts
    return expected, counts


# -------------------------------------------------------------------------------------------
# message definitions (rosbag2 LocalMessageDefinitionSource algorithm)
# -------------------------------------------------------------------------------------------

def test_joint_state_definition_is_rosbag2_text():
    expected = (_share_text('sensor_msgs', 'JointState') + '\n' + SEP + 'MSG: std_msgs/Header\n'
                + _share_text('std_msgs', 'Header') + '\n' + SEP + 'MSG: builtin_interfaces/Time\n'
                + _share_text('builtin_interfaces', 'Time'))
    assert message_definition('sensor_msgs/msg/JointState') == expected
    assert message_definition('sensor_msgs/JointState') == expected


def test_definition_lists_each_dependency_once_in_rosbag2_order():
    text = message_definition('sensor_msgs/msg/Imu')  # Vector3 is used twice by Imu
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert headers == ['MSG: geometry_msgs/Quaternion', 'MSG: geometry_msgs/Vector3',
                       'MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']
    assert text.count(SEP) == 4
    assert message_definition('std_msgs/msg/String') == _share_text('std_msgs', 'String')


def test_definition_names_types_as_their_fields_do_with_same_package_names_resolved():
    # JointTrajectory names JointTrajectoryPoint without its package; Duration and Time come in
    # through different fields, each once. Never MSG: pkg/msg/Name: Lichtblick's parser (the live
    # bridge serves these texts too) rejects that form
    text = message_definition('trajectory_msgs/msg/JointTrajectory')
    headers = [line for line in text.splitlines() if line.startswith('MSG: ')]
    assert headers == ['MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                       'MSG: trajectory_msgs/JointTrajectoryPoint',
                       'MSG: builtin_interfaces/Duration']
    assert all('/msg/' not in line for line in headers)


def test_definition_parses_with_rosbags():
    from rosbags.typesys import get_types_from_msg
    for type_name in ('sensor_msgs/msg/JointState', 'sensor_msgs/msg/Imu',
                      'rosgraph_msgs/msg/Clock', 'rcl_interfaces/msg/Log',
                      'geometry_msgs/msg/WrenchStamped'):
        types = get_types_from_msg(message_definition(type_name), type_name)
        assert type_name in types


def test_definition_of_unknown_type_is_a_bag_error():
    with pytest.raises(BagError, match='no_such_pkg/msg/Nope'):
        message_definition('no_such_pkg/msg/Nope')
    with pytest.raises(BagError, match='not a ROS interface type'):
        message_definition('JointState')


def test_type_hash_from_type_description():
    value = bag.type_hash('sensor_msgs/msg/JointState')
    assert value.startswith('RIHS01_') and len(value) == 7 + 64


# -------------------------------------------------------------------------------------------
# QoS YAML
# -------------------------------------------------------------------------------------------

def test_qos_yaml_is_rosbag2_version_9_text():
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE,
                         deadline=Duration(seconds=1, nanoseconds=5),
                         lifespan=Duration(nanoseconds=2 ** 63 - 1),
                         liveliness=LivelinessPolicy.AUTOMATIC,
                         liveliness_lease_duration=Duration(nanoseconds=2 ** 63 - 1))
    assert qos_profiles_yaml([profile]) == (
        '- history: keep_last\n  depth: 10\n  reliability: best_effort\n  durability: volatile\n'
        '  deadline:\n    sec: 1\n    nsec: 5\n'
        '  lifespan:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  liveliness: automatic\n'
        '  liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n'
        '  avoid_ros_namespace_conventions: false')
    assert qos_profiles_yaml([]) == '[]'
    unknown = QoSProfile(history=HistoryPolicy.UNKNOWN, depth=0)
    assert qos_profiles_yaml([unknown]).startswith('- history: unknown\n  depth: 0\n')


def test_qos_yaml_round_trip_and_version_8_integers():
    profiles = [JS_QOS, QoSProfile(depth=3, reliability=ReliabilityPolicy.BEST_EFFORT)]
    back = qos_from_yaml(qos_profiles_yaml(profiles))
    assert [(p.history, p.depth, p.reliability, p.durability) for p in back] == \
        [(p.history, p.depth, p.reliability, p.durability) for p in profiles]
    v8 = ('- history: 1\n  depth: 4\n  reliability: 2\n  durability: 1\n'
          '  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n'
          '  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n'
          '  liveliness_lease_duration:\n    sec: 0\n    nsec: 0\n'
          '  avoid_ros_namespace_conventions: false')
    (old,) = qos_from_yaml(v8)
    assert (old.depth, old.reliability, old.durability) == \
        (4, ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.TRANSIENT_LOCAL)
    assert old.deadline.nanoseconds == 2 ** 63 - 1  # Foxy's Fast DDS "infinite"
    assert qos_from_yaml('') == [] and qos_from_yaml('[]') == []
    with pytest.raises(BagError, match='offered_qos_profiles'):
        qos_from_yaml('- history: sometimes')


# -------------------------------------------------------------------------------------------
# writing and reading
# -------------------------------------------------------------------------------------------

def test_folder_bag_layout_and_metadata_yaml(tmp_path):
    expected, counts = _write_sample(tmp_path / 'run')
    assert sorted(os.listdir(tmp_path / 'run')) == ['metadata.yaml', 'run_0.mcap']
    assert counts == {'/joint_states': 300, '/chatter': 300, '/clock': 150}
    info = yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())
    meta = info['rosbag2_bagfile_information']
    start = min(e[1] for e in expected)
    end = max(e[1] for e in expected)
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    assert meta['relative_file_paths'] == ['run_0.mcap']
    assert meta['message_count'] == 750
    assert meta['starting_time'] == {'nanoseconds_since_epoch': start}
    assert meta['duration'] == {'nanoseconds': end - start}
    assert meta['compression_format'] == '' and meta['compression_mode'] == ''
    assert meta['custom_data'] is None and meta['ros_distro'] == 'jazzy'
    assert meta['files'] == [{'path': 'run_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': start},
                              'duration': {'nanoseconds': end - start}, 'message_count': 750}]
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    js = topics['/joint_states']
    assert js['message_count'] == 300
    assert js['topic_metadata']['type'] == 'sensor_msgs/msg/JointState'
    assert js['topic_metadata']['serialization_format'] == 'cdr'
    assert js['topic_metadata']['type_description_hash'] == \
        bag.type_hash('sensor_msgs/msg/JointState')
    (qos,) = js['topic_metadata']['offered_qos_profiles']
    assert (qos['history'], qos['depth'], qos['reliability'], qos['durability']) == \
        ('keep_last', 7, 'reliable', 'transient_local')
    assert qos['deadline'] == {'sec': 0, 'nsec': 0}
    assert topics['/chatter']['topic_metadata']['offered_qos_profiles'] == []


def test_mcap_records_match_rosbag2_storage_mcap(tmp_path):
    from mcap.reader import make_reader
    expected, _ = _write_sample(tmp_path / 'run')
    with open(tmp_path / 'run' / 'run_0.mcap', 'rb') as stream:
        reader = make_reader(stream, validate_crcs=True)
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        stats = summary.statistics
        assert stats.message_count == 750 and stats.channel_count == 3 and stats.schema_count == 3
        assert stats.message_start_time == min(e[1] for e in expected)
        assert stats.message_end_time == max(e[1] for e in expected)
        assert stats.chunk_count == len(summary.chunk_indexes) > 10
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas['sensor_msgs/msg/JointState'].encoding == 'ros2msg'
        assert schemas['sensor_msgs/msg/JointState'].data.decode() == \
            message_definition('sensor_msgs/msg/JointState')
        for channel in summary.channels.values():
            assert channel.message_encoding == 'cdr'
            assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
            assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
        (meta,) = list(reader.iter_metadata())
        assert meta.name == 'rosbag2'
        serialized = yaml.safe_load(meta.metadata['serialized_metadata'])
        assert serialized['message_count'] == 750 and serialized['ros_distro'] == 'jazzy'
        got = [(c.topic, m.log_time, m.publish_time, m.data)
               for _, c, m in reader.iter_messages(log_time_order=True)]
    assert got == list(expected)


def test_mcap_ros2_decoder_decodes_every_message(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    _write_sample(tmp_path / 'run', compression='lz4')
    decoded = {'/joint_states': [], '/chatter': [], '/clock': []}
    with open(tmp_path / 'run' / 'run_0.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            decoded[channel.topic].append(msg)
    assert [len(v) for v in decoded.values()] == [300, 300, 150]
    js = decoded['/joint_states'][123]
    assert list(js.name) == ['left_hip_aa', 'left_knee_fe']
    assert list(js.position) == [0.123, -0.246] and js.header.frame_id == 'base'
    assert decoded['/chatter'][7].data == 'step 7'
    assert decoded['/clock'][0].clock.sec == 150 and decoded['/clock'][0].clock.nanosec == 5


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_rosbags_reads_folder_and_bare_file(tmp_path, compression):
    from rosbags.highlevel import AnyReader
    _write_sample(tmp_path / 'run', compression=compression)
    _write_sample(tmp_path / 'bare' / 'run.mcap', compression=compression)
    assert os.listdir(tmp_path / 'bare') == ['run.mcap']  # a bare file has no metadata.yaml
    for target in (tmp_path / 'run', tmp_path / 'bare' / 'run.mcap'):
        with AnyReader([Path(target)]) as reader:
            seen = {}
            for connection, stamp, raw in reader.messages():
                msg = reader.deserialize(raw, connection.msgtype)
                seen.setdefault(connection.topic, []).append((stamp, msg))
        assert {t: len(v) for t, v in seen.items()} == \
            {'/joint_states': 300, '/chatter': 300, '/clock': 150}
        stamp, js = seen['/joint_states'][42]
        assert stamp == 1_700_000_000_000_000_000 + 42 * 1_000_000 + 10
        assert js.position.tolist() == [0.042, -0.084] and js.header.stamp.nanosec == 42_000_000


def test_custom_data_round_trip_in_record_and_metadata_yaml(tmp_path):
    from rosbags.highlevel import AnyReader
    with BagWriter(tmp_path / 'run') as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        writer.write_message('/chatter', String(data='x'), 5)
        writer.set_custom_data('scenario', 'rehab')
        writer.set_custom_data('note', 'two words: yes')
        with pytest.raises(BagError):
            writer.set_custom_data('', 'empty key')
    meta = yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())
    assert meta['rosbag2_bagfile_information']['custom_data'] == \
        {'scenario': 'rehab', 'note': 'two words: yes'}
    with open_bag(tmp_path / 'run') as reader:
        assert reader.custom_data == {'scenario': 'rehab', 'note': 'two words: yes'}
    # the bare file alone (no metadata.yaml) keeps it in its rosbag2 metadata record
    with open_bag(tmp_path / 'run' / 'run_0.mcap') as reader:
        assert reader.custom_data['scenario'] == 'rehab'
    with AnyReader([tmp_path / 'run']) as reader:  # an independent reader still opens it
        assert [c.topic for c in reader.connections] == ['/chatter']
    # a bag without custom data
    with BagWriter(tmp_path / 'plain') as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
    with open_bag(tmp_path / 'plain') as reader:
        assert reader.custom_data == {}


def test_reader_topics_counts_stamps_and_decoded(tmp_path):
    expected, _ = _write_sample(tmp_path / 'run')
    with open_bag(tmp_path / 'run') as reader:
        assert reader.message_count == 750
        assert reader.start_ns == min(e[1] for e in expected)
        assert reader.end_ns == max(e[1] for e in expected)
        assert reader.files == ['run_0.mcap'] and reader.ros_distro == 'jazzy'
        topics = reader.topics
        assert {n: (t.type, t.count) for n, t in topics.items()} == {
            '/joint_states': ('sensor_msgs/msg/JointState', 300),
            '/chatter': ('std_msgs/msg/String', 300),
            '/clock': ('rosgraph_msgs/msg/Clock', 150)}
        assert qos_from_yaml(topics['/joint_states'].qos_yaml)[0].durability == \
            DurabilityPolicy.TRANSIENT_LOCAL
        got = [(m.topic, m.log_time_ns, m.publish_time_ns) for m in reader.messages()]
        assert got == [(e[0], e[1], e[2]) for e in expected]
        later = list(reader.messages(topics=['/clock'], start_ns=expected[-1][1]))
        assert [(m.topic, m.log_time_ns) for m in later] == [('/clock', expected[-1][1])]
        pairs = list(reader.decoded(topics=['/joint_states']))
        assert len(pairs) == 300
        assert list(pairs[5][1].position) == [0.005, -0.01]


def test_out_of_order_log_times_come_back_sorted(tmp_path):
    from mcap.reader import make_reader
    stamps = [50, 10, 40, 20, 30, 60, 5, 70]
    with BagWriter(tmp_path / 'x.mcap', chunk_size=64) as writer:
        writer.add_topic('/a', 'std_msgs/msg/String')
        for t in stamps:
            writer.write('/a', serialize_message(String(data=str(t))), t)
    with open_bag(tmp_path / 'x.mcap') as reader:
        got = [(m.log_time_ns, deserialize_message(m.data, String).data) for m in reader.messages()]
    assert got == [(t, str(t)) for t in sorted(stamps)]
    with open(tmp_path / 'x.mcap', 'rb') as stream:
        got = [m.log_time for _, _, m in make_reader(stream).iter_messages(log_time_order=True)]
    assert got == sorted(stamps)


def test_raw_bytes_are_written_unchanged_and_sequence_kept(tmp_path):
    from mcap.reader import make_reader
    blob = serialize_message(_joint_state(3))  # rclpy's buffer, trailing bytes and all
    with BagWriter(tmp_path / 'b', compression='none') as writer:
        assert writer.add_topic('/j', 'sensor_msgs/msg/JointState') == 1
        assert writer.add_topic('/j', 'sensor_msgs/msg/JointState') == 1  # idempotent
        with pytest.raises(BagError, match='/j: already added with type'):
            writer.add_topic('/j', 'std_msgs/msg/String')
        writer.write('/j', blob, 100, 90, sequence=2 ** 32 + 7)
        with pytest.raises(BagError, match='/nope: topic not added'):
            writer.write('/nope', blob, 1)
    with open(tmp_path / 'b' / 'b_0.mcap', 'rb') as stream:
        ((_, _, message),) = list(make_reader(stream).iter_messages())
    assert (message.data, message.log_time, message.publish_time, message.sequence) == \
        (blob, 100, 90, 7)


def test_write_message_needs_no_rclpy_init(tmp_path):
    assert not rclpy.ok()
    with BagWriter(tmp_path / 'n.mcap') as writer:
        writer.write_message('/e', Empty(), 1)
        writer.write_message('/i', Imu(), 2)
    with open_bag(tmp_path / 'n.mcap') as reader:
        assert [(m.topic, len(m.data)) for m in reader.messages()] == [('/e', 8), ('/i', 316)]


def test_empty_bag_is_valid(tmp_path):
    from rosbags.highlevel import AnyReader
    with BagWriter(tmp_path / 'e') as writer:
        writer.add_topic('/a', 'std_msgs/msg/String')
    with open_bag(tmp_path / 'e') as reader:
        assert reader.message_count == 0 and list(reader.messages()) == []
        assert reader.topics['/a'].count == 0
    with AnyReader([tmp_path / 'e']) as reader:
        assert [c.topic for c in reader.connections] == ['/a']


def test_existing_output_is_refused_unless_overwrite(tmp_path):
    _write_sample(tmp_path / 'run', n=4)
    with pytest.raises(BagError, match=str(tmp_path / 'run') + '.*already exists'):
        BagWriter(tmp_path / 'run')
    (tmp_path / 'run' / 'notes.txt').write_text('keep me')
    with BagWriter(tmp_path / 'run', overwrite=True) as writer:
        writer.write_message('/c', String(data='new'), 5)
    assert sorted(os.listdir(tmp_path / 'run')) == ['metadata.yaml', 'notes.txt', 'run_0.mcap']
    with open_bag(tmp_path / 'run') as reader:
        assert reader.message_count == 1
    BagWriter(tmp_path / 'x.mcap').close()
    with pytest.raises(BagError, match='x.mcap: output already exists'):
        BagWriter(tmp_path / 'x.mcap')
    BagWriter(tmp_path / 'x.mcap', overwrite=True).close()
    (tmp_path / 'empty').mkdir()
    BagWriter(tmp_path / 'empty').close()  # an empty folder holds nothing to overwrite
    with pytest.raises(BagError, match='unknown compression'):
        BagWriter(tmp_path / 'c', compression='bz2')


# -------------------------------------------------------------------------------------------
# bad input and recovery
# -------------------------------------------------------------------------------------------

def test_open_bag_errors_are_one_line_and_name_the_file(tmp_path):
    def error(path):
        with pytest.raises(BagError) as info:
            open_bag(path)
        text = str(info.value)
        assert '\n' not in text and str(path) in text
        return text

    assert 'no such file' in error(tmp_path / 'missing')
    (tmp_path / 'notes.mcap').write_text('hello, not a bag')
    assert 'not an MCAP file' in error(tmp_path / 'notes.mcap')
    (tmp_path / 'empty').mkdir()
    assert 'no .mcap file' in error(tmp_path / 'empty')
    _write_sample(tmp_path / 'good.mcap', n=50)
    data = (tmp_path / 'good.mcap').read_bytes()
    (tmp_path / 'cut.mcap').write_bytes(data[:len(data) // 2])
    assert 'truncated' in error(tmp_path / 'cut.mcap')
    assert 'ros2 bag recover' in error(tmp_path / 'cut.mcap')
    from mcap.writer import Writer
    with open(tmp_path / 'plain.mcap', 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='', library='test')
        writer.finish()
    assert 'profile' in error(tmp_path / 'plain.mcap')


def test_recover_keeps_every_complete_chunk(tmp_path):
    from mcap.reader import make_reader
    _write_sample(tmp_path / 'src.mcap', n=400)
    data = (tmp_path / 'src.mcap').read_bytes()
    with open(tmp_path / 'src.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
        chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    with open(tmp_path / 'src.mcap', 'rb') as stream:
        all_messages = [(c.topic, m.log_time, m.data)
                        for _, c, m in make_reader(stream).iter_messages(log_time_order=False)]
    # cut inside chunk k: everything of the chunks before it must come back
    for k in (1, len(chunks) // 2, len(chunks) - 1):
        cut = chunks[k].chunk_start_offset + chunks[k].chunk_length // 2
        (tmp_path / 'crash.mcap').write_bytes(data[:cut])
        with pytest.raises(BagError, match='truncated'):
            open_bag(tmp_path / 'crash.mcap')
        out = tmp_path / f'fixed{k}'
        stats = recover(tmp_path / 'crash.mcap', out)
        with open(tmp_path / 'src.mcap', 'rb') as stream:
            reader = make_reader(stream)
            n_before = 0
            for chunk in chunks[:k]:
                n_before += sum(len(v) for v in _chunk_message_counts(reader, chunk))
        assert not stats.complete and stats.chunks == k and stats.messages == n_before
        with open_bag(out) as reader:
            got = [(m.topic, m.log_time_ns, m.data) for m in reader.messages()]
            assert reader.message_count == n_before
        assert got == sorted(all_messages[:n_before], key=lambda m: m[1])
    stats = recover(tmp_path / 'src.mcap', tmp_path / 'whole.mcap')
    assert stats.complete and stats.messages == 1000 and stats.dropped_bytes == 0
    with open_bag(tmp_path / 'whole.mcap') as reader:
        assert reader.topics['/joint_states'].qos_yaml == qos_profiles_yaml([JS_QOS])


def _chunk_message_counts(reader, chunk):
    """Message index records of one chunk, read straight from the file (one list per channel)."""
    stream = reader._stream
    out = []
    for offset in chunk.message_index_offsets.values():
        stream.seek(offset)
        opcode, length = struct.unpack('<BQ', stream.read(9))
        body = stream.read(length)
        (size,) = struct.unpack_from('<I', body, 2)
        out.append(list(struct.iter_unpack('<QQ', body[6:6 + size])))
    return out


def test_damaged_chunk_is_reported_and_recover_stops_before_it(tmp_path):
    from mcap.reader import make_reader
    _write_sample(tmp_path / 'ok.mcap', n=100, compression='none')
    data = bytearray((tmp_path / 'ok.mcap').read_bytes())
    with open(tmp_path / 'ok.mcap', 'rb') as stream:
        chunks = sorted(make_reader(stream).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    bad = chunks[3]
    middle = bad.chunk_start_offset + bad.chunk_length // 2
    data[middle:middle + 4] = b'\xff\xfe\xfd\xfc'  # the chunk CRC no longer matches
    (tmp_path / 'bad.mcap').write_bytes(bytes(data))
    with open_bag(tmp_path / 'bad.mcap') as reader:  # the summary is intact
        with pytest.raises(BagError, match=f'corrupt chunk at byte {bad.chunk_start_offset}'):
            list(reader.messages())
    stats = recover(tmp_path / 'bad.mcap', tmp_path / 'fixed.mcap')
    assert stats.chunks == 3 and not stats.complete and 'damaged' in stats.reason


def test_recover_refuses_existing_output_and_non_mcap(tmp_path):
    _write_sample(tmp_path / 'a.mcap', n=5)
    _write_sample(tmp_path / 'b.mcap', n=5)
    with pytest.raises(BagError, match='b.mcap: output already exists'):
        recover(tmp_path / 'a.mcap', tmp_path / 'b.mcap')
    (tmp_path / 'n.mcap').write_bytes(b'nope')
    with pytest.raises(BagError, match='not an MCAP file'):
        recover(tmp_path / 'n.mcap', tmp_path / 'c.mcap')
    assert not (tmp_path / 'c.mcap').exists()


# -------------------------------------------------------------------------------------------
# against DDS: exact bytes and the type hash rclpy reports
# -------------------------------------------------------------------------------------------

PUBLISHER = r"""
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Empty, String
rclpy.init()
node = rclpy.create_node('bag_test_publisher')
js = JointState()
js.header.stamp = Time(sec=0, nanosec=17_000_000)
js.header.frame_id = 'base'
js.name = ['left_hip_aa', 'left_knee_fe']
js.position = [0.017, -0.034]
js.velocity = [17.0, 2.0]
messages = [('/js', JointState, js), ('/txt', String, String(data='hello')),
            ('/txt7', String, String(data='late 0')), ('/empty', Empty, Empty()),
            ('/clk', Clock, Clock(clock=Time(sec=3))), ('/imu', Imu, Imu())]
pubs = [(node.create_publisher(cls, topic, QoSProfile(depth=10)), msg)
        for topic, cls, msg in messages]
while any(p.get_subscription_count() < 1 for p, _ in pubs):
    time.sleep(0.01)
for pub, msg in pubs:
    pub.publish(msg)
for pub, _ in pubs:
    pub.wait_for_all_acked(Duration(seconds=20))
"""


def test_serialized_bytes_and_type_hash_match_dds(ros_domain_id, tmp_path):
    """write_message stores what a recorder in another process receives from DDS.

    (rclpy's serializer leaves junk in padding and after the end of some types; DDS pads the
    payload to 4 bytes.)"""
    import subprocess
    import sys
    messages = [('/js', JointState, _joint_state(17)), ('/txt', String, String(data='hello')),
                ('/txt7', String, String(data='late 0')), ('/empty', Empty, Empty()),
                ('/clk', Clock, Clock(clock=Time(sec=3))), ('/imu', Imu, Imu())]
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    publisher = subprocess.Popen([sys.executable, '-c', PUBLISHER])
    try:
        node = rclpy.create_node('bag_test_probe', context=context)
        received = {}
        for topic, cls, _ in messages:
            node.create_subscription(cls, topic, lambda m, t=topic: received.setdefault(t, m),
                                     QoSProfile(depth=10), raw=True)
        from rclpy.executors import SingleThreadedExecutor
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + 30
        while len(received) < len(messages) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        hashes = {topic: str(node.get_publishers_info_by_topic(topic)[0].topic_type_hash)
                  for topic, _, _ in messages}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
        publisher.wait(timeout=30)
    assert len(received) == len(messages)
    with BagWriter(tmp_path / 'dds.mcap') as writer:
        for i, (topic, _, msg) in enumerate(messages):
            writer.write_message(topic, msg, i)
    with open_bag(tmp_path / 'dds.mcap') as reader:
        stored = {m.topic: m.data for m in reader.messages()}
        for topic, cls, _ in messages:
            assert reader.topics[topic].type_hash == hashes[topic]
    for topic, _, _ in messages:
        assert stored[topic] == received[topic], topic
