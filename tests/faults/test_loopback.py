"""Loopback only: what every process of the project listens on (launch_testing style).

With the project's Fast DDS profile (env.sh), the DDS ports of every process are bound to
127.0.0.1. What rmw_fastrtps adds for ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, a UDPv4
transport of its own, keeps two send sockets per process beyond loopback (0.0.0.0 and the
machine's address, ephemeral ports); the tests show that nothing reads them: datagrams sent
there stay in the kernel's queue while the process runs on. Every other bound socket, UDP or a
TCP listener, must be on 127.0.0.1 or ::1: the graph, the recorder, the player and the Ray
processes of a tune. A profile that cannot be used ends a process with one line and exit 2.
"""

import os
import pathlib
import re
import socket
import time

import pytest
from rosgraph_msgs.msg import Clock

from graph import launch, Observer, ros2_run
from procs import Process
from ros2cli import ROS2

from exo_graph import contract
from exo_graph import dds
from exo_graph import qos as graph_qos

pytestmark = pytest.mark.integration

_STARTED = re.compile(r'\[([\w]+)-\d+\]: process started with pid \[(\d+)\]')


def _launched(output):
    return {int(pid): name for name, pid in _STARTED.findall(output)}


def _children(pid):
    """Every descendant of ``pid`` (from /proc)."""
    parent = {}
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                stat = pathlib.Path(f'/proc/{entry}/stat').read_text()
            except OSError:
                continue
            parent[int(entry)] = int(stat.rsplit(')', 1)[1].split()[1])
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def _wide(pid):
    """The sockets of ``pid`` that are bound beyond loopback."""
    return [s for s in dds.process_sockets(pid) if s.listening and not s.loopback]


def _target(sock):
    """Where a datagram for ``sock`` is sent from this machine."""
    if sock.address in ('0.0.0.0', '::'):
        return '127.0.0.1' if sock.protocol == 'udp' else '::1'
    return sock.address


def _assert_beyond_loopback_is_never_read(processes, progress):
    """
    Check every bound inet socket of ``processes`` (pid -> name).

    On loopback, or a UDP socket nothing reads: three datagrams sent to it are still queued
    after ``progress()`` has seen the process go on working.
    """
    probed = {}
    for pid, name in processes.items():
        for sock in _wide(pid):
            assert sock.protocol.startswith('udp'), f'{name} listens on {sock} (TCP, beyond ' \
                                                    'loopback)'
            family = socket.AF_INET if sock.protocol == 'udp' else socket.AF_INET6
            with socket.socket(family, socket.SOCK_DGRAM) as out:
                for _ in range(3):
                    out.sendto(b'RTPS\x02\x03\x01\x0f' + bytes(60), (_target(sock), sock.port))
            probed[(pid, sock.protocol, sock.address, sock.port)] = name
    deadline = time.monotonic() + 30
    while probed:
        queued = {(pid, s.protocol, s.address, s.port) for pid in processes
                  for s in dds.process_sockets(pid) if s.receive_queue > 0}
        if all(key in queued for key in probed):
            break
        assert time.monotonic() < deadline, f'datagrams never queued: {probed}'
        time.sleep(0.02)
    progress()  # the processes went on working meanwhile
    for pid, name in processes.items():
        for sock in _wide(pid):
            key = (pid, sock.protocol, sock.address, sock.port)
            if key in probed:
                assert sock.receive_queue > 0, f'{name} read what arrived at {sock}'
    return probed


def test_the_graph_and_the_recorder_listen_on_loopback_only(ros_domain_id, tmp_path):
    assert os.environ[dds.PROFILE_VARIABLE].endswith(dds.PROFILE_NAME)
    obs = Observer(ros_domain_id)
    obs.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_QOS)
    graph = launch('record:=true', f'bag:={tmp_path / "bag"}')
    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        processes = _launched(graph.output)
        assert sorted(processes.values()) == ['gait_node', 'mfanftsmc_node', 'recorder',
                                              'sim_node']
        start = obs.sim_time()

        def progress():
            obs.wait_until(lambda: obs.sim_time() > start + 0.3, what='0.3 s more sim time')

        probed = _assert_beyond_loopback_is_never_read(processes, progress)
        # rmw_fastrtps's own UDPv4 transport: its send sockets, at most two per process
        per_process = {name: sum(1 for k, n in probed.items() if n == name)
                       for name in processes.values()}
        assert all(count <= 2 for count in per_process.values()), per_process
        # the domain's RTPS ports are all on loopback (a send socket's ephemeral port may
        # equal one of them by chance: dds.applied_profile_missing tells them apart)
        for pid, name in processes.items():
            wide = {s.port for s in _wide(pid)}
            assert dds.applied_profile_missing(ros_domain_id, wide, dds.ephemeral_ports()) \
                == [], name
        assert graph.stop() == 0
    finally:
        graph.kill_group()
        obs.close()
    graph.assert_no_traceback()


