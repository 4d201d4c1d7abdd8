"""The launch core driven from Python: LaunchService.run() -> exit code, events, scopes."""

import io
import signal
import sys

import pytest

from ros2_lite.launch import DeclareLaunchArgument
from ros2_lite.launch import ExecuteProcess
from ros2_lite.launch import GroupAction
from ros2_lite.launch import IfCondition
from ros2_lite.launch import LaunchDescription
from ros2_lite.launch import LaunchLog
from ros2_lite.launch import LaunchService
from ros2_lite.launch import OpaqueFunction
from ros2_lite.launch import RegisterEventHandler
from ros2_lite.launch import SetLaunchConfiguration
from ros2_lite.launch import Shutdown
from ros2_lite.launch.events import exit_code_of
from ros2_lite.launch.events import OnProcessExit
from ros2_lite.launch.events import OnProcessIO
from ros2_lite.launch.events import OnProcessStart
from ros2_lite.launch.substitutions import LaunchConfiguration


def service(*entities, arguments=()):
    screen = io.StringIO()
    launch = LaunchService(launch_arguments=arguments,
                           log=LaunchLog(screen=screen, log_dir=None))
    launch.include_launch_description(LaunchDescription(list(entities)))
    return launch, screen


def python(name, code, **kwargs):
    return ExecuteProcess(cmd=[sys.executable, '-c', code], name=name, output='screen',
                          **kwargs)


def test_processes_that_exit_0_give_0():
    launch, screen = service(python('one', 'print("first")'), python('two', 'print("second")'))
    assert launch.run() == 0
    text = screen.getvalue()
    assert '[one-1] first' in text and '[two-2] second' in text
    assert text.count('process has finished cleanly') == 2


def test_a_process_exiting_non_zero_gives_1_and_is_named():
    launch, screen = service(python('good', 'pass'), python('bad', 'raise SystemExit(4)'))
    assert launch.run() == 1
    assert '[ERROR] [bad-2]: process has died [pid' in screen.getvalue()
    assert 'exit code 4' in screen.getvalue()


def test_a_process_killed_by_a_signal_gives_1():
    launch, screen = service(python('victim', 'import os, signal; os.kill(os.getpid(), 9)'))
    assert launch.run() == 1
    assert 'exit code -9 (killed by SIGKILL)' in screen.getvalue()


def test_an_executable_that_cannot_start_gives_1():
    launch, screen = service(ExecuteProcess(cmd=['/no/such/program'], name='ghost'))
    assert launch.run() == 1
    assert "[ERROR] [ghost-1]: failed to start process" in screen.getvalue()


def test_output_modes():
    code = 'import sys; print("to out"); print("to err", file=sys.stderr)'
    launch, screen = service(python('s', code),
                             ExecuteProcess(cmd=[sys.executable, '-c', code], name='l'))
    assert launch.run() == 0
    text = screen.getvalue()
    assert '[s-1] to out' in text and '[s-1] to err' in text
    # output='log' (the default): stdout only to the log file, stderr to the screen too
    assert '[l-2] to out' not in text and '[l-2] to err' in text


def test_log_file(tmp_path):
    screen = io.StringIO()
    launch = LaunchService(log=LaunchLog(screen=screen, log_dir=str(tmp_path)))
    launch.include_launch_description(LaunchDescription([
        ExecuteProcess(cmd=[sys.executable, '-c', 'print("quiet")'], name='q')]))
    assert launch.run() == 0
    log = (tmp_path / 'launch.log').read_text()
    assert '[q-1] quiet' in log and '[q-1] quiet' not in screen.getvalue()
    assert f'All log files can be found below {tmp_path}' in screen.getvalue()


def test_on_exit_callback_gets_the_exit_code():
    codes = []
    launch, _ = service(python('p', 'raise SystemExit(7)',
                               on_exit=lambda event, context: codes.append(event.returncode)))
    assert launch.run() == 1
    assert codes == [7]


# A process that prints ``ready`` and runs until SIGINT; then prints ``got sigint`` and exits
# with the code given (0 by default).
SLEEPER = ('import sys, threading\ntry:\n    sys.stdout.write("ready\\n")\n'
           '    sys.stdout.flush()\n    threading.Event().wait()\nexcept KeyboardInterrupt:\n'
           '    print("got sigint", flush=True)\n    raise SystemExit({code})')


def sleeper(name, code=0, **kwargs):
    return python(name, SLEEPER.format(code=code), **kwargs)


