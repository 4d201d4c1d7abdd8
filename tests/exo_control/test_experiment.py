"""The in-process paper experiment: outputs, bag contents, metrics, argument errors."""

import json
import math
import os
import subprocess

import numpy as np
import numpy.testing as npt
import pytest

from exo_control import experiment
from exo_bag import open_bag
from exo_control.laws import FIELDS
from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS

EXE = os.path.join(os.environ.get('EXO_ROOT', '.'),
                   'ros2_ws/install/exo_control/lib/exo_control/experiment')


@pytest.fixture(scope='module')
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp('exp')
    code = experiment.main(['--controller', 'mfanftsmc', '--duration', '0.3', '--switch-at',
                            '0.1', '--out', str(out), '--quiet'])
    assert code == 0
    return out


def test_outputs_and_metric_keys(short_run):
    metrics = json.loads((short_run / 'metrics.json').read_text())
    assert metrics['controller'] == 'mfanftsmc'
    assert metrics['scenario'] == 'rehab'  # the default scenario, recorded
    assert metrics['gains_file'].endswith('tuned/rehab/mfanftsmc.yaml')
    with open_bag(short_run / 'run.mcap') as reader:
        assert reader.custom_data == {'scenario': 'rehab', 'controller': 'mfanftsmc',
                                      'gains_file': metrics['gains_file']}
    assert metrics['duration_s'] == 0.3 and metrics['switch_at_s'] == 0.1
    assert metrics['device'] is None and metrics['wearer'] is None
    assert metrics['command_delay_steps'] == 0   # none: the lockstep loop as it is
    assert set(metrics['joints']) == set(ACTUATED_JOINTS)
    for m in metrics['joints'].values():
        assert {'max_abs_e', 'rms_e', 'max_abs_tau', 'tau_tv_per_s', 'tde_error'} <= set(m)
        assert set(m['tde_error']) == {'rms_Nm', 'max_Nm'}
        assert 0 <= m['tde_error']['rms_Nm'] <= m['tde_error']['max_Nm']
        assert m['max_abs_e'] >= m['rms_e'] >= 0
    for side in ('left', 'right'):
        assert len(metrics['feet'][side]['max_abs_m']) == 3
        assert len(metrics['feet'][side]['rms_m']) == 3
    assert metrics['wall_s'] > 0 and metrics['rtf'] > 0


def test_bag_holds_every_step(short_run):
    from rclpy.serialization import deserialize_message
    from exo_msgs.msg import ControllerState
    from sensor_msgs.msg import JointState

    from exo_control.messages import CONTROLLER_STATE_FIELDS
    with open_bag(short_run / 'run.mcap') as bag:
        topics = bag.topics
        assert topics['/joint_states'].count == 300
        assert topics['/clock'].count == 300
        for j in ACTUATED_JOINTS:
            assert topics[f'/{j}/effort_command'].count == 300
            assert topics[f'/{j}/controller_state'].count == 300
            assert topics[f'/{j}/controller_state'].type == 'exo_msgs/msg/ControllerState'
        stamps, states, cmds = [], [], {}
        rows = {j: [] for j in ACTUATED_JOINTS}
        for m in bag.messages():
            if m.topic == '/joint_states':
                msg = deserialize_message(m.data, JointState)
                assert list(msg.name) == list(ALL_JOINTS)
                stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
                states.append(msg)
            elif m.topic.endswith('/controller_state'):
                msg = deserialize_message(m.data, ControllerState)
                joint = m.topic.split('/')[1]
                assert msg.joint == joint
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == m.log_time_ns
                rows[joint].append([getattr(msg, f) for f in CONTROLLER_STATE_FIELDS])
            elif m.topic.endswith('/effort_command'):
                msg = deserialize_message(m.data, JointState)
                cmds.setdefault(msg.name[0], []).append(
                    (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, msg.effort[0]))
    assert stamps == [k * 1_000_000 for k in range(300)]
    # effort on /joint_states = the torque applied in the previous step (0 at k = 0)
    i = ALL_JOINTS.index('left_knee_fe')
    knee = np.array(rows['left_knee_fe'])
    assert states[0].effort[i] == 0.0
    # each command answers the state with the same stamp, and equals the record's tau
    stamps_cmd = [s for s, _ in cmds['left_knee_fe']]
    assert stamps_cmd == stamps
    npt.assert_array_equal([e for _, e in cmds['left_knee_fe']], knee[:, FIELDS.index('tau')])
    # the record's q is the state's q
    npt.assert_array_equal(knee[:, FIELDS.index('q')], [s.position[i] for s in states])


