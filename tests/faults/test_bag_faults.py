"""Bags at the trust boundaries (issue 10): full disk, refused paths, CPU load, running subscribers.

Launch_testing style: every test starts processes on a ROS domain of its own, waits for
readiness by discovery or by a process's own line (never a sleep for timing), signals SIGINT,
and checks exit codes and that no traceback was printed.

* Full disk: the recorder executable writes into a small tmpfs (mounted here when this process
  may mount, i.e. as root) or, as a fallback (and always, as a second case), runs with its
  bag file's writes failing with ENOSPC past a byte budget (the same failure, injected).
* Refused bag path: exit 2 with one line naming the path and the reason, within a few seconds
  of the start (before any topic is waited for), on the command line and as a parameter.
* CPU load: a recorded lockstep graph run beside two busy-loop processes holds every step.
* Running subscribers: ``ros2 bag play`` of a whole graph bag reaches a subscriber that was
  already running before the player started: every /joint_states arrives.
"""

import os
import re
import signal
import subprocess
import sys
import time

import pytest
from graph import launch, loss_table, module_domain
from procs import Process
from ros2cli import ROS2, run_ros2

from exo_bag import open_bag, recover
from exo_description.model import ACTUATED_JOINTS
from exo_graph import contract

pytestmark = pytest.mark.integration

DEADLINE = 120.0
STEP_NS = 1_000_000
#: Topics the lockstep graph publishes once per step.
PER_STEP = ([contract.CLOCK_TOPIC, contract.JOINT_STATES_TOPIC]
            + [contract.effort_command_topic(j) for j in ACTUATED_JOINTS]
            + [contract.controller_state_topic(j) for j in ACTUATED_JOINTS])
#: Room for the bag on the "full disk", bytes: a few of the recorder's chunks (at most 1 MiB
#: each), so that some are complete before the disk is full (about 3 s of the flood).
DISK_BYTES = 4 * 1024 * 1024
#: Seconds within which a refused bag path must be reported, beyond the start-up of the same
#: command printing its --help (Python, the ros2 command and the recorder's imports, which on
#: a loaded machine take seconds by themselves).
REFUSE_WITHIN_S = 2.0

ENOSPC_TEXT = 'No space left on device (ENOSPC)'

# The recorder with its bag file's writes failing with ENOSPC after BUDGET bytes (a short write
# first, as a file system does); truncate gives the space back. argv: BUDGET, recorder args.
INJECTED_RECORDER = r'''
import errno, os, sys
import exo_bag.writer as writer
BUDGET = int(sys.argv[1])

class Full:
    def __init__(self, fh):
        self.fh = fh

    def write(self, data):
        room = BUDGET - self.fh.tell()
        if room <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self.fh.write(bytes(data[:room]))

    def __getattr__(self, name):
        return getattr(self.fh, name)

init = writer.BagWriter.__init__

def patched(self, *args, **kwargs):
    init(self, *args, **kwargs)
    self._fh = Full(self._fh)

writer.BagWriter.__init__ = patched
from exo_bag.recorder import main
sys.exit(main(sys.argv[2:]))
'''

# A flood: random (incompressible) 48-joint JointStates (1.5 kB) on /flood at RATE Hz,
# reliable, once a subscriber matched; runs until killed.
FLOOD = r'''
import os, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
rate = float(sys.argv[1])
rclpy.init()
node = rclpy.create_node('flood')
pub = node.create_publisher(JointState, '/flood',
                            QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
while pub.get_subscription_count() < 1:
    time.sleep(0.01)
print('flooding', flush=True)
t0, i = time.monotonic(), 0
while True:
    m = JointState()
    m.header.stamp.sec = i
    m.name = ['joint_%d' % k for k in range(48)]
    values = [int.from_bytes(os.urandom(8), 'little') / 2 ** 64 for _ in range(144)]
    m.position, m.velocity, m.effort = values[:48], values[48:96], values[96:]
    pub.publish(m)
    i += 1
    delay = t0 + i / rate - time.monotonic()
    if delay > 0:
        time.sleep(delay)
'''

