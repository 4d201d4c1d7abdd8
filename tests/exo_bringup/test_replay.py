"""exo_bringup.replay: replay-driven regression of the controller layer from recorded bags.

Pure parts (comparison, argument split, reading a bag into steps/efforts/reference) are tested
in-process; the CLI (``ros2 run exo_bringup replay``) is tested launch_testing style: a short
lockstep graph run is recorded once (its own ROS domain), then each test replays it (or an
in-process experiment bag) on its own ROS_DOMAIN_ID, checks the exit code, the verdict line
and that no process printed a traceback. Bad input exits 2 with one line, before any DDS.
"""

import math
import os
import re
import shutil
import signal
import subprocess

import pytest

from graph import launch, module_domain, ROS2
from procs import Process

from exo_bringup import replay
from exo_control import experiment
from exo_bag import BagWriter, open_bag
from exo_graph import contract
from exo_description.model import ACTUATED_JOINTS

DEADLINE = 300.0
GRAPH_SECONDS = 0.5
GRAPH_STEPS = 500
_DIFF = re.compile(r'^replay: DIFFERENCE at step (\d+) \(t = ([0-9.]+) s\) joint (\w+): '
                   r'recorded (\S+), replayed (\S+?)(?: \(\d+ of \d+ joints differ at this '
                   r'step\))?$')


def _replay(*args, name='replay'):
    return Process(ROS2 + ['run', 'exo_bringup', 'replay', *args], name=name, new_session=True)


def _finish(proc, timeout=DEADLINE):
    try:
        code = proc.wait(timeout)
    finally:
        proc.kill_group()
    proc.assert_no_traceback()
    return code


def _verdict(proc):
    lines = [line for line in proc.lines if line.startswith('replay: ')
             and not line.startswith('replay: warning')]
    assert lines, proc.output
    return lines[-1]


def _recorded_efforts(bag_path, joint):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    with open_bag(bag_path) as reader:
        return [deserialize_message(m.data, JointState).effort[0]
                for m in reader.messages(topics=[contract.effort_command_topic(joint)])]


# -------------------------------------------------------------------------------------------
# fixtures: one graph recording, two in-process experiment bags
# -------------------------------------------------------------------------------------------

@pytest.fixture(scope='module')
def graph_bag(tmp_path_factory, request):
    """A lockstep graph run (mfc, 0.5 s, switch at 0.2 s) recorded with record:=true."""
    out = tmp_path_factory.mktemp('graph') / 'bag'
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv('ROS_DOMAIN_ID', str(module_domain(request.config)))
        run = launch(f'duration:={GRAPH_SECONDS}', 'switch_at:=0.2', 'controller:=mfc',
                     'record:=true', f'bag:={out}', name='graph')
        code = _finish(run)
    assert code == 0, run.output
    assert f'run complete: {GRAPH_STEPS} steps' in run.output
    return out


@pytest.fixture(scope='module')
def experiment_bag(tmp_path_factory):
    """The in-process experiment's DIR/run.mcap (mfanftsmc, 1 s, switch at 0.2 s)."""
    out = tmp_path_factory.mktemp('exp')
    assert experiment.main(['--controller', 'mfanftsmc', '--duration', '1.0', '--switch-at',
                            '0.2', '--out', str(out), '--quiet']) == 0
    return out / 'run.mcap'


@pytest.fixture(scope='module')
def tde2_bag(tmp_path_factory):
    out = tmp_path_factory.mktemp('tde2')
    assert experiment.main(['--controller', 'tde2', '--duration', '0.3', '--switch-at', '0.1',
                            '--out', str(out), '--quiet']) == 0
    return out / 'run.mcap'


# -------------------------------------------------------------------------------------------
# pure parts
# -------------------------------------------------------------------------------------------

def test_efforts_equal_compares_bits_or_tolerance():
    assert replay.efforts_equal(1.5, 1.5)
    assert not replay.efforts_equal(1.5, math.nextafter(1.5, 2.0))
    assert not replay.efforts_equal(0.0, -0.0)  # equal floats, different bits
    assert replay.efforts_equal(float('nan'), float('nan'))
    assert not replay.efforts_equal(float('nan'), 1.0)
    assert replay.efforts_equal(1.0, 1.25, tolerance=0.25)
    assert not replay.efforts_equal(1.0, 1.2500001, tolerance=0.25)
    assert replay.efforts_equal(0.0, -0.0, tolerance=1e-12)
    assert not replay.efforts_equal(float('nan'), 1.0, tolerance=1e9)


