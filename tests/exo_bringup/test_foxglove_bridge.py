"""Tests of ``ros2 run exo_bringup foxglove_bridge`` (launch_testing style) and of its schemas.

* The advertised ``ros2msg`` schemas (rosbag2's definitions, :mod:`exo_bag.interfaces`, tested
  there) decode rclpy's CDR with mcap_ros2's and rosbags' decoders.
* Integration tests: each starts processes on its own ROS_DOMAIN_ID (a small talker, this file
  run as a script, or the real lockstep graph), the bridge on 127.0.0.1 and an ephemeral port, and
  a WebSocket client written here on the standard library (``websockets`` is not installed;
  foxglove-sdk has no client) that speaks ``foxglove.sdk.v1``. Readiness is by discovery and
  first messages, never fixed sleeps; each process is stopped with SIGINT and must exit 0 without
  a traceback.
* Lichtblick's decoders (``tests/tools/npm/lichtblick``, pinned): node parses every advertised
  schema and decodes a message of it.

Run the talker by hand: ``python tests/exo_bringup/test_foxglove_bridge.py talker [--big]``.
"""

import base64
import json
import math
import os
from pathlib import Path
import re
import shutil
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from types import SimpleNamespace

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'support'))

from foxglove_client import FoxgloveClient, WsClient  # noqa: E402
from exo_bag.interfaces import full_type, message_definition  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent.parent
LICHTBLICK = ROOT / 'tests' / 'tools' / 'npm' / 'lichtblick'
#: The line between two definitions of a concatenated ``ros2msg`` text (rosbag2's).
SEPARATOR = '=' * 80 + '\n'
#: Deadline of any single wait on the processes (s); generous for a loaded 2-core machine.
WAIT_S = 60.0


def _sections(text):
    """``[(name, body)]`` of a concatenated definition (the root's name is None)."""
    parts = text.split(SEPARATOR)
    out = [(None, parts[0])]
    for part in parts[1:]:
        head, _, body = part.partition('\n')
        assert head.startswith('MSG: '), head
        out.append((head[5:], body))
    return out


def test_a_client_channel_names_a_message_type_in_either_form():
    from exo_bag.errors import BagError
    from exo_bringup.foxglove_bridge import message_type
    assert message_type('std_msgs/String') == 'std_msgs/msg/String'
    assert message_type('std_msgs/msg/String') == 'std_msgs/msg/String'
    with pytest.raises(BagError, match=r'^std_srvs/srv/Trigger: not a message type'):
        message_type('std_srvs/srv/Trigger')
    for bad in ('String', 'a/b/c/d', '/String', ''):
        with pytest.raises(BagError, match='not a ROS interface type name'):
            message_type(bad)


GRAPH_TYPES = ['rosgraph_msgs/msg/Clock', 'sensor_msgs/msg/JointState', 'std_msgs/msg/String',
               'std_msgs/msg/Float64MultiArray', 'trajectory_msgs/msg/JointTrajectory',
               'diagnostic_msgs/msg/DiagnosticArray', 'rcl_interfaces/msg/ParameterEvent',
               'exo_msgs/msg/ControllerState', 'exo_msgs/msg/GaitMode']


def _sample_messages():
    """One populated message of each type of the graph (rclpy classes)."""
    from builtin_interfaces.msg import Duration, Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rcl_interfaces.msg import Parameter, ParameterEvent, ParameterType, ParameterValue
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
    stamp = Time(sec=3, nanosec=250_000_000)
    js = JointState(name=['left_knee_fe', 'right_knee_fe'], position=[0.5, -0.25],
                    velocity=[1.5, 2.0], effort=[-3.0, 4.125])
    js.header.stamp, js.header.frame_id = stamp, 'pelvis'
    fma = Float64MultiArray(data=[1.0, -2.5, 1e-300])
    fma.layout.dim = [MultiArrayDimension(label='q_d,qdot_d,q', size=3, stride=3)]
    traj = JointTrajectory(joint_names=['a', 'b'], points=[JointTrajectoryPoint(
        positions=[0.1, 0.2], velocities=[0.3, 0.4], accelerations=[0.5, 0.6],
        time_from_start=Duration(sec=0, nanosec=1_000_000))])
    traj.header.stamp = stamp
    diag = DiagnosticArray(status=[DiagnosticStatus(level=DiagnosticStatus.WARN, name='sim',
                                                    message='late', hardware_id='exo',
                                                    values=[KeyValue(key='k', value='v')])])
    diag.header.stamp = stamp
    event = ParameterEvent(stamp=stamp, node='/mfanftsmc_left_knee_fe', changed_parameters=[
        Parameter(name='gain_kp', value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                      double_value=1.625))])
    from exo_msgs.msg import ControllerState, GaitMode
    state = ControllerState(joint='left_knee_fe', q_d=0.5, qdot_d=-1.25, tau=12.5, e_hat=1e-300)
    state.header.stamp = stamp
    gait_mode = GaitMode(stamp=stamp, mode='transition', switch_time=4.001,
                         transient_end=5.001)
    return {'rcl_interfaces/msg/ParameterEvent': event,
            'exo_msgs/msg/ControllerState': state, 'exo_msgs/msg/GaitMode': gait_mode,
            'rosgraph_msgs/msg/Clock': Clock(clock=stamp), 'sensor_msgs/msg/JointState': js,
            'std_msgs/msg/String': String(data='fast'),
            'std_msgs/msg/Float64MultiArray': fma, 'trajectory_msgs/msg/JointTrajectory': traj,
            'diagnostic_msgs/msg/DiagnosticArray': diag}