def test_the_player_listens_on_loopback_only(ros_domain_id, tmp_path):
    from exo_control import experiment
    assert experiment.main(['--duration', '0.2', '--out', str(tmp_path), '--quiet']) == 0
    obs = Observer(ros_domain_id)
    obs.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_QOS)
    player = ros2_run('player', 'exo_bag', 'player', str(tmp_path / 'run.mcap'), '--loop',
                      '--match-timeout', '0')
    try:
        obs.wait_until(lambda: obs.get(contract.CLOCK_TOPIC), what='the played /clock')
        seen = len(obs.get(contract.CLOCK_TOPIC))

        def progress():
            obs.wait_until(lambda: len(obs.get(contract.CLOCK_TOPIC)) > seen + 100,
                           what='100 more played /clock messages')

        _assert_beyond_loopback_is_never_read({player.popen.pid: 'player'}, progress)
        assert player.stop() == 0
    finally:
        player.kill_group()
        obs.close()
    player.assert_no_traceback()


def test_a_tunes_ray_processes_listen_on_loopback_only(tmp_path):
    tune = Process(ROS2 + ['run', 'exo_control', 'tune', '--controller', 'mfc', '--trials',
                    '12', '--workers', '1', '--duration', '0.5', '--switch-at', '0.25',
                    '--seed', '3', '--out', str(tmp_path / 'tune')], name='tune',
                   new_session=True)
    try:
        tune.wait_for_line(r'trial 2/12')  # Ray is up and has run trials
        ray = [p for p in _children(tune.popen.pid)]
        listening = {}
        for pid in ray + [tune.popen.pid]:
            try:
                listening[pid] = [s for s in dds.process_sockets(pid) if s.listening]
            except OSError:
                continue  # a process that ended meanwhile
        assert sum(len(v) for v in listening.values()) > 0, 'no Ray process listens at all?'
        wide = {pid: [str(s) for s in socks if not s.loopback]
                for pid, socks in listening.items()}
        assert not any(wide.values()), wide
        code = tune.wait(timeout=600)
    finally:
        tune.kill_group()
    assert code == 0, tune.output[-2000:]
    assert 'Traceback' not in tune.output


@pytest.mark.parametrize('case', ['missing', 'malformed', 'wide', 'refused'])
def test_a_profile_that_cannot_be_used_ends_a_node_with_one_line_and_exit_2(
        ros_domain_id, tmp_path, case):
    shipped = pathlib.Path(os.environ[dds.PROFILE_VARIABLE]).read_text()
    path = tmp_path / f'{case}.xml'
    if case == 'malformed':
        path.write_text(shipped.replace('</dds>', ''))
    elif case == 'wide':
        path.write_text(shipped.replace('<address>127.0.0.1</address>',
                                        '<address>0.0.0.0</address>'))
    elif case == 'refused':  # well-formed and loopback, but Fast DDS rejects the element
        path.write_text(shipped.replace('<useBuiltinTransports>false</useBuiltinTransports>',
                                        '<useBuiltinTransports>false</useBuiltinTransports>'
                                        '<notAnRtpsSetting>1</notAnRtpsSetting>'))
    env = dict(os.environ, **{dds.PROFILE_VARIABLE: str(path)})
    node = Process(ROS2 + ['run', 'exo_gait', 'gait_node'], name='gait', env=env)
    assert node.wait(timeout=60) == 2, node.output
    ours = [ln for ln in node.output.splitlines() if ln.startswith('error: ')]
    assert len(ours) == 1 and str(path) in ours[0], node.output
    expected = {'missing': 'cannot read the DDS profile',
                'malformed': 'is not well-formed XML',
                'wide': "allows '0.0.0.0', which is not a loopback address",
                'refused': 'Fast DDS did not apply the DDS profile: this process listens on udp '
                           '0.0.0.0:'}[case]
    assert expected in ours[0], ours[0]
    assert 'Traceback' not in node.output
    # the recorder and the CLI refuse it the same way
    rec = Process(ROS2 + ['run', 'exo_bag', 'recorder', '-a', '-o', str(tmp_path / 'bag')],
                  name='recorder', env=env)
    assert rec.wait(timeout=60) == 2 and not (tmp_path / 'bag').exists(), rec.output
    cli = Process(ROS2 + ['topic', 'list'], name='ros2', env=env)
    assert cli.wait(timeout=60) == 2, cli.output
    assert f'ros2 topic list: error: {dds.PROFILE_VARIABLE}={path}' in cli.output