def test_metrics_recomputed_from_the_bag(short_run):
    from rclpy.serialization import deserialize_message
    from exo_msgs.msg import ControllerState

    from exo_control.messages import CONTROLLER_STATE_FIELDS
    metrics = json.loads((short_run / 'metrics.json').read_text())
    rows = []
    with open_bag(short_run / 'run.mcap') as bag:
        for m in bag.messages(topics=['/left_hip_fe/controller_state']):
            msg = deserialize_message(m.data, ControllerState)
            rows.append([getattr(msg, f) for f in CONTROLLER_STATE_FIELDS])
    rows = np.array(rows)
    e, tau = rows[:, FIELDS.index('e')], rows[:, FIELDS.index('tau')]
    got = metrics['joints']['left_hip_fe']
    assert got['max_abs_e'] == pytest.approx(np.abs(e).max(), rel=1e-12)
    assert got['rms_e'] == pytest.approx(math.sqrt(np.mean(e ** 2)), rel=1e-12)
    assert got['tau_tv_per_s'] == pytest.approx(np.abs(np.diff(tau)).sum() / 0.3, rel=1e-12)


def test_runs_are_deterministic(tmp_path):
    a = experiment.Experiment(controller='mfc', duration=0.05, switch_at=None)
    b = experiment.Experiment(controller='mfc', duration=0.05, switch_at=None)
    with a, b:
        ra, rb = a.run(), b.run()
    for j in ACTUATED_JOINTS:
        npt.assert_array_equal(ra[j], rb[j])


@pytest.mark.parametrize('args, word', [
    (['--controller', 'pid'], '--controller'),
    (['--duration', '-1'], '--duration'),
    (['--switch-at', '-2'], '--switch-at'),
    (['--scenario', 'moon'], "--scenario: unknown scenario 'moon' (known: paper, rehab, "
                             "rehab_device, rehab_spastic)"),
    (['--gains', 'missing.yaml'], 'missing.yaml'),
    (['--command-delay', '-1'], "--command-delay: expected a whole number of steps >= 0, got '-1'"),
    (['--command-delay', '1.5'], '--command-delay: expected a whole number of steps >= 0'),
    (['--command-delay', 'two'], '--command-delay: expected a whole number of steps >= 0'),
])
def test_bad_arguments_exit_2(tmp_path, capsys, args, word):
    code = experiment.main(args + ['--out', str(tmp_path / 'o'), '--quiet'])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0]


def _device_file(tmp_path, **change):
    import yaml
    from exo_sim.device import default_device_path
    data = yaml.safe_load(default_device_path().read_text())
    data['drives']['left_knee_fe'] = {**data['drives']['left_knee_fe'], **change}
    path = tmp_path / 'device.yaml'
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('change, word', [
    ({'delay_cycles': -1}, 'drives.left_knee_fe.delay_cycles: must be >= 0 cycles, got -1'),
    ({'encoder_bits': 40}, 'drives.left_knee_fe.encoder_bits: must be 8-32 bits per turn'),
    ({'breakaway': 1.0}, 'drives.left_knee_fe.breakaway: 1.0 N m is below the sliding friction'),
    ({'gearbox': 'x'}, 'drives.left_knee_fe: unknown field(s) gearbox'),
])
def test_a_bad_device_exits_2_naming_the_field(tmp_path, capsys, change, word):
    path = _device_file(tmp_path, **change)
    code = experiment.main(['--scenario', 'rehab', '--device', str(path), '--duration', '0.01',
                            '--out', str(tmp_path / 'o'), '--quiet'])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and word in err[0] and str(path) in err[0], err


