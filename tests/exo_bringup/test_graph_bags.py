"""Acceptance of the graph's bags (issue 4): the paper scenario recorded with record:=true.

One lockstep graph run of 8 s (switch at 4 s) is recorded by the launch file's recorder on its
own ROS domain (launch_testing style: exit codes 0, no traceback, the recorder's loss table
read from the launch output). The bag is then checked with this project's reader and with two
independent ones: the pure-Python ``rosbags`` library (``rosbags.highlevel.AnyReader``) and
``mcap`` + ``mcap-ros2-support``. The in-process experiment with the same parameters writes
``DIR/run.mcap``; its messages equal the graph's, and both readers decode it too.
"""

import os
import struct
from collections import Counter
from pathlib import Path

import numpy.testing as npt
import pytest
import yaml
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from graph import launch, loss_table, module_domain

from exo_control import experiment
from exo_bag import message_definition, open_bag
from exo_graph import contract
from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS

pytestmark = [pytest.mark.integration, pytest.mark.slow]

DURATION = 8.0
SWITCH_AT = 4.0
STEPS = 8000
STEP_NS = 1_000_000
#: Topics the lockstep graph publishes once per step.
PER_STEP = ([contract.CLOCK_TOPIC, contract.JOINT_STATES_TOPIC]
            + [contract.effort_command_topic(j) for j in ACTUATED_JOINTS]
            + [contract.controller_state_topic(j) for j in ACTUATED_JOINTS])


@pytest.fixture(scope='module')
def graph(tmp_path_factory, request):
    """(bag folder, launch output) of the recorded 8 s lockstep run."""
    out = tmp_path_factory.mktemp('paper') / 'paper'
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv('ROS_DOMAIN_ID', str(module_domain(request.config)))
        run = launch(f'duration:={DURATION}', f'switch_at:={SWITCH_AT}', 'record:=true',
                     f'bag:={out}', name='graph')
        try:
            code = run.wait(timeout=900)
        finally:
            run.kill_group()
    assert code == 0, run.output[-5000:]
    run.assert_no_traceback()
    assert f'run complete: {STEPS} steps' in run.output
    assert run.output.count('process has finished cleanly') == 4, run.output[-5000:]
    return out, run.output


@pytest.fixture(scope='module')
def experiment_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('experiment')
    assert experiment.main(['--duration', str(DURATION), '--switch-at', str(SWITCH_AT),
                            '--out', str(out), '--quiet']) == 0
    return out / 'run.mcap'


@pytest.fixture(scope='module')
def graph_messages(graph):
    """Topic -> recorded CDR bytes of the graph bag (one pass over the file)."""
    return _by_topic(graph[0])


@pytest.fixture(scope='module')
def short_experiment_bag(tmp_path_factory):
    """A short in-process experiment bag (1 s) for the independent readers."""
    out = tmp_path_factory.mktemp('short')
    assert experiment.main(['--controller', 'mfc', '--duration', '1.0', '--switch-at', '0.5',
                            '--out', str(out), '--quiet']) == 0
    return out / 'run.mcap'


def _by_topic(path):
    out = {}
    with open_bag(path) as reader:
        for message in reader.messages():
            out.setdefault(message.topic, []).append(message.data)
    return out


def _cdr_stamp(data):
    """``header.stamp`` of a CDR message whose first field is a std_msgs/Header."""
    sec, nanosec = struct.unpack_from('<iI', data, 4)
    return sec * 1_000_000_000 + nanosec