def test_split_ros_args_sends_the_rest_to_the_controllers():
    own, ros = replay.split_ros_args(['bag', '--joints', 'a', 'b', '--ros-args', '-p', 'x:=1'])
    assert own == ['bag', '--joints', 'a', 'b'] and ros == ['--ros-args', '-p', 'x:=1']
    assert replay.split_ros_args(['bag']) == (['bag'], [])
    ns, ros = replay.parse_args(['b', '--controller', 'mfc', '--tolerance', '1e-9',
                                 '--ros-args', '-p', 'gain_kp:=12.0'])
    assert (ns.bag, ns.controller, ns.tolerance, ns.switch_at) == ('b', 'mfc', 1e-9, None)
    assert ros == ['--ros-args', '-p', 'gain_kp:=12.0']


def test_controller_command_runs_the_installed_node():
    cmd = replay.controller_command('mfc', ['left_knee_fe', 'right_hip_fe'],
                                    ['--ros-args', '-p', 'gain_kp:=12.0'])
    assert cmd[0].endswith(os.path.join('lib', 'exo_control', 'mfanftsmc_node'))
    assert cmd[1:] == ['--ros-args', '-p', 'controller:=mfc', '-p',
                       'joints:=[left_knee_fe,right_hip_fe]', '--ros-args', '-p',
                       'gain_kp:=12.0']


def test_experiment_bag_reference_rebuilt_from_controller_state_equals_regenerated(
        experiment_bag):
    rebuilt = replay.load_recording(experiment_bag)
    regenerated = replay.load_recording(experiment_bag, switch_at=0.2)
    assert rebuilt.reference == 'controller_state'
    assert regenerated.reference == 'regenerated'
    assert rebuilt.stamps == [k * 1_000_000 for k in range(1000)] == regenerated.stamps
    assert rebuilt.joints == ACTUATED_JOINTS
    assert rebuilt.efforts['left_knee_fe'] == _recorded_efforts(experiment_bag, 'left_knee_fe')
    with open_bag(experiment_bag) as reader:
        assert rebuilt.states == [m.data for m in reader.messages(topics=['/joint_states'])]
    # chunk by chunk: the same q_d, qdot_d bits; qddot_d is 0 in the rebuilt ones only
    assert [c[:2] for c in rebuilt.chunks] == [c[:2] for c in regenerated.chunks]
    for (_, _, a), (_, _, b) in zip(rebuilt.chunks, regenerated.chunks):
        for pa, pb in zip(a.points, b.points):
            assert list(pa.positions) == list(pb.positions)
            assert list(pa.velocities) == list(pb.velocities)
            assert set(pa.accelerations) == {0.0}
    assert any(any(pt.accelerations) for _, _, m in regenerated.chunks for pt in m.points)
    subset = replay.load_recording(experiment_bag, joints=['right_ankle_fe', 'left_hip_aa'])
    assert subset.joints == ('left_hip_aa', 'right_ankle_fe')  # canonical order
    assert subset.chunks[0][2].joint_names == ['left_hip_aa', 'right_ankle_fe']


def test_recording_keeps_the_answered_prefix(tmp_path):
    from exo_control.messages import effort_command_msg
    from exo_sim.messages import joint_state_msg
    path = tmp_path / 'cut.mcap'
    with BagWriter(path) as writer:
        for k in range(5):
            stamp = k * 1_000_000
            writer.write_message('/joint_states', joint_state_msg(
                stamp, ['left_knee_fe'], [0.1 * k], [0.0], [0.0]), stamp)
            if k < 3:
                writer.write_message('/left_knee_fe/effort_command',
                                     effort_command_msg(stamp, 'left_knee_fe', 2.0 * k), stamp)
                writer.write_message('/left_knee_fe/controller_state',
                                     _controller_state(0.5 * k, 0.25), stamp)
    rec = replay.load_recording(path, controller='mfc')
    assert rec.stamps == [0, 1_000_000, 2_000_000] and rec.efforts == {
        'left_knee_fe': [0.0, 2.0, 4.0]}
    assert len(rec.notes) == 1 and 'replaying 3 of 5' in rec.notes[0]
    (chunk,) = rec.chunks
    assert chunk[:2] == (0, 3_000_000)
    assert [pt.positions.tolist() for pt in chunk[2].points] == [[0.0], [0.5], [1.0]]