# A late talker: N JointStates on /js with the graph's per-step QoS (reliable, transient-local,
# 1 s of history) published before any subscriber exists ('published'); then it waits for a
# subscriber and for every sample to be acknowledged ('talker done').
LATE_TALKER = r'''
import sys, time
import rclpy
from rclpy.duration import Duration
from sensor_msgs.msg import JointState
from exo_graph.qos import JOINT_STATES_QOS
n = int(sys.argv[1])
rclpy.init()
node = rclpy.create_node('late_talker')
pub = node.create_publisher(JointState, '/js', JOINT_STATES_QOS)
for i in range(n):
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = i // 1000, (i % 1000) * 1000000
    pub.publish(m)
print('published', flush=True)
while pub.get_subscription_count() < 1:
    time.sleep(0.01)
assert pub.wait_for_all_acked(Duration(seconds=60))
print('talker done', flush=True)
while True:
    time.sleep(1)
'''

# A running subscriber: counts /joint_states (reliable, volatile, depth 1000: what a tool or a
# user's node asks for) and prints 'counter ready' once its subscription exists; exits 0 by
# itself after WANT messages or on SIGINT, printing the stamps it got.
COUNTER = r'''
import signal, sys
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
want = int(sys.argv[1])
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
node = rclpy.create_node('state_counter')
stamps = []
node.create_subscription(
    JointState, '/joint_states',
    lambda m: stamps.append(m.header.stamp.sec * 1000000000 + m.header.stamp.nanosec),
    QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
stop = []
signal.signal(signal.SIGINT, lambda *_: stop.append(1))
print('counter ready', flush=True)
executor = SingleThreadedExecutor()
executor.add_node(node)
while not stop and len(stamps) < want:
    executor.spin_once(timeout_sec=0.1)
print(f'received {len(stamps)} stamps ' + ','.join(map(str, stamps)), flush=True)
'''


def _py(script, *args, name):
    return Process([sys.executable, '-c', script, *map(str, args)], name=name,
                   new_session=True)


def _one_line(process, pattern):
    lines = [line for line in process.output.splitlines() if re.search(pattern, line)]
    assert len(lines) == 1, f'{process.name}: want one line matching {pattern!r}:\n' \
                            f'{process.output}'
    return lines[0]


