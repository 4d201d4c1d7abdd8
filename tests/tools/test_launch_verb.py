"""``ros2 launch`` as a process (launch_testing style): signals, on_exit, exit codes, errors.

Readiness is taken from the launch's output (the fixture processes print ``ready``), never
from sleeps; the deadlines only bound how long a broken run may take to fail.
"""

import os
import re
import signal
import sys
import textwrap
import time

import pytest
import yaml

pytestmark = pytest.mark.integration


def launch_cmd(ros2, *args):
    return ros2.cmd + ['launch'] + [str(a) for a in args] + [f'python:={sys.executable}']


def test_sigint_stops_both_processes_with_exit_0(ros2, ros_domain_id, log_dir, start_process):
    launch = start_process(launch_cmd(ros2, ros2.data / 'two_procs.launch.yaml'))
    launch.wait_for_line(r'^\[a-1\] ready$')
    launch.wait_for_line(r'^\[b-2\] ready$')
    launch.send_signal(signal.SIGINT)
    assert launch.wait() == 0, launch.output
    out = launch.output
    assert '[WARNING] [launch]: user interrupted with ctrl-c (SIGINT)' in out
    for name in ('a-1', 'b-2'):
        assert f"[INFO] [{name}]: sending signal 'SIGINT' to process[{name}]" in out
        assert f'[{name}] got sigint' in out
        assert f'[INFO] [{name}]: process has finished cleanly' in out
    assert 'Traceback' not in out
    assert any(log_dir.glob('*/launch.log'))


def test_a_child_ignoring_sigint_gets_sigterm_then_sigkill(ros2, ros_domain_id, log_dir,
                                                           start_process):
    launch = start_process(launch_cmd(ros2, ros2.data / 'two_procs.launch.yaml', 'b_mode:=ignore',
                                      'sigterm_timeout:=0.5', 'sigkill_timeout:=0.5'))
    launch.wait_for_line(r'^\[a-1\] ready$')
    launch.wait_for_line(r'^\[b-2\] ready$')
    launch.send_signal(signal.SIGINT)
    code = launch.wait()
    out = launch.output
    assert code == 1, out
    assert '[INFO] [a-1]: process has finished cleanly' in out
    assert ("[ERROR] [b-2]: process[b-2] failed to terminate '0.5' seconds after receiving "
            "'SIGINT', escalating to 'SIGTERM'") in out
    assert "sending signal 'SIGTERM' to process[b-2]" in out
    assert ("process[b-2] failed to terminate '1.0' seconds after receiving 'SIGTERM', "
            "escalating to 'SIGKILL'") in out
    assert 'process has died [pid' in out and 'exit code -9 (killed by SIGKILL)' in out
    assert 'Traceback' not in out


@pytest.mark.parametrize('code', [0, 3])
def test_on_exit_shutdown_ends_the_launch_with_the_required_process_code(
        ros2, ros_domain_id, log_dir, tmp_path, start_process, code):
    ready = tmp_path / 'a.ready'
    launch = start_process(launch_cmd(ros2, ros2.data / 'on_exit.launch.yaml',
                                      f'ready_file:={ready}', f'code:={code}'))
    assert launch.wait() == code, launch.output
    out = launch.output
    assert f'[quitter-2] quitting with {code}' in out
    how = 'exited cleanly' if code == 0 else f'exited with code {code}'
    assert (f'process[quitter-2] was required (on_exit: shutdown) and {how}: shutting down '
            'launched system') in out
    assert "sending signal 'SIGINT' to process[a-1]" in out
    assert '[a-1] got sigint' in out and '[INFO] [a-1]: process has finished cleanly' in out
    if code:
        assert '[ERROR] [quitter-2]: process has died [pid' in out
        assert f'exit code {code},' in out
        assert out.splitlines()[-1] == (f'[ERROR] [launch]: exit code {code}: required '
                                        f'process[quitter-2] exited with code {code}')
    else:
        assert '[ERROR]' not in out
    assert 'Traceback' not in out


def test_node_gets_name_namespace_arguments_and_parameters(ros2, ros_domain_id, log_dir):
    result = ros2.run('launch', ros2.data / 'node_params.launch.yaml', 'gain:=3', "label:='7'")
    assert result.returncode == 0, result.stdout + result.stderr
    lines = {}
    for line in result.stdout.splitlines():
        if line.startswith('[param_node.py-1] '):
            key, _, value = line[len('[param_node.py-1] '):].partition(': ')
            lines[key] = value
    assert lines['name'] == '/exo/my_node'
    assert lines['args'] == "['--flag', 'value']"
    assert yaml.safe_load(lines['params']) == {
        'as_text': '5', 'count': 3, 'from_file': 7, 'gain': 3, 'label': '7',
        'names': ['a', 'b'], 'nested.inner': True, 'shared': 'launch'}


def test_package_and_file_name(ros2, fake_prefix, log_dir, ros_domain_id):
    fake_prefix.add_package('fakepkg')
    fake_prefix.add_share_file('fakepkg', 'config/greeting.txt', 'hello from the share folder\n')
    fake_prefix.add_share_file('fakepkg', 'launch/demo.launch.yaml', textwrap.dedent(f"""\
        launch:
        - arg: {{name: who, default: world}}
        - executable:
            cmd: {sys.executable} -c "import sys; print(open(sys.argv[1]).read().strip(), sys.argv[2])" $(find-pkg-share fakepkg)/config/greeting.txt $(var who)
            name: greeter
            output: screen
        """))
    result = ros2.run('launch', 'fakepkg', 'demo.launch.yaml', 'who:=exo')
    assert result.returncode == 0, result.stdout + result.stderr
    assert '[greeter-1] hello from the share folder exo' in result.stdout