def when_ready(processes, *entities):
    """Visit ``entities`` once every process printed ``ready`` (events, not sleeps)."""
    processes = processes if isinstance(processes, list) else [processes]
    waiting = set(processes)

    def on_output(event):
        if b'ready' in event.text and event.action in waiting:
            waiting.discard(event.action)
            if not waiting:
                return list(entities)
    return GroupAction([RegisterEventHandler(OnProcessIO(target_action=p, on_stdout=on_output))
                        for p in processes])


def test_a_required_process_exiting_3_gives_3_and_the_others_get_sigint():
    first, second = sleeper('first'), sleeper('second')
    required = python('required', 'raise SystemExit(3)', on_exit=[Shutdown()])
    launch, screen = service(first, second, when_ready([first, second], required))
    assert launch.run() == 3
    text = screen.getvalue()
    assert ('[ERROR] [launch]: process[required-3] was required (on_exit: shutdown) and exited '
            'with code 3: shutting down launched system') in text
    for name in ('first-1', 'second-2'):
        assert f"sending signal 'SIGINT' to process[{name}]" in text
        assert f'[{name}] got sigint' in text
    assert text.count('process has finished cleanly') == 2
    assert text.splitlines()[-1] == ('[ERROR] [launch]: exit code 3: required '
                                     'process[required-3] exited with code 3')


@pytest.mark.parametrize('sig', [signal.SIGKILL, signal.SIGTERM])
def test_a_required_process_killed_by_a_signal_gives_128_plus_the_signal(sig):
    other = sleeper('other')
    victim = python('victim', f'import os; os.kill(os.getpid(), {int(sig)})',
                    on_exit=[Shutdown()])
    launch, screen = service(other, when_ready(other, victim))
    assert launch.run() == 128 + sig
    text = screen.getvalue()
    assert f'exited with code -{int(sig)} (killed by {sig.name}): shutting down' in text
    assert '[other-1] got sigint' in text


def test_a_non_required_process_exiting_3_lets_the_launch_continue():
    """The launch goes on (a later process starts, the sleeper is not signalled) and exits 1."""
    other = sleeper('other')
    bad = python('bad', 'raise SystemExit(3)')
    later = python('later', 'print("started after the failure")', on_exit=[Shutdown()])
    launch, screen = service(other, when_ready(other, bad), RegisterEventHandler(
        OnProcessExit(target_action=bad, on_exit=[later])))
    assert launch.run() == 1
    text = screen.getvalue()
    died = text.index('[ERROR] [bad-2]: process has died')
    started = text.index('[later-3] started after the failure')
    stopped = text.index("sending signal 'SIGINT' to process[other-1]")
    assert died < started < stopped
    assert 'process[later-3] was required (on_exit: shutdown) and exited cleanly' in text
    assert 'process[bad-2] was required' not in text
    assert '[other-1] got sigint' in text


def test_a_required_process_exiting_0_shuts_down_with_0():
    other = sleeper('other')
    done = python('done', 'print("run complete")', on_exit=[Shutdown()])
    launch, screen = service(other, when_ready(other, done))
    assert launch.run() == 0
    text = screen.getvalue()
    assert ('[INFO] [launch]: process[done-2] was required (on_exit: shutdown) and exited '
            'cleanly: shutting down launched system') in text
    assert '[other-1] got sigint' in text and '[ERROR]' not in text


def test_the_first_required_process_exiting_non_zero_sets_the_code():
    """A second required process failing while the launch shuts down does not change it."""
    stubborn = sleeper('stubborn', code=5, on_exit=[Shutdown()])
    first = python('first', 'raise SystemExit(4)', on_exit=[Shutdown()])
    launch, screen = service(stubborn, when_ready(stubborn, first))
    assert launch.run() == 4
    text = screen.getvalue()
    assert 'process[stubborn-1] was required (on_exit: shutdown) and exited with code 5' in text
    assert text.splitlines()[-1] == ('[ERROR] [launch]: exit code 4: required '
                                     'process[first-2] exited with code 4')


def test_a_required_process_that_cannot_start_gives_127_and_ends_the_launch():
    other = sleeper('other')
    ghost = ExecuteProcess(cmd=['/no/such/program'], name='ghost', on_exit=[Shutdown()])
    launch, screen = service(other, when_ready(other, ghost))
    assert launch.run() == 127
    text = screen.getvalue()
    assert '[ERROR] [ghost-2]: failed to start process' in text
    assert '[other-1] got sigint' in text