def test_an_unknown_scenario_field_exits_2(tmp_path, capsys):
    from exo_description.scenario import load_scenario
    text = load_scenario('rehab_device').path.read_text().replace('name: rehab_device',
                                                                  'name: mine')
    path = tmp_path / 'mine.yaml'
    path.write_text(text + 'backlash: 0.1\n')
    code = experiment.main(['--scenario', str(path), '--out', str(tmp_path / 'o'), '--quiet'])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown key 'backlash'" in err[0], err


def test_unwritable_and_existing_out(tmp_path, capsys):
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    assert experiment.main(['--out', str(blocker / 'sub'), '--duration', '0.01']) == 2
    assert '--out' in capsys.readouterr().err
    out = tmp_path / 'o'
    assert experiment.main(['--out', str(out), '--duration', '0.01', '--quiet']) == 0
    capsys.readouterr()
    assert experiment.main(['--out', str(out), '--duration', '0.01', '--quiet']) == 2
    assert 'exists' in capsys.readouterr().err
    assert experiment.main(['--out', str(out), '--duration', '0.01', '--quiet',
                            '--overwrite']) == 0


def test_scenario_chooses_gait_drives_and_gains(tmp_path):
    from exo_description.scenario import load_scenario, table3_gains_path
    paper = experiment.Experiment(controller='mfc', scenario='paper', duration=0.01)
    rehab = experiment.Experiment(controller='mfc', duration=0.01)
    with paper, rehab:
        assert paper.scenario.name == 'paper' and rehab.scenario.name == 'rehab'
        assert paper.gains_path == table3_gains_path()
        assert paper.gait.base.period == 0.6 and rehab.gait.base.period == 2.4
        assert paper.plant.actuators.drives['left_hip_fe'].viscous == 120.0
        assert rehab.plant.actuators.drives['left_hip_fe'].viscous == 20.0
    # a single piece overrides the scenario's: the paper's drives under the rehab gait
    mixed = experiment.Experiment(controller='mfc', duration=0.01,
                                  actuator_config=load_scenario('paper').actuators_path)
    with mixed:
        assert mixed.gait.base.period == 2.4
        assert mixed.plant.actuators.drives['left_hip_fe'].viscous == 120.0
    code = experiment.main(['--controller', 'mfc', '--scenario', 'paper', '--duration', '0.02',
                            '--out', str(tmp_path / 'p'), '--quiet'])
    assert code == 0
    assert json.loads((tmp_path / 'p' / 'metrics.json').read_text())['scenario'] == 'paper'


def test_gain_overrides_are_keyed_by_joint_and_a_flat_mapping_is_refused():
    run = experiment.Experiment(controller='mfc', duration=0.01,
                                gain_overrides={'left_knee_fe': {'Kp': 0.5}})
    with run:
        assert run.controllers['left_knee_fe'].gains.Kp == 0.5
        assert run.controllers['right_knee_fe'].gains.Kp != 0.5
    with pytest.raises(experiment.ExperimentError,
                       match=r'gain_overrides: keys must be joints .*got Kp \(overrides are '
                             r'keyed by joint'):
        experiment.Experiment(controller='mfc', duration=0.01, gain_overrides={'Kp': 0.5})
    with pytest.raises(experiment.ExperimentError,
                       match='gain_overrides: the value of left_knee_fe must be a mapping'):
        experiment.Experiment(controller='mfc', duration=0.01,
                              gain_overrides={'left_knee_fe': 0.5})