def test_show_args_and_print(ros2):
    result = ros2.run('launch', '-s', ros2.data / 'two_procs.launch.yaml')
    assert result.returncode == 0
    assert "'b_mode':" in result.stdout and '(default: ' in result.stdout
    result = ros2.run('launch', '-p', ros2.data / 'two_procs.launch.yaml')
    assert result.returncode == 0
    assert 'ExecuteProcess' in result.stdout


def test_show_all_output_overrides_output_log(ros2, tmp_path, log_dir):
    path = tmp_path / 'quiet.launch.yaml'
    path.write_text(f'launch:\n- executable: {{cmd: {sys.executable} -c "print(42)", '
                    'name: quiet}\n')
    assert '[quiet-1] 42' not in ros2.run('launch', path).stdout
    assert '[quiet-1] 42' in ros2.run('launch', '-a', path).stdout


BAD_FILES = {
    'eval.launch.yaml': "launch:\n- let: {name: x, value: \"$(eval '1 + 1')\"}\n",
    'unknown_action.launch.yaml': 'launch:\n- include: {file: other.launch.yaml}\n',
    'not_launch.launch.yaml': 'nodes: []\n',
    'broken.launch.yaml': 'launch: [\n',
    'required.launch.yaml': 'launch:\n- arg: {name: controller, description: control law}\n',
}


@pytest.mark.parametrize('args, fragments', [
    (['no_such_package', 'x.launch.yaml'], ["Package 'no_such_package' not found"]),
    (['fakepkg', 'missing.launch.yaml'], ["file 'missing.launch.yaml' was not found",
                                         "package 'fakepkg'"]),
    (['{tmp}/does_not_exist.launch.yaml'], ['No launch file supplied']),
    (['{tmp}/x.launch.py'], ['Python launch files are not supported']),
    (['{tmp}/eval.launch.yaml'], [r'$(eval ...) is not supported']),
    (['{tmp}/unknown_action.launch.yaml'], ['action `include` is not supported']),
    (['{tmp}/not_launch.launch.yaml'], ["expected one top-level key 'launch'"]),
    (['{tmp}/broken.launch.yaml'], ['is not valid YAML']),
    (['{tmp}/required.launch.yaml'], ["Required launch argument 'controller'",
                                     'controller:=<value>']),
    (['{tmp}/required.launch.yaml', 'controller:=mfc', 'contoller:=x'],
     ["unknown launch argument(s) 'contoller'", 'declares controller']),
    (['{tmp}/required.launch.yaml', 'controller=mfc'], ["malformed launch argument"]),
])
def test_usage_errors_are_one_line_exit_2(ros2, fake_prefix, tmp_path, args, fragments):
    fake_prefix.add_package('fakepkg')
    for name, text in BAD_FILES.items():
        (tmp_path / name).write_text(text)
    (tmp_path / 'x.launch.py').write_text('')
    result = ros2.run('launch', *[a.replace('{tmp}', str(tmp_path)) for a in args])
    ros2.assert_one_line_error(result, 'ros2 launch: error:', *fragments)
    assert result.stdout == ''


def test_error_while_visiting_is_exit_2_and_starts_nothing(ros2, tmp_path, log_dir):
    path = tmp_path / 'late.launch.yaml'
    path.write_text(textwrap.dedent(f"""\
        launch:
        - executable: {{cmd: {sys.executable} -c "print('started')", output: screen}}
        - let: {{name: x, value: $(env EXO_TEST_UNSET_VARIABLE)}}
        """))
    result = ros2.run('launch', path)
    assert result.returncode == 2
    assert ("[ERROR] [launch]: environment variable 'EXO_TEST_UNSET_VARIABLE' does not exist"
            in result.stdout)
    assert 'started' not in result.stdout
    assert 'Traceback' not in result.stdout + result.stderr


def test_sigterm_to_the_launcher_shuts_down_cleanly(ros2, ros_domain_id, log_dir, start_process):
    launch = start_process(launch_cmd(ros2, ros2.data / 'two_procs.launch.yaml'))
    launch.wait_for_line(r'^\[a-1\] ready$')
    launch.wait_for_line(r'^\[b-2\] ready$')
    launch.send_signal(signal.SIGTERM)
    assert launch.wait() == 0, launch.output
    assert launch.output.count('process has finished cleanly') == 2


def test_children_do_not_outlive_a_killed_launcher(ros2, ros_domain_id, log_dir, start_process):
    launch = start_process(launch_cmd(ros2, ros2.data / 'two_procs.launch.yaml'))
    pids = [int(re.search(r'pid \[(\d+)\]', launch.wait_for_line(
        rf'\[{name}\]: process started with pid')).group(1)) for name in ('a-1', 'b-2')]
    launch.wait_for_line(r'^\[a-1\] ready$')
    launch.wait_for_line(r'^\[b-2\] ready$')
    launch.send_signal(signal.SIGKILL)
    launch.wait()
    deadline = time.monotonic() + ros2.deadline
    alive = pids
    while alive and time.monotonic() < deadline:
        alive = [pid for pid in alive if _running(pid)]
        time.sleep(0.05)
    assert alive == [], 'children still running after their launcher was killed'


def _running(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (exited, not yet reaped by init) is not running
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().split(')')[-1].split()[0] != 'Z'
    except OSError:
        return False