def test_exit_code_of_follows_the_shell():
    assert [exit_code_of(c) for c in (0, 2, 255, -2, -9, -15)] == [0, 2, 255, 130, 137, 143]


def test_shutdown_when_a_process_prints_ready():
    """A long-running process is shut down (SIGINT) by an event, and exits 0."""
    sleeper = python('sleeper', 'import sys, threading\ntry:\n    sys.stdout.write("ready\\n")\n'
                                '    threading.Event().wait()\nexcept KeyboardInterrupt:\n'
                                '    print("stopped", flush=True)')

    def on_output(event):
        if b'ready' in event.text:
            return [Shutdown(reason='the test saw ready')]
    launch, screen = service(sleeper, RegisterEventHandler(
        OnProcessIO(target_action=sleeper, on_stdout=on_output)))
    assert launch.run() == 0
    text = screen.getvalue()
    assert "sending signal 'SIGINT' to process[sleeper-1]" in text
    assert '[sleeper-1] stopped' in text
    assert 'process has finished cleanly' in text


def test_events_in_order():
    seen = []
    process = python('p', 'print("x")')
    launch, _ = service(
        RegisterEventHandler(OnProcessStart(
            target_action=process, on_start=lambda e, c: seen.append(('start', e.name)))),
        RegisterEventHandler(OnProcessExit(
            target_action=process, on_exit=lambda e, c: seen.append(('exit', e.returncode)))),
        process)
    assert launch.run() == 0
    assert seen == [('start', 'p-1'), ('exit', 0)]


def test_a_description_error_gives_2_and_starts_nothing():
    started = []
    process = python('never', 'pass')
    launch, screen = service(
        RegisterEventHandler(OnProcessStart(on_start=lambda e, c: started.append(e.name))),
        DeclareLaunchArgument('required'), process)
    assert launch.run() == 2
    assert started == []
    assert "[ERROR] [launch]: Required launch argument 'required'" in screen.getvalue()


def test_launch_arguments_become_configurations():
    values = []
    launch, _ = service(
        DeclareLaunchArgument('rate', default_value='10'),
        OpaqueFunction(function=lambda context: values.append(
            context.launch_configurations['rate'])),
        arguments=[('rate', '250')])
    assert launch.run() == 0
    assert values == ['250']


def test_scoped_groups_keep_their_configurations():
    seen = []

    def record(context, label):
        seen.append((label, context.launch_configurations.get('x')))
    launch, _ = service(
        SetLaunchConfiguration('x', 'outer'),
        GroupAction([SetLaunchConfiguration('x', 'inner'),
                     OpaqueFunction(function=record, args=['in group'])]),
        OpaqueFunction(function=record, args=['after group']),
        GroupAction([SetLaunchConfiguration('x', 'leaked')], scoped=False),
        OpaqueFunction(function=record, args=['after unscoped']),
        GroupAction([OpaqueFunction(function=record, args=['not forwarded'])],
                    forwarding=False))
    assert launch.run() == 0
    assert seen == [('in group', 'inner'), ('after group', 'outer'),
                    ('after unscoped', 'leaked'), ('not forwarded', None)]


def test_conditions_skip_actions():
    ran = []
    launch, _ = service(
        SetLaunchConfiguration('sim', 'false'),
        OpaqueFunction(function=lambda c: ran.append('sim'),
                       condition=IfCondition(LaunchConfiguration('sim'))),
        OpaqueFunction(function=lambda c: ran.append('always')))
    assert launch.run() == 0
    assert ran == ['always']


def test_each_process_leads_its_own_process_group():
    launch, screen = service(python('grp', 'import os; print(os.getpgid(0) == os.getpid())'))
    assert launch.run() == 0
    assert '[grp-1] True' in screen.getvalue()


def test_shutdown_from_another_thread():
    import threading
    ready = threading.Event()
    sleeper = python('sleeper', 'import sys, threading\ntry:\n    sys.stdout.write("ready\\n")\n'
                                '    threading.Event().wait()\nexcept KeyboardInterrupt:\n'
                                '    pass')
    launch, screen = service(sleeper, RegisterEventHandler(
        OnProcessIO(target_action=sleeper, on_stdout=lambda event: ready.set())))

    def stop():
        ready.wait()
        launch.shutdown()
    stopper = threading.Thread(target=stop)
    stopper.start()
    assert launch.run() == 0
    stopper.join()
    assert "sending signal 'SIGINT' to process[sleeper-1]" in screen.getvalue()
