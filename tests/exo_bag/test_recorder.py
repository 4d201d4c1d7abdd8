"""exo_bag.recorder: the graph's bag recorder (unit parts and launch_testing-style runs).

The process tests start a small talker and the recorder as subprocesses in their own ROS
domain; readiness is discovery (the talker publishes once every publisher has a subscriber)
and the end is acknowledgement (the talker waits until every sample is acknowledged), never a
fixed sleep.
"""

import datetime
import os
import shutil
import signal
import sys
import time

import pytest
from procs import Process
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

import exo_bag as bag
from exo_bag import BagError, cdr, open_bag, qos_from_yaml, recorder, recover
from exo_bag.recorder import LossCounter, adapt_qos, default_output

DEADLINE = 60.0

# A talker: N messages per topic at RATE Hz on reliable volatile /js (JointState) and /txt
# (String; optional), one latched message on transient-local /latched published before any
# subscriber, optionally /clock, then (optionally) a late topic /late (String) created after
# the first batch. It waits for a subscriber
# before publishing on a topic and for all acknowledgements at the end; with HOLD it then stays
# alive until killed. Prints 'talker done'.
TALKER = r'''
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import String
N, RATE = int(sys.argv[1]), float(sys.argv[2])
HOLD, CLOCK = sys.argv[3] == 'hold', sys.argv[4] == 'clock'
LATE, TXT = sys.argv[5] == 'late', sys.argv[6] == 'txt'
rclpy.init()
node = rclpy.create_node('talker')
deep = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
pub_latched = node.create_publisher(String, '/latched', latched)
pub_latched.publish(String(data='latched hello'))
pubs = {'/js': node.create_publisher(JointState, '/js', deep)}
if TXT:
    pubs['/txt'] = node.create_publisher(String, '/txt', deep)
clock_pub = node.create_publisher(Clock, '/clock', deep) if CLOCK else None

def wait_matched(pubs, least=1):
    while not all(p.get_subscription_count() >= least for p in pubs):
        time.sleep(0.01)

def js(i):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = i, 7
    m.name = ['left_hip_aa', 'left_knee_fe']
    m.position = [float(i), -0.5 * i]
    return m

def clock(i):
    c = Clock()
    c.clock.sec, c.clock.nanosec = 100 + i // 1000, (i % 1000) * 1_000_000
    return c

wait_matched(list(pubs.values()))
if clock_pub:
    # a sim-time recorder has two /clock subscriptions: the recorded topic and its time
    # source; before the second matches, every message would be stamped 0
    wait_matched([clock_pub], 2)
t0 = time.monotonic()
for i in range(N):
    if clock_pub:
        clock_pub.publish(clock(i))
    pubs['/js'].publish(js(i))
    if TXT:
        pubs['/txt'].publish(String(data=f'txt {i}'))
    delay = t0 + (i + 1) / RATE - time.monotonic()
    if delay > 0:
        time.sleep(delay)
others = [pub_latched] + ([clock_pub] if clock_pub else [])
if LATE:
    late = node.create_publisher(String, '/late', deep)
    wait_matched([late])
    for i in range(5):
        late.publish(String(data=f'late {i}'))
    others.append(late)
for p in list(pubs.values()) + others:
    assert p.wait_for_all_acked(Duration(seconds=30))
print('talker done', flush=True)
while HOLD:
    time.sleep(1)
node.destroy_node()
rclpy.shutdown()
'''


def _talker(n, rate, hold=False, clock=False, late=True, txt=True):
    return Process([sys.executable, '-c', TALKER, str(n), str(rate),
                    'hold' if hold else 'exit', 'clock' if clock else 'noclock',
                    'late' if late else 'nolate', 'txt' if txt else 'notxt'],
                   name='talker', new_session=True)


def _recorder(*args, name='recorder'):
    return Process([sys.executable, '-m', 'exo_bag.recorder', *map(str, args)], name=name,
                   new_session=True)


def _expected_js(i):
    from sensor_msgs.msg import JointState
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = i, 7
    m.name = ['left_hip_aa', 'left_knee_fe']
    m.position = [float(i), -0.5 * i]
    return m


def _wire(msg):
    from rclpy.serialization import serialize_message
    return cdr.normalized(serialize_message(msg), cdr.cdr_plan(type(msg)))


def _stop(process, sig=signal.SIGINT):
    process.signal(sig)
    code = process.wait(DEADLINE)
    process.assert_no_traceback()
    return code


# -------------------------------------------------------------------------------------------
# unit parts
# -------------------------------------------------------------------------------------------

def test_loss_counter_single_stream():
    counter = LossCounter()
    for seq in [5, 6, 7, 9, 10, 14]:  # first number is the baseline, 8 and 11..13 missing
        counter.add(seq)
    assert counter.lost == 4 and not counter.unsupported