def _plain(msg):
    """A ROS message as plain data (what a JSON decode of it should equal)."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {name: _plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, bytes):
        return msg[0] if len(msg) == 1 else list(msg)
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ('array', 'ndarray'):
        return [_plain(v) for v in msg]
    return _nan_free(msg)


def _nan_free(value):
    """
    ``value``, with a NaN or infinite float as the string 'nan', 'inf' or '-inf'.

    NaN != NaN would fail equal data, and JSON (the Lichtblick decoder's output) has neither;
    decode.mjs names them the same way.
    """
    if isinstance(value, float) and not math.isfinite(value):
        return 'nan' if math.isnan(value) else ('inf' if value > 0 else '-inf')
    return value


def _mcap_decoded_plain(obj):
    """mcap_ros2's decoded object as plain data."""
    if hasattr(obj, '__slots__') and not isinstance(obj, (str, bytes)):
        return {name: _mcap_decoded_plain(getattr(obj, name)) for name in obj.__slots__}
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    if isinstance(obj, (list, tuple)):
        return [_mcap_decoded_plain(v) for v in obj]
    if isinstance(obj, SimpleNamespace):
        return {name: _mcap_decoded_plain(v) for name, v in vars(obj).items()}
    return _nan_free(obj)


def _decode_mcap(type_name, text, data):
    """Decode CDR ``data`` with mcap_ros2's public decoder for the ``ros2msg`` schema ``text``."""
    from mcap.records import Schema
    from mcap_ros2.decoder import DecoderFactory
    schema = Schema(id=1, data=text.encode() if isinstance(text, str) else text,
                    encoding='ros2msg', name=type_name)
    return DecoderFactory().decoder_for('cdr', schema)(data)


@pytest.mark.parametrize('type_name', GRAPH_TYPES)
def test_schema_decodes_rclpy_cdr_with_mcap_ros2_and_rosbags(type_name):
    from rclpy.serialization import serialize_message
    from rosbags.typesys import get_types_from_msg, get_typestore, Stores
    msg = _sample_messages()[type_name]
    data = serialize_message(msg)
    text = message_definition(type_name)
    decoded = _mcap_decoded_plain(_decode_mcap(type_name, text, data))
    assert decoded == _plain(msg)
    # rosbags reads each section of the concatenation as its own .msg: the same field
    # definitions as its own Jazzy type store has
    parsed = {}
    for name, body in _sections(text):
        parsed.update(get_types_from_msg(body, full_type(name or type_name)))
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for name, (consts, fields) in parsed.items():
        if name.startswith('exo_msgs/'):
            continue  # the project's own types: not in Jazzy's type store (decoded above)
        assert [f[0] for f in fields] == [f[0] for f in jazzy.fielddefs[name][1]], name
        assert fields == list(jazzy.fielddefs[name][1]), name


# ------------------------------------------------------------------------------------------
# A Foxglove WebSocket client on the standard library
# ------------------------------------------------------------------------------------------

def _stamp_ns(cdr):
    """header.stamp (or a Clock's time) of a CDR message whose first field is a Time."""
    sec, nanosec = struct.unpack_from('<iI', cdr, 4)
    return sec * 1_000_000_000 + nanosec


# ------------------------------------------------------------------------------------------
# Processes
# ------------------------------------------------------------------------------------------

def _ros2(*args):
    return [sys.executable, '-m', 'ros2_lite.cli', *args]


def start_bridge(*params, name='bridge'):
    """The bridge with ``-p`` ``params`` (port 0: ephemeral) and its port, once it serves."""
    from procs import Process
    cmd = _ros2('run', 'exo_bringup', 'foxglove_bridge', '--ros-args', '-p', 'port:=0')
    for p in params:
        cmd += ['-p', p]
    proc = Process(cmd, name=name, new_session=True)
    line = proc.wait_for_line(r'serving \d+ topics on ws://127\.0\.0\.1:\d+ ', timeout=WAIT_S)
    return proc, int(re.search(r'ws://127\.0\.0\.1:(\d+) ', line).group(1))


def start_talker(*args):
    from procs import Process
    proc = Process([sys.executable, __file__, 'talker', *args], name='talker', new_session=True)
    proc.wait_for_line(r'^talker: publishing', timeout=WAIT_S)
    return proc


def stop_ok(proc, timeout=30.0):
    """SIGINT, exit 0, no traceback."""
    code = proc.stop(timeout=timeout)
    assert code == 0, f'{proc.name} exited {code}:\n{proc.output[-3000:]}'
    proc.assert_no_traceback()
    return code


def stop_all_ok(*procs):
    """:func:`stop_ok` each of ``procs`` in turn; whatever happens, none is left running."""
    try:
        for proc in procs:
            stop_ok(proc)
    finally:
        for proc in procs:
            proc.kill_group()


class RawCounter:
    """
    Every sample of a topic, by its writer's sequence number (reliable, transient local, keep all).

    A thread takes them from a subscription that no executor spins (as the simulator's command
    intake does): about 20 us a sample, so it keeps up with 1 kHz on a loaded machine, where an
    executor's callbacks fell behind until the reader's history was full and samples were lost.
    """

    def __init__(self, domain_id, topic, msg_type):
        import rclpy
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('test_counter', context=self.context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.sub = self.node.create_subscription(msg_type, topic, lambda _: None, qos, raw=True)
        self.sequence_numbers = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._take, daemon=True)
        self._thread.start()

    def _take(self):
        handle, msg_type = self.sub.handle, self.sub.msg_type
        while not self._stop.is_set():
            with handle:
                item = handle.take_message(msg_type, True)
                while item is not None:
                    self.sequence_numbers.add(item[1]['publication_sequence_number'])
                    item = handle.take_message(msg_type, True)
            time.sleep(0.001)

    def wait_for(self, count, timeout=WAIT_S):
        deadline = time.monotonic() + timeout
        while len(self.sequence_numbers) < count:
            assert time.monotonic() < deadline, \
                f'{len(self.sequence_numbers)} of {count} samples within {timeout} s'
            time.sleep(0.02)

    def close(self):
        self._stop.set()
        self._thread.join(timeout=5)
        self.node.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


def _cpu_s(pid):
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def _tcp_send_queue(local_port, remote_port):
    """Bytes queued for sending on the 127.0.0.1 TCP connection local_port -> remote_port."""
    for line in Path('/proc/net/tcp').read_text().splitlines()[1:]:
        fields = line.split()
        local, remote, queues = fields[1], fields[2], fields[4]
        if int(local.split(':')[1], 16) == local_port and \
                int(remote.split(':')[1], 16) == remote_port:
            return int(queues.split(':')[0], 16)
    return None


# ------------------------------------------------------------------------------------------
# Integration tests
# ------------------------------------------------------------------------------------------

integration = pytest.mark.integration


@integration
def test_bridge_serves_decodable_messages_parameters_and_the_sdk_subprotocol(ros_domain_id):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from exo_graph import contract
    from exo_graph import dds
    talker = start_talker()
    bridge, port = start_bridge()
    clients = []
    try:
        # the WebSocket listener and every other socket the bridge reads are on loopback
        # (ros2 run execs the node: the process is the bridge)
        listening = [s for s in dds.process_sockets(bridge.popen.pid) if s.listening]
        assert ('tcp', '127.0.0.1', port) in {(s.protocol, s.address, s.port) for s in listening}
        assert [s for s in listening if not s.loopback and not s.protocol.startswith('udp')] \
            == [], listening
        # the SDK accepts only its own subprotocols: an old foxglove.websocket.v1 client is refused
        old = WsClient(port, subprotocol='foxglove.websocket.v1')
        clients.append(old)
        assert ' 400 ' in old.status_line, old.status_line
        client = FoxgloveClient(port)
        clients.append(client)
        assert client.info['capabilities'] == ['parameters', 'parametersSubscribe']
        assert 'clientPublish' not in client.info['capabilities']
        from exo_bringup.foxglove_bridge import KNOWN_TOPICS
        assert set(KNOWN_TOPICS) <= set(client.channels)
        js = client.channels[contract.JOINT_STATES_TOPIC]
        assert (js['encoding'], js['schemaName'], js['schemaEncoding']) == \
            ('cdr', 'sensor_msgs/msg/JointState', 'ros2msg')
        assert js['schema'] == message_definition('sensor_msgs/msg/JointState')
        client.subscribe(contract.JOINT_STATES_TOPIC, contract.MODE_TOPIC, contract.CLOCK_TOPIC)
        got = {}
        deadline = time.monotonic() + WAIT_S
        while len(got) < 3 or len(got[contract.JOINT_STATES_TOPIC]) < 20:
            assert time.monotonic() < deadline, f'within {WAIT_S} s got only {sorted(got)}'
            topic, log_time, cdr = client.next_message()
            got.setdefault(topic, []).append((log_time, cdr))
        # the advertised schema decodes what the bridge forwards, as rclpy reads it
        for log_time, cdr in got[contract.JOINT_STATES_TOPIC]:
            mine = _decode_mcap(js['schemaName'], js['schema'], cdr)
            ref = deserialize_message(cdr, JointState)
            assert list(mine.name) == list(ref.name) and len(ref.name) == 12
            assert list(mine.position) == list(ref.position)
            assert _stamp_ns(cdr) == ref.header.stamp.sec * 10**9 + ref.header.stamp.nanosec
            # log time: the publisher's source timestamp (its wall clock, as is this stamp)
            assert abs(log_time - _stamp_ns(cdr)) < 1e9
        stamps = [_stamp_ns(c) for _, c in got[contract.JOINT_STATES_TOPIC]]
        assert stamps == sorted(set(stamps)), 'the newest sample each time, never one again'
        mode = client.channels[contract.MODE_TOPIC]
        assert _decode_mcap(mode['schemaName'], mode['schema'],
                            got[contract.MODE_TOPIC][0][1]).mode == 'slow'   # latched
        clock = client.channels[contract.CLOCK_TOPIC]
        assert _decode_mcap(clock['schemaName'], clock['schema'],
                            got[contract.CLOCK_TOPIC][0][1]).clock.sec > 0

        # parameters: get all (a node not read yet is left out: ask until both have answered)
        deadline = time.monotonic() + WAIT_S
        params = client.get_parameters()
        while not {'/test_talker.gain', '/foxglove_bridge.rate_hz'} <= set(params) \
                and time.monotonic() < deadline:
            params = client.get_parameters()
        assert params['/test_talker.gain'] == 2.5
        assert params['/test_talker.label'] == 'talker'
        assert params['/foxglove_bridge.rate_hz'] == 100.0
        assert params['/foxglove_bridge.host'] == '127.0.0.1'
        assert params['/foxglove_bridge.client_publish'] is False
        assert client.get_parameters(['/test_talker.gain', '/nosuch.node'], 'some') == \
            {'/test_talker.gain': 2.5}
        # set is refused: the values come back unchanged, with a warning status
        client.send_json({'op': 'setParameters', 'id': 'set',
                          'parameters': [{'name': '/test_talker.gain', 'value': 9.0}]})
        reply = client.next_json('parameterValues')
        assert reply['id'] == 'set' and reply['parameters'][0]['value'] == 2.5, reply
        status = [m for m in client.others if m.get('op') == 'status'] or \
            [client.next_json('status')]
        assert 'read-only' in status[0]['message'] and status[0]['level'] == 1
        assert client.get_parameters(['/test_talker.gain'], 'again') == {'/test_talker.gain': 2.5}
        bridge.wait_for_line(r"refusing to set 1 parameter\(s\) \('/test_talker.gain'\)")
    finally:
        for c in clients:
            c.close()
        for proc in (bridge, talker):
            proc.send_signal(signal.SIGINT)
    stop_all_ok(bridge, talker)
    assert re.search(r'forwarded \d+ messages \(.*/joint_states \d+', bridge.output)


@integration
@pytest.mark.parametrize('rate_hz', [None, 25.0])
def test_decimated_rate_over_a_window_of_the_publishers_time(ros_domain_id, rate_hz):
    """The talker stamps its 1 kHz /joint_states with its own clock: count over 2 s of it."""
    from exo_graph import contract
    talker = start_talker()
    bridge, port = start_bridge(*([f'rate_hz:={rate_hz}'] if rate_hz else []))
    rate = rate_hz or 100.0
    try:
        client = FoxgloveClient(port)
        client.subscribe(contract.JOINT_STATES_TOPIC)
        first = _stamp_ns(client.next_message()[2])
        start, window = first + 500_000_000, 2_000_000_000   # 0.5 s in, 2 s of stamps
        inside = []
        while True:
            stamp = _stamp_ns(client.next_message()[2])
            if stamp >= start + window:
                break
            if stamp >= start:
                inside.append(stamp)
        client.close()
        expected = rate * window / 1e9
        print(f'rate {rate:g} Hz: {len(inside)} messages in 2 s of the talker\'s stamps '
              f'(expected {expected:.0f})')
        # never more than rate_hz a second (the decimation); at least half of it on a busy machine
        assert len(inside) <= 1.05 * expected + 2, len(inside)
        assert len(inside) >= 0.5 * expected, len(inside)
    finally:
        bridge.send_signal(signal.SIGINT)
        talker.send_signal(signal.SIGINT)
    stop_all_ok(bridge, talker)
    published = int(re.search(r'published (\d+) /joint_states', talker.output).group(1))
    assert published > 1000, talker.output


@integration
@pytest.mark.parametrize('enabled', [False, True])
def test_client_publish_is_refused_unless_enabled(ros_domain_id, enabled):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    from graph import Observer
    from exo_graph import contract
    from exo_graph import qos as graph_qos
    from exo_bringup.foxglove_bridge import CLIENTS_NODE
    obs = Observer(ros_domain_id)
    obs.record(contract.INTENTION_TOPIC, String, graph_qos.INTENTION_QOS)
    params = [f'topics:=[{contract.INTENTION_TOPIC}]']
    params += ['client_publish:=true'] if enabled else []
    bridge, port = start_bridge(*params)
    cdr = serialize_message(String(data='fast'))

    def bridge_publishers():
        return [i for i in obs.node.get_publishers_info_by_topic(contract.INTENTION_TOPIC)
                if i.node_name == CLIENTS_NODE]
    try:
        client = FoxgloveClient(port)
        assert ('clientPublish' in client.info['capabilities']) is enabled
        assert client.info.get('supportedEncodings', []) == (['cdr'] if enabled else [])
        client.send_json({'op': 'advertise', 'channels': [
            {'id': 7, 'topic': contract.INTENTION_TOPIC, 'encoding': 'cdr',
             'schemaName': 'std_msgs/msg/String'},
            {'id': 8, 'topic': contract.JOINT_STATES_TOPIC, 'encoding': 'cdr',
             'schemaName': 'std_msgs/msg/String'}]})
        if enabled:
            bridge.wait_for_line(r'client \d+ publishes on /gait/intention '
                                 r'\(std_msgs/msg/String, cdr\)')
            bridge.wait_for_line(r"refusing '/joint_states' .*the topic has type "
                                 r'sensor_msgs/msg/JointState')
            obs.wait_until(bridge_publishers, WAIT_S, 'the bridge\'s publisher')
            # the topic is volatile: send until the bridge's writer has matched the observer
            deadline = time.monotonic() + WAIT_S
            while not obs.get(contract.INTENTION_TOPIC):
                assert time.monotonic() < deadline, 'no intention reached the observer'
                client.send_binary(b'\x01' + struct.pack('<I', 7) + cdr)
                try:
                    obs.wait_until(lambda: obs.get(contract.INTENTION_TOPIC), 0.5)
                except AssertionError:
                    pass
            assert {m.data for m in obs.get(contract.INTENTION_TOPIC)} == {'fast'}
            assert 'client_publish is true: any WebSocket client' in bridge.output
        else:
            status = client.next_json('status')
            assert status['level'] == 2 and 'clientPublish' in status['message'], status
            client.send_binary(b'\x01' + struct.pack('<I', 7) + cdr)
            status = client.next_json('status')   # the server handled (refused) the message
            assert status['level'] == 2 and 'channel' in status['message'].lower(), status
            # nothing reached ROS: no publisher of the bridge on the topic, no message
            assert client.get_parameters(['/foxglove_bridge.client_publish']) == \
                {'/foxglove_bridge.client_publish': False}
            assert bridge_publishers() == [] and obs.get(contract.INTENTION_TOPIC) == []
        client.close()
    finally:
        bridge.send_signal(signal.SIGINT)
        obs.close()
    stop_all_ok(bridge)


@integration
def test_a_client_that_stops_reading_changes_nothing_for_the_publishers(ros_domain_id):
    from sensor_msgs.msg import JointState
    from exo_graph import contract
    counter = RawCounter(ros_domain_id, contract.JOINT_STATES_TOPIC, JointState)
    talker = start_talker('--big')
    bridge, port = start_bridge()
    try:
        # the stalled client: a 4 KB receive buffer, subscribed to everything, never reads
        stalled = FoxgloveClient(port, rcvbuf=4096)
        assert '/test/big' in stalled.channels, sorted(stalled.channels)
        stalled.subscribe('/test/big', contract.JOINT_STATES_TOPIC, contract.CLOCK_TOPIC)
        reader = FoxgloveClient(port)
        reader.subscribe(contract.JOINT_STATES_TOPIC)
        # readiness by observation: the server's send queue to the stalled client fills up
        mine = stalled.sock.getsockname()[1]
        deadline = time.monotonic() + WAIT_S
        while (_tcp_send_queue(port, mine) or 0) < 1_000_000:
            assert time.monotonic() < deadline, 'the stalled client\'s queue never filled'
            reader.next_message()
        queued = _tcp_send_queue(port, mine)
        # the other client is still served at the decimated rate: 2 s of the talker's stamps
        first = _stamp_ns(reader.next_message()[2])
        n = 0
        while _stamp_ns(reader.next_message()[2]) < first + 2_000_000_000:
            n += 1
        assert n >= 100, f'{n} messages in 2 s for the reading client'
        cpu0, t0 = _cpu_s(bridge.popen.pid), time.monotonic()
        first = _stamp_ns(reader.next_message()[2])
        while _stamp_ns(reader.next_message()[2]) < first + 2_000_000_000:
            pass
        cpu = (_cpu_s(bridge.popen.pid) - cpu0) / (time.monotonic() - t0)
        print(f'stalled client: {queued} bytes queued by the server; the reader got {n} '
              f'messages in 2 s; bridge CPU {100 * cpu:.0f} % of a core')
        reader.close()
        talker.send_signal(signal.SIGINT)
        talker.wait_for_line(r'talker: published \d+ /joint_states')
        published = int(re.search(r'published (\d+) /joint_states', talker.output).group(1))
        # every sample the talker published reached another subscriber: DDS was not held up
        assert 'talker: acknowledged: True' in talker.output, talker.output
        # every sample once, by the writer's sequence numbers 1..published
        counter.wait_for(published)
        assert counter.sequence_numbers == set(range(1, published + 1))
        # a shutdown with the stalled client still connected: bounded, exit 0
        t_stop = time.monotonic()
        stop_ok(bridge, timeout=30.0)
        print(f'bridge stopped in {time.monotonic() - t_stop:.1f} s with the stalled client')
        stalled.close()
        assert talker.wait() == 0
        talker.assert_no_traceback()
    finally:
        bridge.kill_group()
        talker.kill_group()
        counter.close()


def _lichtblick_decode(samples, tmp_path):
    """Run tests/tools/npm/lichtblick/decode.mjs on samples; ``{topic: result}``."""
    node = shutil.which('node')
    if node is None:
        pytest.skip('node (Node.js) is not installed: the Lichtblick decoder check needs it')
    assert (LICHTBLICK / 'node_modules' / '@lichtblick' / 'rosmsg').is_dir(), \
        f'{LICHTBLICK}/node_modules is missing: run `npm ci --prefix {LICHTBLICK}` ' \
        '(scripts/setup.sh --tests)'
    path = tmp_path / 'samples.json'
    path.write_text(json.dumps(samples), encoding='utf-8')
    out = subprocess.run([node, str(LICHTBLICK / 'decode.mjs'), str(path)], cwd=LICHTBLICK,
                         capture_output=True, text=True, timeout=WAIT_S, check=False)
    assert out.returncode == 0, out.stderr
    results = {}
    for line in out.stdout.splitlines():
        result = json.loads(line)
        results[result['topic']] = result
    return results


def _close(a, b):
    """Equal, floats to the last bit, a Lichtblick-decoded value and a plain rclpy one.

    Lichtblick's reader gives a ``builtin_interfaces`` Time or Duration as ``{sec, nsec}``
    (its rostime convention), not ``{sec, nanosec}``.
    """
    if isinstance(b, dict) and set(b) == {'sec', 'nanosec'} and isinstance(a, dict) \
            and set(a) == {'sec', 'nsec'}:
        a = {'sec': a['sec'], 'nanosec': a['nsec']}
    if isinstance(b, dict):
        return isinstance(a, dict) and a.keys() == b.keys() and all(_close(a[k], b[k]) for k in b)
    if isinstance(b, list):
        return isinstance(a, list) and len(a) == len(b) and all(map(_close, a, b))
    if isinstance(b, float):
        return isinstance(a, (int, float)) and (a == b or (math.isnan(a) and math.isnan(b)))
    if isinstance(b, bool):
        return a is b
    if isinstance(b, int):
        return int(a) == b   # 64-bit integers come back as strings
    return a == b


@integration
def test_lichtblick_parses_every_advertised_schema_and_decodes_a_message(ros_domain_id,
                                                                         tmp_path):
    from rclpy.serialization import serialize_message
    bridge, port = start_bridge('discovery_timeout:=0.5')
    try:
        client = FoxgloveClient(port)
        channels = list(client.channels.values())
        client.close()
    finally:
        bridge.send_signal(signal.SIGINT)
    stop_all_ok(bridge)
    messages = _sample_messages()
    assert {ch['schemaName'] for ch in channels} <= set(messages), 'add a sample of the new type'
    samples = [{'topic': ch['topic'], 'schemaName': ch['schemaName'], 'schema': ch['schema'],
                'cdr': base64.b64encode(serialize_message(messages[ch['schemaName']])).decode()}
               for ch in channels]
    # the form rosbag2's message_definition_encoding.md shows (MSG: pkg/msg/Name) is what
    # Lichtblick rejects; rosbag2's code, and exo_bag after it, names a type as its field does
    rosbag2_style = message_definition('sensor_msgs/msg/JointState').replace(
        'MSG: std_msgs/Header', 'MSG: std_msgs/msg/Header')
    samples.append({'topic': 'rosbag2 style', 'schemaName': 'sensor_msgs/msg/JointState',
                    'schema': rosbag2_style, 'cdr': samples[0]['cdr']})
    results = _lichtblick_decode(samples, tmp_path)
    assert results.pop('rosbag2 style')['ok'] is False
    assert set(results) == {ch['topic'] for ch in channels}
    for ch in channels:
        result = results[ch['topic']]
        assert result['ok'], result
        expected = _plain(messages[ch['schemaName']])
        assert _close(result['message'], expected), (ch['topic'], result['message'], expected)


@integration
@pytest.mark.slow
def test_real_graph_every_topic_decodes_and_the_run_keeps_its_steps(ros_domain_id, tmp_path):
    """The lockstep graph with the bridge and a client subscribed to every channel."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from graph import launch, Observer
    from sensor_msgs.msg import JointState
    from exo_bag.interfaces import message_class
    from exo_graph import contract
    obs = Observer(ros_domain_id)
    obs.record(contract.JOINT_STATES_TOPIC, JointState,
               QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE),
               raw=True)
    t0 = time.monotonic()
    graph = launch('duration:=3.0', 'wait_for:=test_observer')
    bridge, port = start_bridge()
    samples, counts = {}, {}
    try:
        client = FoxgloveClient(port)
        client.subscribe(*client.channels)
        graph.wait_for_line(r'discovery complete: simulation starts', timeout=300)
        # the graph's parameters, while it runs (a declared gain without a value is left out)
        deadline = time.monotonic() + WAIT_S
        params = {}
        while time.monotonic() < deadline and not {
                '/sim_node.duration', '/gait_node.scenario',
                '/mfanftsmc_right_ankle_fe.max_state_age'} <= set(params):
            params = client.get_parameters()
        assert params['/sim_node.duration'] == 3.0 and params['/gait_node.scenario'] == 'rehab'
        assert params['/mfanftsmc_right_ankle_fe.max_state_age'] == 0.05
        client.sock.settimeout(1.0)
        while graph.popen.poll() is None:
            try:
                topic, _, cdr = client.next_message()
            except (TimeoutError, socket.timeout):
                continue
            counts[topic] = counts.get(topic, 0) + 1
            samples.setdefault(topic, cdr)
        code = graph.wait(timeout=300)
        wall = time.monotonic() - t0
        channels = client.channels
        client.close()
        obs.wait_until(lambda: len(obs.get(contract.JOINT_STATES_TOPIC)) >= 3000, 30,
                       '3000 /joint_states')
    finally:
        bridge.send_signal(signal.SIGINT)
        graph.kill_group()
        obs.close()
    stop_all_ok(bridge)
    assert code == 0, graph.output[-3000:]
    graph.assert_no_traceback()
    assert 'run complete: 3000 steps' in graph.output
    assert len(obs.get(contract.JOINT_STATES_TOPIC)) >= 3000
    print(f'real graph: {wall:.1f} s wall; forwarded per topic: {counts}')
    per_step = [contract.CLOCK_TOPIC, contract.JOINT_STATES_TOPIC,
                contract.effort_command_topic('left_knee_fe'),
                contract.controller_state_topic('left_knee_fe')]
    for topic in per_step + [contract.REFERENCE_TOPIC, contract.MODE_TOPIC]:
        assert topic in samples, (topic, counts)
    for topic in per_step:
        assert counts[topic] < 3000, counts   # decimated
    for topic, cdr in samples.items():
        ch = channels[topic]
        decoded = _mcap_decoded_plain(_decode_mcap(ch['schemaName'], ch['schema'], cdr))
        ref = _plain(deserialize_message(cdr, message_class(ch['schemaName'])))
        assert decoded == ref, topic
    if shutil.which('node'):
        results = _lichtblick_decode(
            [{'topic': t, 'schemaName': channels[t]['schemaName'], 'schema': channels[t]['schema'],
              'cdr': base64.b64encode(c).decode()} for t, c in samples.items()], tmp_path)
        for topic, cdr in samples.items():
            ref = _plain(deserialize_message(cdr, message_class(channels[topic]['schemaName'])))
            assert results[topic]['ok'] and _close(results[topic]['message'], ref), topic


@integration
def test_bad_parameters_exit_2_with_one_line(ros_domain_id):
    from procs import Process
    cases = {
        'rate_hz:=0': r'parameter rate_hz: expected a number > 0 and <= 1000, got 0',
        'rate_hz:=-5.0': r'parameter rate_hz: expected a number > 0 .*got -5\.0',
        'rate_hz:=fast': r"parameter rate_hz: expected a number > 0 .*got 'fast'",
        'topics:=[/no/such/topic]': r"parameter topics: '/no/such/topic': no such topic on "
                                    r'ROS_DOMAIN_ID \d+ after 1 s of discovery',
        'port:=70000': r'parameter port: expected 0\.\.65535, got 70000',
        'client_publish:=maybe': r'parameter client_publish: .*expecting type .BOOL.',
    }
    procs = {}
    for param, _ in cases.items():
        procs[param] = Process(_ros2('run', 'exo_bringup', 'foxglove_bridge', '--ros-args', '-p',
                                     'port:=0', '-p', 'discovery_timeout:=1.0', '-p', param),
                               name=param, new_session=True)
    try:
        for param, pattern in cases.items():
            proc = procs[param]
            assert proc.wait(timeout=WAIT_S) == 2, proc.output
            lines = proc.output.strip().splitlines()
            assert len(lines) == 1 and re.match(r'error: ' + pattern, lines[0]), proc.output
    finally:
        for proc in procs.values():
            proc.kill_group()


# ------------------------------------------------------------------------------------------
# The talker (this file run as a script)
# ------------------------------------------------------------------------------------------

def _talker_main(argv):
    """/clock and /joint_states at 1 kHz, stamped with the wall clock; /gait/mode latched.

    ``--big``: also /test/big, a 16 KB Float64MultiArray at 250 Hz (fills a stalled client's
    queue fast). Parameters ``gain`` (2.5) and ``label`` ('talker'). SIGINT ends it with exit 0
    after the line ``talker: published N /joint_states ...``.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.serialization import serialize_message
    from rclpy.signals import SignalHandlerOptions
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from exo_description.model import ALL_JOINTS
    from exo_graph import contract
    from exo_graph import qos as graph_qos
    from exo_graph.codecs import encode_clock, JointStateCodec
    from exo_graph.runtime import all_acknowledged

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    rclpy.init(args=['talker'], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('test_talker', parameter_overrides=[
        Parameter('gain', Parameter.Type.DOUBLE, 2.5),
        Parameter('label', Parameter.Type.STRING, 'talker')],
        automatically_declare_parameters_from_overrides=True)
    clock = node.create_publisher(Clock, contract.CLOCK_TOPIC, graph_qos.CLOCK_QOS)
    states = node.create_publisher(JointState, contract.JOINT_STATES_TOPIC,
                                   graph_qos.JOINT_STATES_QOS)
    from exo_msgs.msg import GaitMode
    mode = node.create_publisher(GaitMode, contract.MODE_TOPIC, graph_qos.MODE_QOS)
    big = None
    if '--big' in argv:
        big = node.create_publisher(Float64MultiArray, '/test/big', graph_qos.JOINT_STATES_QOS)
        big_cdr = serialize_message(Float64MultiArray(data=[float(i) for i in range(2000)]))
    mode.publish(GaitMode(mode='slow', switch_time=math.nan, transient_end=math.nan))
    # its parameter services answer from a thread; the main loop publishes
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def serve():
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.05)
    threading.Thread(target=serve, daemon=True).start()
    codec = JointStateCodec(ALL_JOINTS)
    zeros = [0.0] * len(ALL_JOINTS)
    count, worst, late = 0, 0.0, 0
    print('talker: publishing', flush=True)
    t0 = next_t = time.monotonic()
    while not stop.is_set():
        now = time.time_ns()
        t = time.perf_counter()
        clock.publish(encode_clock(now))
        states.publish(codec.encode(now, [count * 1e-3] * len(ALL_JOINTS), zeros, zeros))
        worst = max(worst, time.perf_counter() - t)
        if big is not None and count % 4 == 0:
            big.publish(big_cdr)
        count += 1
        next_t += 1e-3
        delay = next_t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -0.05:
            late += 1
            next_t = time.monotonic()
    elapsed = time.monotonic() - t0
    # what is still in flight reaches the reliable readers before the process ends
    acked = all_acknowledged([clock, states], 10.0)
    print(f'talker: acknowledged: {acked}', flush=True)
    print(f'talker: published {count} /joint_states in {elapsed:.2f} s ({count / elapsed:.0f}/s);'
          f' worst publish {worst * 1e6:.0f} us; {late} catch-ups', flush=True)
    sys.stdout.flush()
    os._exit(0)  # no participant teardown (exo_graph.runtime._end_process)


if __name__ == '__main__':
    if sys.argv[1:2] == ['talker']:
        _talker_main(sys.argv[2:])
    raise SystemExit('usage: test_foxglove_bridge.py talker [--big]')