def _mount_tmpfs(path, options):
    """Mount a tmpfs at ``path`` with ``options``; False if this process may not."""
    if os.geteuid() != 0:
        return False
    try:
        result = subprocess.run(['mount', '-t', 'tmpfs', '-o', options, 'tmpfs', str(path)],
                                capture_output=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return False
    return result.returncode == 0


def _umount(path):
    if subprocess.run(['umount', str(path)], capture_output=True).returncode:
        subprocess.run(['umount', '-l', str(path)], capture_output=True)


# -------------------------------------------------------------------------------------------
# 1. a full disk
# -------------------------------------------------------------------------------------------

@pytest.fixture(params=['tmpfs', 'injected'])
def full_disk(request, tmp_path):
    """``(folder on the small disk, recorder command prefix)``: tmpfs or injected ENOSPC."""
    where = tmp_path / 'disk'
    where.mkdir()
    if request.param == 'tmpfs':
        if not _mount_tmpfs(where, f'size={DISK_BYTES}'):
            pytest.skip('cannot mount a tmpfs here (not root): the injected case covers it')
        yield where, ROS2 + ['run', 'exo_bag', 'recorder']
        _umount(where)
    else:
        yield where, [sys.executable, '-c', INJECTED_RECORDER, str(DISK_BYTES)]


def _check_closed_bag(recorder_output, bag, tmp_path):
    """The error line's message count is what `ros2 bag info` (or recover) reads."""
    line = _one_line(recorder_output, 'Recording failed')
    assert f'{bag / (bag.name + "_0.mcap")}: write failed: {ENOSPC_TEXT}' in line, line
    kept = int(re.search(r'the (\d+) messages written before it', line).group(1))
    print(line)
    assert kept > 0
    if 'closed the bag' in line:
        info = run_ros2('bag', 'info', bag)
        assert info.returncode == 0 and f'Messages:          {kept}\n' in info.stdout, info
    else:
        assert f'`ros2 bag recover {bag}`' in line
        assert recover(bag, tmp_path / 'recovered').messages == kept
        bag = tmp_path / 'recovered'
    with open_bag(bag) as reader:
        stamps = [int.from_bytes(m.data[4:8], 'little')
                  for m in reader.messages(topics=['/flood'])]
    assert stamps == list(range(stamps[0], stamps[0] + len(stamps)))  # a gapless prefix
    return line


def test_full_disk_stop_closes_the_bag_and_exits_1(full_disk, tmp_path, ros_domain_id):
    where, recorder = full_disk
    bag = where / 'bag'
    rec = Process(recorder + ['/flood', '-o', bag, '--compression-format', 'none',
                              '--ros-args', '-p', 'flush_period:=0.2'],
                  name='recorder', new_session=True)
    flood = _py(FLOOD, 1000, name='flood')
    try:
        flood.wait_for_line('flooding', DEADLINE)
        code = rec.wait(DEADLINE)  # ends by itself once the disk is full
    finally:
        rec.kill_group()
        flood.kill_group()
    assert code == 1, rec.output
    rec.assert_no_traceback()
    line = _check_closed_bag(rec, bag, tmp_path)
    assert 'on_record_error=stop: exiting with code 1' in line
    assert 'Recorded ' in rec.output  # the closing table is still printed


def test_full_disk_continue_keeps_running_then_exits_1(full_disk, tmp_path, ros_domain_id):
    where, recorder = full_disk
    bag = where / 'bag'
    rec = Process(recorder + ['/flood', '-o', bag, '--compression-format', 'none',
                              '--on-record-error', 'continue',
                              '--ros-args', '-p', 'flush_period:=0.2'],
                  name='recorder', new_session=True)
    flood = _py(FLOOD, 1000, name='flood')
    try:
        flood.wait_for_line('flooding', DEADLINE)
        rec.wait_for_line('Recording failed', DEADLINE)
        rec.wait_for_line('Not recording since the write error', DEADLINE)
        assert rec.popen.poll() is None, 'the recorder ended although on_record_error=continue'
        code = rec.stop(DEADLINE)
    finally:
        rec.kill_group()
        flood.kill_group()
    assert code == 1, rec.output
    rec.assert_no_traceback()
    line = _check_closed_bag(rec, bag, tmp_path)
    assert 'on_record_error=continue: no longer recording' in line
    assert re.search(r'\d+ messages received after the write error were not recorded',
                     rec.output)


# -------------------------------------------------------------------------------------------
# 2. a refused bag path
# -------------------------------------------------------------------------------------------

@pytest.fixture
def read_only_folder(tmp_path):
    """A folder this process cannot write (a read-only tmpfs as root, else chmod 0500)."""
    where = tmp_path / 'ro'
    where.mkdir()
    if _mount_tmpfs(where, 'ro,size=64k'):
        yield where, 'read-only file system'
        _umount(where)
        return
    if os.geteuid() == 0:
        pytest.skip('root without mount: every folder is writable')
    where.chmod(0o500)
    yield where, 'permission denied'
    where.chmod(0o700)


def _refusal_cases(tmp_path, read_only):
    (tmp_path / 'taken').mkdir()
    (tmp_path / 'taken' / 'taken_0.mcap').write_bytes(b'old')
    (tmp_path / 'file').write_text('not a folder')
    (tmp_path / 'old.mcap').write_bytes(b'old')
    folder, reason = read_only
    return [
        (tmp_path / 'taken', 'output already exists (use overwrite)'),
        (tmp_path / 'file', 'exists and is not a folder'),
        (tmp_path / 'file' / 'sub' / 'bag', f'cannot create folder ({tmp_path / "file"} is '
                                            'not a folder)'),
        (tmp_path / 'old.mcap', 'output already exists (use overwrite)'),
        (folder / 'bag', f'cannot create folder in {folder} ({reason})'),
    ]


@pytest.mark.parametrize('how', ['option', 'parameter'])
def test_refused_bag_path_is_one_line_exit_2_at_once(tmp_path, read_only_folder, how,
                                                     ros_domain_id):
    timings = []
    command = ['bag', 'record'] if how == 'option' else ['run', 'exo_bag', 'recorder']
    start = time.monotonic()
    assert run_ros2(*command, '--help', timeout=DEADLINE).returncode == 0
    startup = time.monotonic() - start
    timings.append(f'--help: {startup:.2f} s')
    for path, reason in _refusal_cases(tmp_path, read_only_folder):
        if how == 'option':  # checked before rclpy.init
            args = command + ['-o', path, '/joint_states']
        else:  # as the launch passes it: checked when the node starts, before any topic
            args = command + ['--ros-args', '-p', f'output:={path}']
        for attempt in range(2):  # a second try if a load spike of the machine hit the first
            start = time.monotonic()
            result = run_ros2(*args, timeout=DEADLINE)
            elapsed = time.monotonic() - start
            timings.append(f'{path.name}: {elapsed:.2f} s')
            if elapsed < startup + REFUSE_WITHIN_S:
                break
        assert result.returncode == 2, (path, result)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1, (path, result.stderr)
        assert f'{path}: {reason}' in lines[0], (lines[0], reason)
        assert 'Traceback' not in result.stdout + result.stderr
        assert 'Subscribed' not in result.stdout + result.stderr
        assert elapsed < startup + REFUSE_WITHIN_S, \
            f'{path}: refused after {elapsed:.2f} s ({timings}; load {os.getloadavg()})'
    assert (tmp_path / 'taken' / 'taken_0.mcap').read_bytes() == b'old'  # never overwritten
    assert (tmp_path / 'old.mcap').read_bytes() == b'old'
    print('refusal times:', ', '.join(timings))


# -------------------------------------------------------------------------------------------
# 3. complete bags: the recorder slow to start, and under CPU load
# -------------------------------------------------------------------------------------------

def test_recorder_started_late_gets_the_transient_local_history(tmp_path, ros_domain_id):
    """500 samples published before the recorder existed are all in the bag (1 s history)."""
    n = 500
    talker = _py(LATE_TALKER, n, name='late_talker')
    rec = None
    try:
        talker.wait_for_line('published', DEADLINE)
        rec = Process([sys.executable, '-m', 'exo_bag.recorder', '/js', '-o', tmp_path / 'late',
                       '--fail-on-loss'], name='recorder', new_session=True)
        talker.wait_for_line('talker done', DEADLINE)
        code = rec.stop(DEADLINE)
    finally:
        talker.kill_group()
        if rec is not None:
            rec.kill_group()
    assert code == 0, rec.output
    rec.assert_no_traceback()
    assert "Subscribed to topic '/js' (sensor_msgs/msg/JointState; reliable, transient-local, " \
           'depth 5000)' in rec.output
    with open_bag(tmp_path / 'late') as reader:
        stamps = [int.from_bytes(m.data[4:8], 'little') * 10 ** 9
                  + int.from_bytes(m.data[8:12], 'little')
                  for m in reader.messages(topics=['/js'])]
    assert stamps == [k * STEP_NS for k in range(n)]


@pytest.mark.slow
def test_lockstep_bag_is_complete_beside_cpu_hogs(tmp_path, ros_domain_id):
    steps = 500
    out = tmp_path / 'loaded'
    hogs = [_py('while True:\n    pass\n', name=f'hog{i}') for i in range(2)]
    run = None
    try:
        run = launch(f'duration:={steps / 1000}', 'record:=true', f'bag:={out}', name='graph')
        code = run.wait(timeout=900)
        load = os.getloadavg()
    finally:
        for hog in hogs:
            hog.kill_group()
        if run is not None:
            run.kill_group()
    assert code == 0, run.output[-5000:]
    run.assert_no_traceback()
    assert f'run complete: {steps} steps' in run.output
    with open_bag(out) as reader:
        counts = {name: t.count for name, t in reader.topics.items()}
        states = [m.data for m in reader.messages(topics=[contract.JOINT_STATES_TOPIC])]
    short = {t: counts.get(t, 0) for t in PER_STEP if counts.get(t, 0) != steps}
    assert not short, f'per-step topics short of {steps} (load average {load}): {short}'
    stamps = [int.from_bytes(d[4:8], 'little') * 10 ** 9 + int.from_bytes(d[8:12], 'little')
              for d in states]
    assert stamps == [k * STEP_NS for k in range(steps)]
    lost = {t: n for t, (_, n) in loss_table(run.output).items() if n != '0'}
    assert not lost, lost


@pytest.mark.slow
def test_recorder_starved_through_the_end_still_gets_every_step(tmp_path, ros_domain_id):
    """
    The simulator waits (ack_timeout) until its last states are acknowledged, then exits.

    Before, it exited end_linger (0.5 s) after its last step whatever the readers had: Fast DDS
    repairs a starved reader only at the writer's next heartbeat, and a recorder starved
    through the end of a run got 0, 1 or 256 of 500 states.
    """
    steps = 500
    out = tmp_path / 'starved'
    run = launch(f'duration:={steps / 1000}', 'record:=true', f'bag:={out}', name='graph')
    try:
        line = run.wait_for_line(r'\[recorder-\d+\]: process started with pid', DEADLINE)
        pid = int(re.search(r'pid \[(\d+)\]', line).group(1))
        run.wait_for_line("Subscribed to topic '/joint_states'", DEADLINE)
        run.wait_for_line('simulation starts', DEADLINE)
        os.kill(pid, signal.SIGSTOP)  # the recorder gets no CPU from step 0 to the end
        try:
            run.wait_for_line('run complete', DEADLINE)
        finally:
            os.kill(pid, signal.SIGCONT)
        code = run.wait(timeout=DEADLINE)
    finally:
        run.kill_group()
    assert code == 0, run.output[-5000:]
    with open_bag(out) as reader:
        counts = {name: t.count for name, t in reader.topics.items()}
    assert counts.get(contract.JOINT_STATES_TOPIC) == steps, (counts, run.output[-6000:])


# -------------------------------------------------------------------------------------------
# 4. playing to subscribers that are already running
# -------------------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def graph_bag(tmp_path_factory, request):
    """A recorded 1 s lockstep graph bag (every topic: 1000 /joint_states)."""
    out = tmp_path_factory.mktemp('graph1s') / 'graph'
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv('ROS_DOMAIN_ID', str(module_domain(request.config)))
        run = launch('duration:=1.0', 'record:=true', f'bag:={out}', name='graph')
        try:
            code = run.wait(timeout=900)
        finally:
            run.kill_group()
    assert code == 0, run.output[-5000:]
    with open_bag(out) as reader:
        stamps = [int.from_bytes(m.data[4:8], 'little') * 10 ** 9
                  + int.from_bytes(m.data[8:12], 'little')
                  for m in reader.messages(topics=[contract.JOINT_STATES_TOPIC])]
        topics = len(reader.topics)
    assert stamps == [k * STEP_NS for k in range(1000)]
    return out, stamps, topics


@pytest.mark.slow
@pytest.mark.parametrize('rate', [1.0, 0.25])
def test_play_reaches_a_subscriber_that_was_already_running(graph_bag, rate, ros_domain_id):
    bag, stamps, topics = graph_bag
    counter = _py(COUNTER, len(stamps), name='counter')
    play = None
    try:
        counter.wait_for_line('counter ready', DEADLINE)
        play = Process(ROS2 + ['bag', 'play', bag, '--rate', rate], name='play',
                       new_session=True)
        assert play.wait(DEADLINE) == 0, play.output
        line = counter.wait_for_line(r'^received \d+ stamps', DEADLINE)
        assert counter.wait(DEADLINE) == 0
    finally:
        counter.kill_group()
        if play is not None:
            play.kill_group()
    play.assert_no_traceback()
    counter.assert_no_traceback()
    assert f'Playing {bag}: {topics} topics' in play.output
    assert re.search(r'1 subscription\(s\) on 1 played topic\(s\) matched after', play.output), \
        play.output
    got = [int(s) for s in line.split(' stamps ')[1].split(',') if s]
    assert len(got) == len(stamps), f'{len(got)} of {len(stamps)} states arrived'
    assert got == stamps
