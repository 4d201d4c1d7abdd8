"""Every ``ros2`` verb and console script ends quietly when its standard output is closed.

``ros2 topic list -t | head -1``: the reader goes away after its first line. The command must
then end with exit status 0 or 141 (128 + SIGPIPE, what a shell reports), without a traceback
and without the interpreter's ``Exception ignored ... BrokenPipeError`` at exit.
"""

import subprocess
import threading

import pytest

from procs import Process
from ros2cli import ROS2

pytestmark = pytest.mark.integration

QUIET_CODES = (0, 141)


def _cut_after_first_line(cmd, *, timeout=120):
    """Run ``cmd``, read one line of its stdout, close the pipe; return (code, line, stderr)."""
    proc = subprocess.Popen([str(c) for c in cmd], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    err = []
    reader = threading.Thread(target=lambda: err.append(proc.stderr.read()), daemon=True)
    reader.start()
    try:
        first = proc.stdout.readline()
        proc.stdout.close()  # the reader of the pipe goes away, as `head -1` does
        code = proc.wait(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    reader.join(timeout=timeout)
    return code, first.decode(errors='replace'), b''.join(err).decode(errors='replace')


def _assert_quiet(result, what):
    code, first, err = result
    assert first, f'{what}: printed no line at all; stderr:\n{err}'
    assert code in QUIET_CODES, f'{what}: exit {code}; stderr:\n{err}'
    assert 'Traceback' not in err, f'{what}:\n{err}'
    assert 'Exception ignored' not in err and 'BrokenPipeError' not in err, f'{what}:\n{err}'


@pytest.fixture(scope='module')
def talker(module_ros_domain_id):
    """A publisher on /chatter (50 Hz) for the graph verbs, on the module's domain."""
    pub = Process(ROS2 + ['topic', 'pub', '/chatter', 'std_msgs/msg/String', '{data: hi}',
                          '-r', '50'], name='talker', new_session=True)
    pub.wait_for_line(r'publishing #3')
    yield pub
    pub.stop()
    pub.kill_group()


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('bag')
    from exo_control import experiment
    assert experiment.main(['--duration', '0.1', '--out', str(out), '--quiet']) == 0
    return out / 'run.mcap'


@pytest.mark.parametrize('verb', [
    ['topic', 'list', '-t'],
    ['topic', 'echo', '/chatter'],
    ['topic', 'hz', '/chatter'],
    ['topic', 'pub', '/other', 'std_msgs/msg/String', '{data: x}', '-r', '50'],
    ['node', 'list', '-a'],
])
def test_a_graph_verb_ends_quietly(talker, verb):
    _assert_quiet(_cut_after_first_line(ROS2 + verb), f'ros2 {" ".join(verb)}')


def test_bag_info_and_the_help_end_quietly(bag):
    for verb in (['bag', 'info', str(bag)], ['--help'], ['topic', '--help'],
                 ['bag', 'play', '--help']):
        _assert_quiet(_cut_after_first_line(ROS2 + verb), f'ros2 {" ".join(verb)}')


def test_console_scripts_end_quietly(tmp_path, bag, ros_domain_id):
    scripts = [
        ['exo_description', 'generate_urdf'],
        ['exo_control', 'experiment', '--duration', '0.1', '--no-bag', '--out',
         tmp_path / 'exp'],
        ['exo_bringup', 'report', bag, '--out', tmp_path / 'report'],
        ['exo_control', 'tune', '--help'],
        ['exo_bringup', 'study', '--help'],
        ['exo_bringup', 'main_job', '--help'],
        ['exo_bringup', 'replay', '--help'],
        ['exo_bag', 'recorder', '--help'],
        ['exo_bag', 'player', '--help'],
    ]
    for script in scripts:
        _assert_quiet(_cut_after_first_line(ROS2 + ['run', *script]), ' '.join(map(str, script)))


def test_a_launch_ends_quietly_and_stops_its_graph(ros_domain_id):
    code, first, err = _cut_after_first_line(
        ROS2 + ['launch', 'exo_bringup', 'exo.launch.yaml', 'duration:=0.3'])
    _assert_quiet((code, first, err), 'ros2 launch')
    assert code == 0, err  # the graph ran to its end; only its screen was gone

