"""``ros2 bag``: info, recover, record, play (exo_bag.verb), through the real CLI.

Process tests are launch_testing style: their own ROS domain, readiness by discovery
(``--wait-for-subscribers``, talkers that publish once matched), SIGINT, exit codes, no
traceback in any output.
"""

import argparse
import signal
import sys

import pytest

import exo_bag as bag
from exo_bag import BagWriter, open_bag
from exo_bag.verb import BagVerb

DEADLINE = 60.0
T0 = 1_700_000_000_000_000_000


def _run_verb(argv):
    parser = argparse.ArgumentParser(prog='ros2 bag')
    verb = BagVerb()
    verb.add_arguments(parser, 'ros2')
    return verb.main(parser=parser, args=parser.parse_args(argv))


def _string_bag(path, n=20, step_ns=10_000_000, with_clock=False, chunk_size=1024 * 1024):
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    with BagWriter(path, chunk_size=chunk_size) as writer:
        for k in range(n):
            stamp = T0 + k * step_ns
            writer.write_message('/a', String(data=f'a {k}'), stamp, stamp - 5)
            if with_clock:
                clock = Clock()
                clock.clock.sec = 999
                writer.write_message('/clock', clock, T0 + k * step_ns + 1)


# -------------------------------------------------------------------------------------------
# info, recover and bad input
# -------------------------------------------------------------------------------------------