def _controller_state(q_d, qdot_d):
    """A controller_state of the old contract (Float64MultiArray): old bags are still read."""
    from exo_control.laws import StepRecord
    from exo_control.messages import float64_multi_array_state_msg
    return float64_multi_array_state_msg(StepRecord(q_d, qdot_d, *([0.0] * 9)))


def _gain_event(stamp, **values):
    from rcl_interfaces.msg import ParameterEvent
    from rclpy.parameter import Parameter
    from exo_graph.stamps import time_msg
    params = [Parameter(k, value=v).to_parameter_msg() for k, v in values.items()]
    return ParameterEvent(stamp=time_msg(stamp), node='/mfanftsmc_left_knee_fe',
                          changed_parameters=params)


def test_recording_keeps_the_gain_changes_of_the_replayed_steps(tmp_path):
    from exo_control.messages import effort_command_msg
    from exo_sim.messages import joint_state_msg
    topic = contract.gain_changes_topic('left_knee_fe')

    def bag(name, *events):
        path = tmp_path / name
        with BagWriter(path) as writer:
            for k in range(5):
                stamp = k * 1_000_000
                writer.write_message('/joint_states', joint_state_msg(
                    stamp, ['left_knee_fe'], [0.0], [0.0], [0.0]), stamp)
                if k < 3:
                    writer.write_message('/left_knee_fe/effort_command',
                                         effort_command_msg(stamp, 'left_knee_fe', 0.0), stamp)
                    writer.write_message('/left_knee_fe/controller_state',
                                         _controller_state(0.0, 0.0), stamp)
            for event in events:
                writer.write_message(topic, event, 0)
        return path

    rec = replay.load_recording(bag('ok.mcap', _gain_event(1_000_000, gain_kp=4.0),
                                    _gain_event(1_000_000, gain_ki=0.5, gain_kp=5.0),
                                    _gain_event(4_000_000, gain_kp=6.0)), controller='mfc')
    assert list(rec.gain_changes) == [1] and list(rec.gain_changes[1]) == ['left_knee_fe']
    # two events of one step merge, the later value winning
    assert [(p.name, p.value.double_value) for p in rec.gain_changes[1]['left_knee_fe']] == [
        ('gain_kp', 5.0), ('gain_ki', 0.5)]
    assert '1 recorded gain change(s) after the replayed steps: not applied' in rec.notes
    assert replay.load_recording(bag('none.mcap'), controller='mfc').gain_changes == {}
    with pytest.raises(replay.ReplayError, match=r'gain_changes message is stamped t = 0\.0025 '
                                                 r's, which is no recorded /joint_states'):
        replay.load_recording(bag('off.mcap', _gain_event(2_500_000, gain_kp=4.0)),
                              controller='mfc')
    with pytest.raises(replay.ReplayError, match='sets gain_kp to a value of type 2, not a '
                                                 'double'):
        replay.load_recording(bag('int.mcap', _gain_event(1_000_000, gain_kp=4)),
                              controller='mfc')


# -------------------------------------------------------------------------------------------
# bad input: exit 2, one line naming the file or option, no traceback, no DDS
# -------------------------------------------------------------------------------------------