def _stamp(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


# -------------------------------------------------------------------------------------------

def test_bag_folder_layout_and_metadata(graph):
    out, _ = graph
    assert sorted(os.listdir(out)) == ['metadata.yaml', 'paper_0.mcap']
    info = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['paper_0.mcap']
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert info['message_count'] == sum(counts.values())
    assert set(PER_STEP) <= set(counts)
    with open_bag(out) as reader:
        assert {name: t.count for name, t in reader.topics.items()} == counts
        # the launch passes the run's scenario and law to the recorder
        assert reader.custom_data == {'scenario': 'rehab', 'controller': 'mfanftsmc',
                                      'gains_file': ''}
    assert info['custom_data'] == {'scenario': 'rehab', 'controller': 'mfanftsmc',
                                   'gains_file': ''}


def test_counts_stamps_and_nothing_lost(graph, graph_messages):
    out, output = graph
    with open_bag(out) as reader:
        topics = reader.topics
        total = reader.message_count
    table = loss_table(output)
    assert set(table) == set(topics)
    lost = {t: n for t, (_, n) in table.items() if n != '0'}
    assert not lost, f'the recorder lost messages: {lost}'
    assert 'messages lost' not in output
    assert {t: c for t, (c, _) in table.items()} == {t: i.count for t, i in topics.items()}
    assert f'Recorded {total} messages on {len(topics)} topics to {out}' in output
    assert {t: len(v) for t, v in graph_messages.items()} == \
        {t: i.count for t, i in topics.items() if i.count}
    expected = [k * STEP_NS for k in range(STEPS)]
    for topic in PER_STEP:
        assert len(graph_messages[topic]) == STEPS, topic
    for topic in [contract.JOINT_STATES_TOPIC] + [contract.effort_command_topic(j)
                                             for j in ACTUATED_JOINTS]:
        # exactly 1 ms apart, none missing, none repeated
        assert [_cdr_stamp(d) for d in graph_messages[topic]] == expected, topic
    states = graph_messages[contract.JOINT_STATES_TOPIC]
    for k in (0, 1, STEPS // 2, STEPS - 1):
        msg = deserialize_message(states[k], JointState)
        assert _stamp(msg) == k * STEP_NS and list(msg.name) == list(ALL_JOINTS)


def _rosbags_decode(path):
    """Every message through rosbags: per-topic counts and the decoded /joint_states."""
    from rosbags.highlevel import AnyReader
    counts, states = Counter(), []
    with AnyReader([Path(path)]) as reader:
        for connection, _, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] += 1
            if connection.topic == contract.JOINT_STATES_TOPIC:
                states.append(msg)
    return counts, states


def _mcap_decode(path):
    """Every message through mcap + mcap-ros2-support: per-topic counts, /joint_states."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts, states = Counter(), []
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic == contract.JOINT_STATES_TOPIC:
                states.append(msg)
    return counts, states


def _check_independent_decoding(path, mcap_file, steps=STEPS):
    with open_bag(path) as reader:
        want = {name: t.count for name, t in reader.topics.items() if t.count}
        ours = [deserialize_message(m.data, JointState)
                for m in reader.messages(topics=[contract.JOINT_STATES_TOPIC])]
    for decode, target in ((_rosbags_decode, path), (_mcap_decode, mcap_file)):
        counts, states = decode(target)
        assert dict(counts) == want, decode.__name__
        stamps = [s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec for s in states]
        assert stamps == [k * STEP_NS for k in range(steps)], decode.__name__
        for k in (0, 1, steps // 2, steps - 1):
            assert list(states[k].name) == list(ours[k].name)
            npt.assert_array_equal(states[k].position, ours[k].position)
            npt.assert_array_equal(states[k].velocity, ours[k].velocity)
            npt.assert_array_equal(states[k].effort, ours[k].effort)


def test_independent_readers_decode_every_message(graph):
    out, _ = graph
    _check_independent_decoding(out, out / 'paper_0.mcap')


def test_schema_texts_are_rosbag2_definitions_and_parse(graph):
    from mcap.reader import make_reader
    from mcap_ros2._dynamic import generate_dynamic
    from rosbags.typesys import get_types_from_msg
    out, _ = graph
    with open(out / 'paper_0.mcap', 'rb') as stream:
        summary = make_reader(stream).get_summary()
    schemas = {s.id: s for s in summary.schemas.values()}
    assert {schemas[c.schema_id].name for c in summary.channels.values()} >= {
        contract.JOINT_STATES_TYPE, contract.CLOCK_TYPE, contract.CONTROLLER_STATE_TYPE, contract.REFERENCE_TYPE}
    assert all(c.message_encoding == 'cdr' for c in summary.channels.values())
    for schema in schemas.values():
        text = schema.data.decode()
        assert schema.encoding == 'ros2msg'
        assert text == message_definition(schema.name), schema.name
        assert schema.name in get_types_from_msg(text, schema.name)
        assert schema.name in generate_dynamic(schema.name, text)  # mcap-ros2-support


def test_graph_messages_equal_the_in_process_experiment(graph_messages, experiment_bag):
    exp = _by_topic(experiment_bag)
    assert set(exp) == set(PER_STEP)
    got, want = graph_messages[contract.JOINT_STATES_TOPIC], exp[contract.JOINT_STATES_TOPIC]
    assert len(got) == len(want) == STEPS
    for a, b in zip(got[::97] + got[-1:], want[::97] + want[-1:]):  # the values ...
        a, b = deserialize_message(a, JointState), deserialize_message(b, JointState)
        assert _stamp(a) == _stamp(b)
        npt.assert_array_equal(a.position, b.position)
        npt.assert_array_equal(a.velocity, b.velocity)
        npt.assert_array_equal(a.effort, b.effort)
    for topic in PER_STEP:  # ... and every message's bytes, on every per-step topic
        assert len(graph_messages[topic]) == len(exp[topic]), f'{topic}: messages missing'
        assert graph_messages[topic] == exp[topic], topic


def test_experiment_bag_decodes_with_both_readers(short_experiment_bag):
    assert sorted(os.listdir(short_experiment_bag.parent)) == ['metrics.json', 'run.mcap']
    _check_independent_decoding(short_experiment_bag, short_experiment_bag, steps=1000)