def test_loss_counter_interleaved_publishers():
    counter = LossCounter()
    a = [1, 2, 3, 4, 6, 7]        # 5 lost
    b = [1, 2, 3, 4, 5, 6, 7, 8]  # nothing lost
    order = [a[0], b[0], a[1], b[1], b[2], a[2], a[3], b[3], b[4], a[4], b[5], b[6], a[5], b[7]]
    for seq in order:
        counter.add(seq)
    assert counter.lost == 1
    late = LossCounter()
    for seq in [100, 101, 1, 102, 2, 3, 103]:  # a publisher joins later, from 1
        late.add(seq)
    assert late.lost == 0
    none = LossCounter()
    none.add(0)
    assert none.unsupported and none.lost == 0


def test_adapt_qos_follows_rosbag2():
    reliable_latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    both = adapt_qos([reliable_latched])
    assert (both.reliability, both.durability) == \
        (ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
    assert both.depth == recorder.RECORD_QOS.depth
    mixed = adapt_qos([reliable_latched, best_effort])
    assert (mixed.reliability, mixed.durability) == \
        (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    assert adapt_qos([QoSProfile(depth=9000)]).depth == 9000


def test_default_output_and_overrides():
    stamp = datetime.datetime(2025, 3, 4, 5, 6, 7, tzinfo=datetime.timezone.utc)
    assert default_output(stamp) == os.path.join('runs', '20250304T050607Z')
    ns = recorder.build_parser().parse_args(['/a', 'b', '-o', 'x', '--compression-format', 'lz4',
                                            '--use-sim-time', '--fail-on-loss', '--overwrite'])
    values = {p.name: p.value for p in recorder.overrides_from_args(ns)}
    assert values == {'topics': ['/a', 'b'], 'output': 'x', 'compression': 'lz4',
                      'use_sim_time': True, 'fail_on_loss': True, 'overwrite': True}
    with pytest.raises(ValueError, match='either -a or a list'):
        recorder.overrides_from_args(recorder.build_parser().parse_args(['-a', '/x']))


def test_bad_output_is_one_line_exit_2(tmp_path, ros_domain_id):
    (tmp_path / 'taken').mkdir()
    (tmp_path / 'taken' / 'taken_0.mcap').write_bytes(b'old')
    proc = _recorder('-o', tmp_path / 'taken')
    assert proc.wait(DEADLINE) == 2
    proc.assert_no_traceback()
    (line,) = proc.output.strip().splitlines()
    assert str(tmp_path / 'taken') in line and 'already exists' in line
    assert (tmp_path / 'taken' / 'taken_0.mcap').read_bytes() == b'old'
    proc = _recorder('-a', '/x', '-o', tmp_path / 'other')
    assert proc.wait(DEADLINE) == 2
    assert proc.output.strip().count('\n') == 0 and 'either -a' in proc.output


# -------------------------------------------------------------------------------------------
# recording a live graph
# -------------------------------------------------------------------------------------------

@pytest.mark.integration
def test_records_every_message_of_every_topic(tmp_path, ros_domain_id):
    """Counts equal what was published, zero loss, bytes/sequences/QoS as offered, SIGINT."""
    from rosbags.highlevel import AnyReader
    n = 300
    out = tmp_path / 'run'
    rec = _recorder('-o', out, '--fail-on-loss')
    talker = _talker(n, 300.0)
    try:
        talker.wait_for_line('talker done', DEADLINE)
        assert talker.wait(DEADLINE) == 0
        assert _stop(rec) == 0
    finally:
        talker.kill_group()
        rec.kill_group()
    for topic in ('/js', '/txt', '/latched', '/late'):
        assert f"Subscribed to topic '{topic}'" in rec.output
    assert sorted(os.listdir(out)) == ['metadata.yaml', 'run_0.mcap']
    with open_bag(out) as reader:
        topics = reader.topics
        assert topics['/js'].count == n and topics['/txt'].count == n
        assert topics['/latched'].count == 1 and topics['/late'].count == 5
        js = list(reader.messages(topics=['/js']))
        assert [m.data for m in js] == [_wire(_expected_js(i)) for i in range(n)]
        assert all(m.publish_time_ns <= m.log_time_ns for m in js)
        late = [m.data for m in reader.messages(topics=['/late'])]
        (latched,) = list(reader.decoded(topics=['/latched']))
        assert latched[1].data == 'latched hello'
        (offer,) = qos_from_yaml(topics['/latched'].qos_yaml)
        assert offer.durability == DurabilityPolicy.TRANSIENT_LOCAL
        assert topics['/js'].type_hash == bag.type_hash('sensor_msgs/msg/JointState')
    from std_msgs.msg import String
    assert late == [_wire(String(data=f'late {i}')) for i in range(5)]
    from mcap.reader import make_reader
    with open(out / 'run_0.mcap', 'rb') as stream:
        seqs = [m.sequence for _, c, m in make_reader(stream).iter_messages(topics=['/txt'])]
    assert seqs == list(range(1, n + 1))
    table = {line.split(']: ')[1].split()[0]: line.split()[-2:]
             for line in rec.lines if ']: /' in line and len(line.split()) >= 5}
    assert table['/js'] == [str(n), '0'] and table['/txt'] == [str(n), '0']
    with AnyReader([out]) as reader:  # an independent reader decodes every message
        decoded = sum(1 for c, _, raw in reader.messages()
                      if reader.deserialize(raw, c.msgtype) is not None)
    assert decoded == sum(t.count for t in topics.values())


@pytest.mark.integration
def test_sigkill_then_recover_gets_everything_flushed(tmp_path, ros_domain_id):
    n = 200
    out = tmp_path / 'crash'
    rec = _recorder('/js', '/txt', '-o', out, '--ros-args', '-p', 'flush_period:=0.2')
    talker = _talker(n, 400.0, hold=True, late=False)
    try:
        talker.wait_for_line('talker done', DEADLINE)
        # wait (bounded) until the flushed part of the file holds every message
        deadline = time.monotonic() + DEADLINE
        while True:
            shutil.copy(out / 'crash_0.mcap', tmp_path / 'copy.mcap')
            shutil.rmtree(tmp_path / 'probe', ignore_errors=True)
            if recover(tmp_path / 'copy.mcap', tmp_path / 'probe').messages >= 2 * n:
                break
            assert time.monotonic() < deadline, 'recorder never flushed everything'
            time.sleep(0.05)
        rec.popen.send_signal(signal.SIGKILL)
        rec.wait(DEADLINE)
    finally:
        talker.kill_group()
        rec.kill_group()
    assert not (out / 'metadata.yaml').exists()
    with pytest.raises(BagError, match='truncated'):
        open_bag(out)
    stats = recover(out, tmp_path / 'fixed')
    assert not stats.complete and stats.messages == 2 * n
    with open_bag(tmp_path / 'fixed') as reader:
        js = [m.data for m in reader.messages(topics=['/js'])]
        assert reader.topics['/txt'].count == n
    assert js == [_wire(_expected_js(i)) for i in range(n)]


@pytest.mark.integration
def test_sim_time_stamps_come_from_clock(tmp_path, ros_domain_id):
    n = 100
    out = tmp_path / 'sim'
    rec = _recorder('/js', '/clock', '-o', out, '--use-sim-time')
    talker = _talker(n, 200.0, clock=True, late=False, txt=False)
    try:
        talker.wait_for_line('talker done', DEADLINE)
        assert talker.wait(DEADLINE) == 0
        code = _stop(rec, signal.SIGTERM)  # SIGTERM closes the bag as cleanly as SIGINT
    finally:
        talker.kill_group()
        rec.kill_group()
    assert code == 0 and (out / 'metadata.yaml').exists()
    clock_values = {100 * 10 ** 9 + i * 10 ** 6 for i in range(n)}
    with open_bag(out) as reader:
        stamps = [m.log_time_ns for m in reader.messages(topics=['/js'])]
        assert len(stamps) == n
    assert all(s == 0 or s in clock_values for s in stamps)  # 0: before the first /clock
    assert sum(s in clock_values for s in stamps) >= n // 2


@pytest.mark.integration
def test_realtime_mode_schedules_below_the_loop_and_records_everything(tmp_path, ros_domain_id):
    """``mode:=realtime``: the writing thread and the DDS receive threads at SCHED_FIFO 1 (root
    here), and nothing is lost; a bad mode or priority is one line, exit 2."""
    n = 300
    out = tmp_path / 'run'
    rec = _recorder('-o', out, '--fail-on-loss', '--ros-args', '-p', 'mode:=realtime')
    talker = _talker(n, 300.0)
    try:
        talker.wait_for_line('talker done', DEADLINE)
        assert talker.wait(DEADLINE) == 0
        rec.wait_for_line('realtime: SCHED_FIFO priority 1 for the', DEADLINE)
        from exo_graph.realtime import receive_threads
        receivers = receive_threads(f'/proc/{rec.popen.pid}/task')
        policies = {tid: os.sched_getscheduler(tid) for tid in receivers}
        assert _stop(rec) == 0
    finally:
        talker.kill_group()
        rec.kill_group()
    assert receivers
    if os.geteuid() == 0:
        assert 'realtime: SCHED_FIFO priority 1 (the thread)' in rec.output
        assert set(policies.values()) == {os.SCHED_FIFO}
    with open_bag(out) as reader:
        assert reader.topics['/js'].count == n and reader.topics['/txt'].count == n
    bad = _recorder('-o', tmp_path / 'other', '--ros-args', '-p', 'mode:=fast')
    assert bad.wait(DEADLINE) == 2
    bad.assert_no_traceback()
    assert "parameter mode: 'fast' is not one of lockstep, realtime" in bad.output
    bad = _recorder('-o', tmp_path / 'third', '--ros-args', '-p', 'rt_priority:=120')
    assert bad.wait(DEADLINE) == 2
    bad.assert_no_traceback()
    assert 'parameter rt_priority: expected 0..99, got 120' in bad.output
