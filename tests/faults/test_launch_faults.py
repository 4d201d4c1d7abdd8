"""
Failure paths of the launch (issue 10): a required process that exits ends the whole graph.

Launch_testing style: each test starts ``exo.launch.yaml`` with the project's launcher on its
own ROS_DOMAIN_ID, waits for readiness by the launch's output and the first ``/clock``
messages (never a sleep), makes one process fail, and checks that the launch ends within a
few seconds with the exit code of the rule in :mod:`ros2_lite.launch.launch_service` (the
first required process that exited non-zero: its code, 128 + N for signal N), that every
other process was stopped with SIGINT and finished cleanly, that no process is left running
and that nothing printed a traceback.
"""

import os
import re
import signal
import time

import pytest
from rosgraph_msgs.msg import Clock

from graph import launch, Observer

from exo_graph import contract
from exo_graph import qos as graph_qos

pytestmark = pytest.mark.integration

#: Upper bound of "within seconds" from the fault to the end of the launch (measured: < 1 s
#: on an idle machine; the bound is for a loaded one).
END_WITHIN_S = 20.0
#: Bound of the start-up failure (python imports of three processes included).
START_FAILURE_WITHIN_S = 60.0


def _pids(output):
    """Return ``{'sim_node-1': pid, ...}`` from the launch's "process started" lines."""
    return {name: int(pid) for name, pid in
            re.findall(r'\[INFO\] \[([\w.-]+-\d+)\]: process started with pid \[(\d+)\]',
                       output)}


def _running(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is not running
        with open(f'/proc/{pid}/stat') as stat:
            return stat.read().split(')')[-1].split()[0] != 'Z'
    except OSError:
        return False


def _assert_stopped_cleanly(output, pids, failed, unchecked=()):
    """
    Every process but ``failed`` got SIGINT and exited 0; none is still running.

    No traceback anywhere, except in the output lines of the processes in ``unchecked``.
    """
    for name in pids:
        if name == failed:
            continue
        assert f"sending signal 'SIGINT' to process[{name}]" in output, (name, output)
        assert re.search(rf'\[INFO\] \[{re.escape(name)}\]: process has finished cleanly',
                         output), (name, output)
    assert [name for name, pid in pids.items() if _running(pid)] == []
    checked = [line for line in output.splitlines()
               if not any(line.startswith(f'[{name}] ') for name in unchecked)]
    assert not [line for line in checked if 'Traceback' in line], output


@pytest.mark.parametrize('layout, processes', [('composed', 3), ('separate', 12)])
def test_unknown_controller_ends_the_launch_with_exit_2(ros_domain_id, layout, processes):
    """
    The first controller process to fail sets the code; the launch stops the rest.

    With ``layout:=separate`` the other nine controller processes may get the launch's SIGINT
    while Python still imports their modules (before ``exo_graph.runtime.run_nodes`` installs
    its signal handlers), and then print a ``KeyboardInterrupt`` traceback: a known start-up
    issue of the node entry points (reported, not in this branch's files), so their lines are
    not checked for tracebacks there; the simulator's, the gait node's and the launch's are.
    """
    graph = launch('controller:=pid', f'layout:={layout}')
    started = time.monotonic()
    try:
        code = graph.wait(timeout=START_FAILURE_WITHIN_S)
    finally:
        graph.kill_group()
    elapsed = time.monotonic() - started
    out = graph.output
    print(f'controller:=pid, {layout}: exit {code} after {elapsed:.1f} s')
    assert code == 2, out
    assert elapsed < START_FAILURE_WITHIN_S
    assert "error: parameter controller: unknown 'pid'" in out
    pids = _pids(out)
    assert len(pids) == processes, out
    first = re.search(r'\[ERROR\] \[launch\]: process\[(mfanftsmc_node-\d+)\] was required '
                      r'\(on_exit: shutdown\) and exited with code 2: shutting down launched '
                      r'system', out)
    assert first, out
    assert out.splitlines()[-1] == (f'[ERROR] [launch]: exit code 2: required '
                                    f'process[{first.group(1)}] exited with code 2')
    # the simulator and the gait node were stopped by the launch, not by their own error
    controllers = [n for n in pids if n.startswith('mfanftsmc_node')]
    interrupted = [n for n in controllers if re.search(rf'^\[{n}\] KeyboardInterrupt$', out,
                                                       re.MULTILINE)]
    print(f'{len(interrupted)} controller process(es) interrupted during their imports')
    assert [n for n, p in pids.items() if _running(p)] == []
    _assert_stopped_cleanly(out, {n: p for n, p in pids.items() if n not in controllers},
                            failed=None, unchecked=controllers if layout == 'separate' else ())


def _kill_during_the_run(domain, target, *args):
    """Run the graph until stopped, SIGKILL ``target`` after 0.2 s of sim time; the outcome."""
    obs = Observer(domain)
    obs.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_QOS)
    graph = launch(*args)
    try:
        graph.wait_for_line(r'discovery complete: simulation starts')
        obs.wait_until(lambda: obs.sim_time() >= 0.2,
                       what='sim time 0.2 s (the graph is stepping)')
        pids = _pids(graph.output)
        victim = next(name for name in pids if re.fullmatch(rf'{target}-\d+', name))
        os.kill(pids[victim], signal.SIGKILL)
        killed = time.monotonic()
        code = graph.wait(timeout=END_WITHIN_S + 30)
        elapsed = time.monotonic() - killed
    finally:
        graph.kill_group()
        obs.close()
    return code, elapsed, graph.output, pids, victim