def test_info_prints_rosbag2_layout(tmp_path, capsys):
    _string_bag(tmp_path / 'run', with_clock=True)
    assert _run_verb(['info', str(tmp_path / 'run')]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == ''
    assert lines[1] == 'Files:             run_0.mcap'
    assert lines[2].startswith('Bag size:          ') and lines[2].endswith(' KiB')
    assert lines[3] == 'Storage id:        mcap'
    assert lines[4] == 'ROS Distro:        jazzy'
    assert lines[5] == 'Duration:          0.190s'
    assert lines[6].startswith('Start:             ') and lines[6].endswith('(1700000000.000)')
    assert lines[7].startswith('End:               ') and lines[7].endswith('(1700000000.190)')
    assert lines[8] == 'Messages:          40'
    assert lines[9] == ('Topic information: Topic: /a | Type: std_msgs/msg/String | Count: 20 | '
                        'Serialization Format: cdr')
    assert lines[10] == ('                   Topic: /clock | Type: rosgraph_msgs/msg/Clock | '
                         'Count: 20 | Serialization Format: cdr')


def test_bad_input_is_one_line_exit_2(tmp_path, ros2):
    _string_bag(tmp_path / 'good.mcap')
    data = (tmp_path / 'good.mcap').read_bytes()
    (tmp_path / 'cut.mcap').write_bytes(data[:len(data) - 200])
    (tmp_path / 'text.mcap').write_text('not a bag at all')
    (tmp_path / 'empty').mkdir()
    from mcap.writer import Writer
    with open(tmp_path / 'ros1.mcap', 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros1', library='test')
        writer.finish()
    cases = [
        (['info', tmp_path / 'missing'], ['missing', 'no such file']),
        (['info', tmp_path / 'cut.mcap'], ['cut.mcap', 'truncated', 'ros2 bag recover']),
        (['info', tmp_path / 'text.mcap'], ['text.mcap', 'not an MCAP file']),
        (['info', tmp_path / 'ros1.mcap'], ['ros1.mcap', "profile 'ros1'"]),
        (['info', tmp_path / 'empty'], ['empty', 'no .mcap file']),
        (['play', tmp_path / 'cut.mcap'], ['cut.mcap', 'truncated']),
        (['play', tmp_path / 'good.mcap', '--rate', '0'], ['--rate']),
        (['play', tmp_path / 'good.mcap', '--topics', '/nope'], ['/nope']),
        (['play', tmp_path / 'good.mcap', '--remap', 'oops'], ['oops', 'OLD:=NEW']),
        (['recover', tmp_path / 'text.mcap', tmp_path / 'out'], ['text.mcap', 'not an MCAP']),
        (['recover', tmp_path / 'cut.mcap', tmp_path / 'good.mcap'], ['good.mcap', 'exists']),
        (['record', '-o', tmp_path / 'empty2', '-a', '/x'], ['either -a']),
    ]
    for args, fragments in cases:
        ros2.assert_one_line_error(ros2.run('bag', *args), *fragments)
    assert (tmp_path / 'good.mcap').read_bytes() == data  # never overwritten
    result = ros2.run('bag')
    assert result.returncode == 2 and 'Traceback' not in result.stderr


def test_record_refuses_existing_output(tmp_path, ros2, ros_domain_id):
    _string_bag(tmp_path / 'run')
    before = (tmp_path / 'run' / 'run_0.mcap').read_bytes()
    ros2.assert_one_line_error(ros2.run('bag', 'record', '-o', tmp_path / 'run', '/a'),
                               str(tmp_path / 'run'), 'already exists')
    assert (tmp_path / 'run' / 'run_0.mcap').read_bytes() == before


def test_recover_verb(tmp_path, ros2):
    _string_bag(tmp_path / 'src.mcap', n=2000, chunk_size=2048)
    data = (tmp_path / 'src.mcap').read_bytes()
    (tmp_path / 'crash.mcap').write_bytes(data[:len(data) * 2 // 3])
    result = ros2.run('bag', 'recover', tmp_path / 'crash.mcap', tmp_path / 'fixed')
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('Recovered ') and 'unreadable' in result.stdout
    with open_bag(tmp_path / 'fixed') as reader, open_bag(tmp_path / 'src.mcap') as original:
        got = [m.data for m in reader.messages()]
        assert 0 < len(got) < 2000
        assert got == [m.data for m in original.messages()][:len(got)]
    result = ros2.run('bag', 'info', tmp_path / 'fixed')
    assert result.returncode == 0 and f'Messages:          {len(got)}' in result.stdout


def _subparsers():
    parser = argparse.ArgumentParser(prog='ros2 bag')
    BagVerb().add_arguments(parser, 'ros2')
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_verb_is_registered_by_exo_bag_and_listed_by_ros2(ros2):
    from importlib import metadata
    (point,) = [p for p in metadata.entry_points(group='ros2_lite.verb') if p.name == 'bag']
    assert point.value == 'exo_bag.verb:BagVerb'
    assert point.dist.name.replace('-', '_') == 'exo_bag'  # exo_bag's egg-info, not ros2_lite
    result = ros2.run('--help')
    assert result.returncode == 0 and 'bag' in result.stdout and 'unavailable' not in result.stdout
    result = ros2.run('bag', '--help')
    assert result.returncode == 0
    for verb in ('record', 'info', 'play', 'recover'):
        assert verb in result.stdout


def test_record_options_parse_to_recorder_parameters():
    from exo_bag import recorder
    ns = _subparsers()['record'].parse_args(
        ['/a', 'b', '-o', 'out', '--overwrite', '--compression-format', 'lz4', '--use-sim-time',
         '--fail-on-loss'])
    values = {p.name: p.value for p in recorder.overrides_from_args(ns)}
    assert values == {'topics': ['/a', 'b'], 'output': 'out', 'overwrite': True,
                      'compression': 'lz4', 'use_sim_time': True, 'fail_on_loss': True}
    with pytest.raises(SystemExit):
        _subparsers()['record'].parse_args(['--compression-format', 'bz2'])


def test_play_options_and_defaults():
    play = _subparsers()['play']
    ns = play.parse_args(['b.mcap'])
    assert (ns.bag, ns.rate, ns.topics, ns.start_offset, ns.loop, ns.clock, ns.remap,
            ns.wait_for_subscribers) == ('b.mcap', 1.0, None, 0.0, False, None, [], False)
    ns = play.parse_args(['b', '-r', '2', '--topics', '/x', 'y', '--start-offset', '1.5', '-l',
                          '--clock', '--remap', '/a:=/b', '--remap', 'c:=d',
                          '--wait-for-subscribers'])
    assert (ns.rate, ns.topics, ns.start_offset, ns.loop, ns.clock, ns.remap,
            ns.wait_for_subscribers) == (2.0, ['/x', 'y'], 1.5, True, 40.0,
                                         ['/a:=/b', 'c:=d'], True)
    assert play.parse_args(['b', '--clock', '100']).clock == 100.0


def test_recover_and_info_options():
    ns = _subparsers()['recover'].parse_args(['src', 'dst', '--overwrite'])
    assert (ns.src, ns.dst, ns.overwrite) == ('src', 'dst', True)
    assert _subparsers()['info'].parse_args(['x']).bag == 'x'


# -------------------------------------------------------------------------------------------
# record -> play -> record
# -------------------------------------------------------------------------------------------

TALKER = r'''
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
n, rate = int(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node('talker')
qos = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
pub_js = node.create_publisher(JointState, '/js', qos)
pub_txt = node.create_publisher(String, '/txt', qos)
while pub_js.get_subscription_count() < 1 or pub_txt.get_subscription_count() < 1:
    time.sleep(0.01)
t0 = time.monotonic()
for i in range(n):
    m = JointState()
    m.header.stamp.sec = i
    m.name = ['a', 'bc'][: i % 3]
    m.position = [0.5 * i] * (i % 4)
    pub_js.publish(m)
    pub_txt.publish(String(data='t' * (i % 7)))
    time.sleep(max(0.0, t0 + (i + 1) / rate - time.monotonic()))
for p in (pub_js, pub_txt):
    assert p.wait_for_all_acked(Duration(seconds=30))
print('talker done', flush=True)
'''


def _check_clean(process, code=0):
    assert process.wait(DEADLINE) == code, process.output
    assert 'Traceback' not in process.output, process.output


@pytest.mark.integration
def test_record_play_record_gives_the_same_bytes(tmp_path, ros2, start_process, ros_domain_id):
    n = 150
    first = start_process(ros2.cmd + ['bag', 'record', '/js', '/txt', '-o', tmp_path / 'b1'])
    talker = start_process([sys.executable, '-c', TALKER, str(n), '300'])
    talker.wait_for_line('talker done', DEADLINE)
    _check_clean(talker)
    first.send_signal(signal.SIGINT)
    _check_clean(first)

    second = start_process(ros2.cmd + ['bag', 'record', '/js', '/txt', '-o', tmp_path / 'b2',
                                       '--fail-on-loss'])
    play = start_process(ros2.cmd + ['bag', 'play', tmp_path / 'b1', '--wait-for-subscribers',
                                     '--rate', '2'])
    _check_clean(play)
    assert f'Published {2 * n} messages' in play.output
    second.send_signal(signal.SIGINT)
    _check_clean(second)

    with open_bag(tmp_path / 'b1') as b1, open_bag(tmp_path / 'b2') as b2:
        for topic in ('/js', '/txt'):
            original = [m.data for m in b1.messages(topics=[topic])]
            replayed = [m.data for m in b2.messages(topics=[topic])]
            assert len(original) == n and replayed == original, topic
        assert b2.topics['/js'].type == 'sensor_msgs/msg/JointState'
        # the player offered the recorded QoS (reliable, volatile)
        (offer,) = bag.qos_from_yaml(b2.topics['/js'].qos_yaml)
        from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
        assert (offer.reliability, offer.durability) == \
            (ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)


@pytest.mark.integration
def test_play_clock_remap_offset(tmp_path, ros2, start_process, ros_domain_id):
    _string_bag(tmp_path / 'src.mcap', n=20, with_clock=True)
    rec = start_process(ros2.cmd + ['bag', 'record', '/b', '/clock', '-o', tmp_path / 'out'])
    play = start_process(ros2.cmd + ['bag', 'play', tmp_path / 'src.mcap', '--clock', '100',
                                     '--remap', '/a:=/b', '--start-offset', '0.05',
                                     '--rate', '0.5', '--wait-for-subscribers'])
    _check_clean(play)
    rec.send_signal(signal.SIGINT)
    _check_clean(rec)
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String
    from rclpy.serialization import deserialize_message
    with open_bag(tmp_path / 'out') as reader:
        got = [deserialize_message(m.data, String).data for m in reader.messages(topics=['/b'])]
        clocks = [deserialize_message(m.data, Clock).clock for m in reader.messages(['/clock'])]
    assert got == [f'a {k}' for k in range(5, 20)]  # from 50 ms into the bag, renamed
    stamps = [c.sec * 10 ** 9 + c.nanosec for c in clocks]
    assert stamps and all(c.sec != 999 for c in clocks)  # the recorded /clock is left out
    assert stamps == sorted(stamps) and stamps[0] >= T0 + 50_000_000


@pytest.mark.integration
def test_play_stops_cleanly_on_sigint(tmp_path, ros2, start_process, ros_domain_id):
    _string_bag(tmp_path / 'long.mcap', n=3, step_ns=60 * 10 ** 9)  # two minutes long
    play = start_process(ros2.cmd + ['bag', 'play', tmp_path / 'long.mcap', '--loop'])
    play.wait_for_line('Playing', DEADLINE)
    play.send_signal(signal.SIGINT)
    _check_clean(play)
    assert '(stopped)' in play.output