def test_executable_usage_error_is_one_line(tmp_path):
    proc = subprocess.run([EXE, '--controller', 'nope', '--out', str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert 'Traceback' not in proc.stderr
    assert proc.stderr.strip().count('\n') == 0 and 'nope' in proc.stderr


def test_a_full_disk_is_one_line_and_exit_1(tmp_path, capsys, monkeypatch):
    """A write error of the bag (ENOSPC injected) ends the experiment with one line, no traceback."""
    import errno

    import exo_bag

    real = exo_bag.BagWriter.write_message

    def full(self, *args, **kwargs):
        if getattr(self, '_test_writes', 0) > 50:
            raise exo_bag.BagWriteError(f'{tmp_path}/run.mcap: write failed: '
                                        f'{os.strerror(errno.ENOSPC)} (ENOSPC)')
        self._test_writes = getattr(self, '_test_writes', 0) + 1
        return real(self, *args, **kwargs)
    monkeypatch.setattr(exo_bag.BagWriter, 'write_message', full)
    code = experiment.main(['--controller', 'mfc', '--duration', '0.05', '--out',
                            str(tmp_path / 'x'), '--quiet'])
    err = capsys.readouterr().err
    assert code == 1
    assert 'experiment: error:' in err and 'No space left on device' in err
    assert 'Traceback' not in err


def test_the_device_and_the_wearer_enlarge_the_tde_error():
    """
    What the device scenarios are for: a larger TDE error than `rehab`, with the same law and
    gains (rehab's tuned MFANFTSMC), 4 s with the switch at 2 s. Measured: mean rms 0.44 N m
    (rehab), 1.21 (rehab_device), 1.23 (rehab_spastic).
    """
    from exo_control.experiment import Experiment, compute_metrics
    from exo_description.scenario import tuned_gains_path
    gains = tuned_gains_path('rehab', 'mfanftsmc')
    mean_rms = {}
    for scenario in ('rehab', 'rehab_device', 'rehab_spastic'):
        with Experiment(controller='mfanftsmc', scenario=scenario, gains_path=gains,
                        duration=4.0, switch_at=2.0) as exp:
            metrics = compute_metrics(exp, exp.run())
        assert metrics['device'] is None if scenario == 'rehab' else \
            metrics['device'].endswith('device_rehab.yaml')
        assert (metrics['wearer'] is not None) == (scenario == 'rehab_spastic')
        values = [j['tde_error']['rms_Nm'] for j in metrics['joints'].values()]
        mean_rms[scenario] = sum(values) / len(values)
    assert mean_rms['rehab_device'] > 2 * mean_rms['rehab'], mean_rms
    assert mean_rms['rehab_spastic'] > 2 * mean_rms['rehab'], mean_rms


def _applied(exp):
    """Run ``exp``, keeping the torques handed to the plant each step; return (records, those)."""
    applied = []
    step = exp.plant.step

    def keep(taus):
        applied.append(list(taus))
        return step(taus)
    exp.plant.step = keep
    return exp.run(), np.array(applied)


@pytest.mark.parametrize('scenario', ['rehab', 'rehab_device'])
def test_a_command_delay_applies_step_k_s_command_at_step_k_plus_n(scenario):
    """N = 3: the plant gets the command of step k - 3, zero torque in steps 0-2."""
    tau = FIELDS.index('tau')
    runs = {}
    for n in (0, 3):
        with experiment.Experiment(controller='mfc', scenario=scenario, duration=0.05,
                                   switch_at=None, command_delay=n) as exp:
            records, applied = _applied(exp)
            metrics = experiment.compute_metrics(exp, records)
        assert metrics['command_delay_steps'] == n
        commands = np.stack([records[j][:, tau] for j in ACTUATED_JOINTS], axis=1)
        runs[n] = commands
        if n == 0:
            npt.assert_array_equal(applied, commands)
        else:
            npt.assert_array_equal(applied[:n], np.zeros((n, len(ACTUATED_JOINTS))))
            npt.assert_array_equal(applied[n:], commands[:-n])
    # the delay changes what the controllers see after the first steps, not the first command
    npt.assert_array_equal(runs[0][0], runs[3][0])
    assert not np.array_equal(runs[0], runs[3])


def test_the_command_delay_is_recorded_and_a_bad_one_refused(tmp_path):
    code = experiment.main(['--controller', 'mfc', '--duration', '0.02', '--command-delay', '2',
                            '--out', str(tmp_path / 'o'), '--quiet'])
    assert code == 0
    assert json.loads((tmp_path / 'o' / 'metrics.json').read_text())['command_delay_steps'] == 2
    with open_bag(tmp_path / 'o' / 'run.mcap') as reader:
        assert reader.custom_data['command_delay_steps'] == '2'
    for bad in (-1, 1.0, True, '2'):
        with pytest.raises(experiment.ExperimentError, match='--command-delay: expected a whole'):
            experiment.Experiment(controller='mfc', duration=0.01, command_delay=bad)