@pytest.mark.parametrize('target, args', [
    ('sim_node', ()),
    ('gait_node', ()),
    ('mfanftsmc_node', ()),
    ('recorder', ('record:=true',)),
], ids=['simulator', 'gait_node', 'controller', 'recorder'])
def test_sigkill_of_a_required_process_ends_the_launch_with_137(ros_domain_id, tmp_path,
                                                                target, args):
    if 'record:=true' in args:
        args += (f'bag:={tmp_path / "bag"}',)
    code, elapsed, out, pids, victim = _kill_during_the_run(ros_domain_id, target, *args)
    print(f'SIGKILL of {victim}: exit {code} after {elapsed:.2f} s')
    assert code == 128 + signal.SIGKILL, out
    assert elapsed < END_WITHIN_S, out
    assert f'[ERROR] [{victim}]: process has died [pid {pids[victim]}, exit code -9 (killed ' \
           'by SIGKILL)' in out
    assert out.splitlines()[-1] == (f'[ERROR] [launch]: exit code 137: required '
                                    f'process[{victim}] exited with code -9 (killed by SIGKILL)')
    _assert_stopped_cleanly(out, pids, failed=victim)


def test_sigkill_of_one_separate_controller_ends_the_launch(ros_domain_id):
    code, elapsed, out, pids, victim = _kill_during_the_run(
        ros_domain_id, 'mfanftsmc_node', 'layout:=separate', 'controller:=mfc')
    print(f'SIGKILL of {victim} (separate layout): exit {code} after {elapsed:.2f} s')
    assert len(pids) == 12
    assert code == 137, out
    assert elapsed < END_WITHIN_S, out
    _assert_stopped_cleanly(out, pids, failed=victim)


def test_a_refused_bag_path_ends_the_launch_with_exit_2(ros_domain_id, tmp_path):
    """``record:=true bag:=<existing>``: the recorder refuses, and the whole launch ends."""
    existing = tmp_path / 'existing'
    existing.mkdir()
    (existing / 'something').write_text('keep me')
    started = time.monotonic()
    graph = launch('record:=true', f'bag:={existing}')
    try:
        code = graph.wait(timeout=START_FAILURE_WITHIN_S)
    finally:
        graph.kill_group()
    elapsed = time.monotonic() - started
    out = graph.output
    print(f'refused bag path: exit {code} after {elapsed:.2f} s')
    assert code == 2, out
    assert re.search(rf'recorder: {re.escape(str(existing))}: output already exists', out), out
    assert out.splitlines()[-1].startswith('[ERROR] [launch]: exit code 2: required '
                                           'process[recorder-'), out
    assert (existing / 'something').read_text() == 'keep me'      # nothing lost
    _assert_stopped_cleanly(out, _pids(out), failed=next(n for n in _pids(out)
                                                         if n.startswith('recorder')))


@pytest.mark.parametrize('param, change, message', [
    ('device_config', {'delay_cycles': -1},
     'drives.left_knee_fe.delay_cycles: must be >= 0 cycles, got -1'),
    ('device_config', {'encoder_bits': 6},
     'drives.left_knee_fe.encoder_bits: must be 8-32 bits per turn, got 6'),
    ('wearer_config', None, "unknown field(s) tremor"),
])
def test_a_bad_device_or_wearer_ends_the_launch_with_exit_2(ros_domain_id, tmp_path, param,
                                                            change, message):
    """The simulator refuses the file at start, naming the parameter and the field."""
    import yaml
    from exo_sim.device import default_device_path
    from exo_sim.wearer import default_config_path
    if param == 'device_config':
        data = yaml.safe_load(default_device_path().read_text())
        data['drives']['left_knee_fe'] = {**data['drives']['left_knee_fe'], **change}
    else:
        data = {**yaml.safe_load(default_config_path().read_text()), 'tremor': 1.0}
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    started = time.monotonic()
    graph = launch('scenario:=rehab_device', f'{param}:={path}',
                   f'gains_file:={_rehab_gains()}')
    try:
        code = graph.wait(timeout=START_FAILURE_WITHIN_S)
    finally:
        graph.kill_group()
    out = graph.output
    assert code == 2, out
    assert time.monotonic() - started < START_FAILURE_WITHIN_S
    line = next(line for line in out.splitlines() if f'error: parameter {param}:' in line)
    assert message in line and str(path) in line, line
    _assert_stopped_cleanly(out, _pids(out), failed=next(n for n in _pids(out)
                                                         if n.startswith('sim_node')))


def _rehab_gains():
    from exo_description.scenario import tuned_gains_path
    return tuned_gains_path('rehab', 'mfanftsmc')