def _small_bag(path, *, states=True, commands=True, reference=None, clock=True):
    from exo_control.messages import effort_command_msg
    from exo_sim.messages import clock_msg, joint_state_msg
    with BagWriter(path) as writer:
        for k in range(10):
            stamp = k * 1_000_000
            if clock:
                writer.write_message('/clock', clock_msg(stamp), stamp)
            if states:
                writer.write_message('/joint_states', joint_state_msg(
                    stamp, ['left_knee_fe'], [0.0], [0.0], [0.0]), stamp)
            if commands:
                writer.write_message('/left_knee_fe/effort_command',
                                     effort_command_msg(stamp, 'left_knee_fe', 0.0), stamp)
        if reference is not None:
            from exo_gait.chunks import Chunk
            from exo_gait.messages import chunk_to_msg
            n = reference
            writer.write_message('/gait/reference', chunk_to_msg(Chunk(
                0, 1_000_000, ('left_knee_fe',), ((0.0,),) * n, ((0.0,),) * n,
                ((0.0,),) * n)), 0)
    return path


def _bad_inputs(tmp_path, experiment_bag, tde2_bag):
    junk = tmp_path / 'junk.mcap'
    junk.write_text('not a bag\n')
    truncated = tmp_path / 'cut.mcap'
    shutil.copy(experiment_bag, truncated)
    with open(truncated, 'r+b') as stream:
        stream.truncate(os.path.getsize(truncated) // 2)
    ros1 = tmp_path / 'ros1.mcap'
    from mcap.writer import Writer
    with open(ros1, 'wb') as stream:
        writer = Writer(stream)
        writer.start(profile='ros1', library='test')
        writer.finish()
    no_states = _small_bag(tmp_path / 'no_states.mcap', states=False)
    no_commands = _small_bag(tmp_path / 'no_commands.mcap', commands=False)
    short_ref = _small_bag(tmp_path / 'short_ref.mcap', reference=5)
    full_ref = _small_bag(tmp_path / 'full_ref.mcap', reference=10)
    return [
        ([tmp_path / 'nope'], ['nope', 'no such file']),
        ([junk], ['junk.mcap', 'not an MCAP file']),
        ([truncated], ['cut.mcap', 'truncated']),
        ([ros1], ['ros1.mcap', "profile 'ros1'"]),
        ([no_states], ['no_states.mcap', 'no /joint_states']),
        ([no_commands], ['no_commands.mcap', 'effort_command']),
        ([short_ref], ['short_ref.mcap', '/gait/reference does not cover t = 0.005 s']),
        ([full_ref, '--switch-at', '0.2'], ['--switch-at', 'records /gait/reference']),
        ([experiment_bag, '--controller', 'pid'], ["unknown controller 'pid'", 'mfanftsmc']),
        ([experiment_bag, '--joints', 'left_knee'], ["unknown joint 'left_knee'"]),
        ([no_commands, '--joints', 'left_hip_fe'], ['no recorded /left_hip_fe/effort_command']),
        ([experiment_bag, '--tolerance', '-1'], ['--tolerance -1']),
        ([experiment_bag, '--ros-args', '-p', 'controller:=mfc'], ['use --controller']),
        ([tde2_bag, '--controller', 'tde2'], ['tde2', 'qddot_d', '--switch-at']),
        ([tde2_bag, '--controller', 'tde2', '--switch-at', '0.2'],
         ['--switch-at 0.2', 'regenerated reference differs', 'step 101']),
        ([experiment_bag, '--bogus'], ['unrecognized arguments: --bogus']),
    ]


def test_bad_input_is_one_line_exit_2(tmp_path, experiment_bag, tde2_bag, capsys):
    for args, fragments in _bad_inputs(tmp_path, experiment_bag, tde2_bag):
        assert replay.main([str(a) for a in args]) == 2, args
        out, err = capsys.readouterr()
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith('replay: '), (args, err)
        for fragment in fragments:
            assert fragment in lines[0], (fragment, lines[0])
        assert out == ''


def test_bad_input_through_the_cli(tmp_path, experiment_bag, ros_domain_id):
    for args, fragment in (([tmp_path / 'nope'], 'no such file'),
                           ([experiment_bag, '--controller', 'pid'], "unknown controller 'pid'"),
                           ([tmp_path], 'no .mcap file')):
        result = subprocess.run(ROS2 + ['run', 'exo_bringup', 'replay', *map(str, args)],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2, (args, result.stdout, result.stderr)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and fragment in lines[0], (args, result.stderr)
        assert result.stdout == '' and 'Traceback' not in result.stderr


# -------------------------------------------------------------------------------------------
# replays of real recordings (integration)
# -------------------------------------------------------------------------------------------

@pytest.mark.integration
def test_graph_bag_replays_bit_for_bit(graph_bag, ros_domain_id):
    proc = _replay(graph_bag, '--controller', 'mfc', '--progress', '0.2')
    assert _finish(proc) == 0, proc.output
    assert _verdict(proc) == (
        f'replay: OK: {GRAPH_STEPS} steps x 10 joints equal bit for bit to {graph_bag}; max abs '
        'difference 0; reference: recorded; ' + _verdict(proc).split('; ')[-1])
    assert 'controllers discovered: replay starts' in proc.output
    assert re.search(rf'step \d+ / {GRAPH_STEPS} \(t = [0-9.]+ s\), \d+ steps/s', proc.output)


@pytest.mark.integration
def test_changed_gain_is_detected_at_its_first_step(graph_bag, ros_domain_id):
    proc = _replay(graph_bag, '--controller', 'mfc', '--ros-args', '-p', 'gain_kp:=12.0')
    assert _finish(proc) == 1, proc.output
    match = _DIFF.match(_verdict(proc))
    assert match, _verdict(proc)
    step, t, joint = int(match.group(1)), float(match.group(2)), match.group(3)
    # Kp multiplies e = q_d - q, which is 0 at step 0 (the plant starts on the reference)
    assert step >= 1 and t == pytest.approx(step * 1e-3) and joint in ACTUATED_JOINTS
    recorded = _recorded_efforts(graph_bag, joint)
    assert float(match.group(4)) == recorded[step]
    assert float(match.group(5)) != recorded[step]
    assert 'process has finished cleanly' not in proc.output  # no launch: our own child
    # tolerance: the same change passes when the differences are allowed
    proc = _replay(graph_bag, '--controller', 'mfc', '--tolerance', '1e6',
                   '--ros-args', '-p', 'gain_kp:=12.0')
    assert _finish(proc) == 0, proc.output
    verdict = _verdict(proc)
    assert 'within tolerance 1e+06' in verdict
    assert float(re.search(r'max abs difference (\S+);', verdict).group(1)) > 0


@pytest.mark.integration
def test_another_controller_is_detected(graph_bag, ros_domain_id):
    # the bag records mfc (its metadata names the law): replay another one
    proc = _replay(graph_bag, '--controller', 'mfanftsmc', '--joints', 'left_knee_fe',
                   'right_hip_fe')
    assert _finish(proc) == 1, proc.output
    match = _DIFF.match(_verdict(proc))
    assert match and match.group(3) in ('left_knee_fe', 'right_hip_fe'), _verdict(proc)


@pytest.mark.integration
def test_experiment_bags_replay_bit_for_bit(experiment_bag, tde2_bag, ros_domain_id):
    proc = _replay(experiment_bag)  # reference rebuilt from controller_state
    assert _finish(proc) == 0, proc.output
    assert 'OK: 1000 steps x 10 joints equal bit for bit' in _verdict(proc)
    assert 'reference: controller_state' in _verdict(proc)
    proc = _replay(tde2_bag, '--controller', 'tde2', '--switch-at', '0.1',
                   '--joints', 'left_hip_fe', 'right_ankle_fe')
    assert _finish(proc) == 0, proc.output
    assert 'OK: 300 steps x 2 joints equal bit for bit' in _verdict(proc)
    assert 'reference: regenerated' in _verdict(proc)


def _child_pids(pid):
    with open(f'/proc/{pid}/task/{pid}/children') as stream:
        return [int(p) for p in stream.read().split()]


@pytest.fixture(scope='module')
def long_experiment_bag(tmp_path_factory):
    """A 6 s experiment bag (mfc): a replay of it outlasts the test's SIGSTOP on a fast machine
    (the 1 s bag replayed to its end before the stop landed in a fresh-clone run)."""
    out = tmp_path_factory.mktemp('long')
    assert experiment.main(['--controller', 'mfc', '--duration', '6.0', '--no-switch',
                            '--out', str(out), '--quiet']) == 0
    return out / 'run.mcap'


@pytest.mark.integration
def test_silent_controller_times_out_naming_the_joints(long_experiment_bag, ros_domain_id):
    proc = _replay(long_experiment_bag, '--timeout', '2')
    stopped = None
    try:
        proc.wait_for_line(r'controllers discovered: replay starts', DEADLINE)
        (stopped,) = _child_pids(proc.popen.pid)  # the controller process
        os.kill(stopped, signal.SIGSTOP)
        proc.wait_for_line(r'replay: error: no effort command for step \d+', DEADLINE)
    finally:
        if stopped is not None:  # lets it take the SIGINT of the replay's stop
            try:
                os.kill(stopped, signal.SIGCONT)
            except ProcessLookupError:  # already ended (the replay's SIGKILL escalation)
                pass
    code = _finish(proc)
    assert code == 1, proc.output
    line = _verdict(proc)
    match = re.match(r'replay: error: no effort command for step \d+ \(t = [0-9.]+ s\) from '
                     r'(.+) within 2 s$', line)
    assert match, line
    # the SIGSTOP can fall between two joints' answers of a step: the joints still owing the
    # step are named, in canonical order
    named = match.group(1).split(', ')
    assert named and named == [j for j in ACTUATED_JOINTS if j in named], line


@pytest.mark.integration
def test_controller_that_never_appears_is_named(experiment_bag, ros_domain_id):
    proc = _replay(experiment_bag, '--startup-timeout', '4', '--ros-args', '-r',
                   '/left_knee_fe/effort_command:=/elsewhere')
    assert _finish(proc) == 1, proc.output
    match = re.match(r'replay: error: the controllers of (.+) were not discovered within 4 s$',
                     _verdict(proc))
    assert match, _verdict(proc)
    # the one that never appears is named (others only if the machine is very slow)
    assert 'left_knee_fe' in match.group(1).split(', ')


@pytest.mark.integration
def test_controller_process_start_up_error_is_relayed(experiment_bag, tmp_path, ros_domain_id):
    missing = tmp_path / 'no_gains.yaml'
    proc = _replay(experiment_bag, '--ros-args', '-p', f'gains_file:={missing}')
    assert _finish(proc) == 2, proc.output
    line = _verdict(proc)
    assert line.startswith('replay: error: the controller process exited with code 2 before '
                           'it was ready: '), line
    assert 'no_gains.yaml' in line


def _tagged_bag(path, custom):
    from std_msgs.msg import String
    with BagWriter(str(path)) as writer:
        writer.add_topic('/chatter', 'std_msgs/msg/String')
        writer.write_message('/chatter', String(data='x'), 1)
        for key, value in custom.items():
            writer.set_custom_data(key, value)
    return path


def test_law_and_scenario_come_from_the_bag_unless_given(tmp_path, capsys):
    tagged = _tagged_bag(tmp_path / 'tagged', {'scenario': 'paper', 'controller': 'mfc'})
    law, scenario, note = replay.recorded_setup(tagged, None, None)
    assert (law, scenario.name, note) == ('mfc', 'paper', '')
    law, scenario, _ = replay.recorded_setup(tagged, 'tde2', 'rehab')
    assert (law, scenario.name) == ('tde2', 'rehab')
    plain = _tagged_bag(tmp_path / 'plain', {})
    law, scenario, note = replay.recorded_setup(plain, None, None)
    assert (law, scenario.name) == ('mfanftsmc', 'rehab')
    assert note == ' (the bag does not name one)'
    alien = _tagged_bag(tmp_path / 'alien', {'controller': 'pid', 'scenario': 'moon'})
    with pytest.raises(replay.ReplayError, match="law 'pid', which is not installed"):
        replay.recorded_setup(alien, None, None)
    with pytest.raises(replay.ReplayError, match="unknown scenario 'moon'"):
        replay.recorded_setup(alien, 'mfc', None)
    with pytest.raises(replay.ReplayError, match=r"--scenario: unknown scenario 'mars'"):
        replay.parse_args([str(tagged), '--scenario', 'mars'])
    with pytest.raises(replay.ReplayError, match='use --scenario instead'):
        replay.parse_args([str(tagged), '--ros-args', '-p', 'scenario:=paper'])
