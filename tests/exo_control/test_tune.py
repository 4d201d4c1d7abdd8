"""The gain tuner: objective, gains files, search space, CLI errors, determinism, resume, and
the committed tuned gains' trial sequence."""

import csv
import json
import math
import socket
import time

import pytest

from exo_control import tune
from exo_control.gains import gains_for, load_gains
from exo_control.laws import controller_names, search_space
from exo_description.model import ACTUATED_JOINTS
from exo_description.scenario import table3_gains_path, tuned_gains_path

LAWS = ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')


def _metrics(feet, limit, tv, err=None):
    err = err or [0.001] * 10
    joints = {j: {'time_at_limit_s': limit[i], 'tau_tv_per_s': tv[i], 'max_abs_e': err[i]}
              for i, j in enumerate(ACTUATED_JOINTS)}
    return {'joints': joints, 'feet': {side: {'max_abs_m': v} for side, v in feet.items()}}


def test_objective_terms_are_the_metrics_maxima_and_sums():
    m = _metrics({'left': [0.009, 0.004, 0.011], 'right': [0.005, 0.013, 0.002]},
                 limit=[0.0] * 9 + [0.25], tv=[100.0] * 5 + [300.0] * 5,
                 err=[0.001] * 4 + [0.03] + [0.002] * 5)
    terms = tune.objective_terms(m)
    # the ankle error: max over x, y and z of both feet
    assert terms == {'max_ankle_error_m': 0.013, 'limit_time_s': 0.25, 'tau_tv_per_s': 200.0,
                     'max_joint_error_rad': 0.03}
    # the lateral axis (x, index 0) counts as much as the others
    m['feet']['left']['max_abs_m'][0] = 0.02
    assert tune.objective_terms(m)['max_ankle_error_m'] == 0.02
    # 1000 * 0.013 + 20 * 0.25 + 0.002 * 200 + 100 * 0.03 = 13 + 5 + 0.4 + 3
    assert tune.objective_value(**terms) == pytest.approx(21.4, abs=1e-12)


def test_every_law_declares_a_search_space_with_valid_ranges():
    assert set(LAWS) <= set(controller_names())
    for law in LAWS:
        space = search_space(law)
        assert space, law
        keys = set(space)
        for key, rng in space.items():
            assert 0 < rng.low < rng.high, (law, key)
        # the searched keys are gains of the law (YAML keys)
        gains = gains_for(law, 'left_knee_fe', load_gains(table3_gains_path()))
        for key in keys:
            assert hasattr(gains, 'lam' if key == 'lambda' else key), (law, key)
    assert set(search_space('mfc')) == {'alpha', 'Kp', 'Ki'}
    assert {'sigma1', 'sigma2', 'lambda', 'E_hat_max', 'leakage'} <= set(search_space('mfanftsmc'))
    assert 'm_bar' in search_space('tde2')
    names = tune.parameter_names('mfc')
    assert len(names) == 15 and names[:3] == ['hip_aa.alpha', 'hip_aa.Kp', 'hip_aa.Ki']


def test_start_values_are_table3_clipped_into_range():
    table = load_gains(table3_gains_path())
    start = tune.start_values('mfanftsmc', table)
    assert start['ankle_fe.alpha'] == 10.0 and start['hip_fe.sigma2'] == 40.0
    # Table 3's E_hat_max is inf, leakage 0: clipped to the range's ends
    assert start['hip_fe.E_hat_max'] == search_space('mfanftsmc')['E_hat_max'].high
    assert start['hip_fe.leakage'] == search_space('mfanftsmc')['leakage'].low


@pytest.mark.parametrize('law', LAWS)
def test_written_gains_file_loads_and_gives_the_law_exactly_the_parameters(tmp_path, law):
    base = tune.read_gains_doc(table3_gains_path())
    params = {name: (i + 1) * 0.01 for i, name in enumerate(tune.parameter_names(law))}
    doc = tune.gains_doc_with(base, law, params)
    path = tmp_path / 'best.yaml'
    tune.write_gains_file(path, doc, 'line one\nline two')
    assert path.read_text().startswith('# line one\n# line two\n')
    table = load_gains(path)
    for joint in ACTUATED_JOINTS:
        gains = gains_for(law, joint, table)
        jt = joint.split('_', 1)[1]
        for key in search_space(law):
            value = getattr(gains, 'lam' if key == 'lambda' else key)
            assert value == params[f'{jt}.{key}'], (joint, key)
    # the other laws keep Table 3's values
    other = 'mfc' if law != 'mfc' else 'nftsmc'
    table3 = load_gains(table3_gains_path())
    assert gains_for(other, 'left_hip_fe', table) == gains_for(other, 'left_hip_fe', table3)


def test_delays_are_distinct_whole_steps_in_ascending_order():
    assert tune.parse_delays('0') == tune.DEFAULT_DELAYS == (0,)
    assert tune.parse_delays('3, 0,1 ,2') == (0, 1, 2, 3)
    assert tune.parse_delays((2, 1)) == (1, 2)
    for bad in ('', '0,', '1.5', '+1', '1001', 'two', (True,), ()):
        with pytest.raises(tune.TuneError, match='--delays: expected'):
            tune.parse_delays(bad)


def _spec(delays=None, law='mfc'):
    spec = {'law': law, 'scenario': 'rehab', 'start_gains': str(table3_gains_path()),
            'params': tune.start_values(law, load_gains(table3_gains_path())),
            'duration': 0.4, 'switch_at': 0.2}
    if delays is not None:
        spec['delays'] = delays
    return spec


def test_a_robust_trial_scores_the_worst_of_its_delays():
    nominal = tune.run_trial(_spec())
    assert nominal['status'] == 'ok' and 'per_delay' not in nominal
    assert tune.run_trial(_spec((0,)))['objective'] == nominal['objective']
    robust = tune.run_trial(_spec((0, 2, 3)))
    assert robust['status'] == 'ok'
    per_delay = robust['per_delay']
    assert list(per_delay) == ['0', '2', '3']
    # delay 0 is the nominal trial, bit for bit
    assert per_delay['0'] == {k: nominal[k] for k in ('objective',) + tune.TERMS}
    # the delays change the run, and the trial is scored by the worst one, with its terms
    assert len({v['objective'] for v in per_delay.values()}) == 3
    worst = max(per_delay, key=lambda d: per_delay[d]['objective'])
    assert robust['worst_delay'] == int(worst)
    assert robust['objective'] == per_delay[worst]['objective'] == max(
        v['objective'] for v in per_delay.values())
    assert {k: robust[k] for k in tune.TERMS} == {k: per_delay[worst][k] for k in tune.TERMS}
    assert tune.objective_value(**{k: robust[k] for k in tune.TERMS}) == robust['objective']


def test_a_robust_trial_fails_when_one_delay_fails():
    # Table 3's mfc holds 3 steps of delay in this short run, but not 6
    result = tune.run_trial(_spec((0, 6)))
    assert result['status'] == 'fail' and result['objective'] is None
    assert result['reason'] == ('command delay 6 step(s): right_ankle_fe outside its joint '
                                'limits at t = 0.400 s')
    # a delay the experiment refuses (not shorter than the 400-step run) fails the trial too
    result = tune.run_trial(_spec((0, 400)))
    assert result['status'] == 'fail'
    assert result['reason'].startswith('command delay 400 step(s): --command-delay: 400 steps')


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _tune(tmp_path, *extra, law='mfc'):
    return ['--controller', law, '--scenario', 'rehab', '--seed', '3', '--out',
            str(tmp_path / 'out'), '--quiet', *extra]


@pytest.mark.parametrize('args, word', [
    (['--controller', 'pid', '--trials', '2', '--seed', '1', '--out', 'x'], "unknown law 'pid'"),
    (['--controller', 'mfc', '--scenario', 'moon', '--trials', '2', '--seed', '1', '--out', 'x'],
     "unknown scenario 'moon'"),
    (['--controller', 'mfc', '--trials', '0', '--seed', '1', '--out', 'x'], '--trials'),
    (['--controller', 'mfc', '--trials', '2', '--seed', '1', '--out', 'x', '--workers', '0'],
     '--workers'),
    (['--controller', 'mfc', '--trials', '2', '--seed', '1', '--out', 'x', '--duration', '-1'],
     '--duration'),
    (['--controller', 'mfc', '--trials', '2', '--seed', '1', '--out', 'x', '--start',
      'missing.yaml'], 'missing.yaml does not exist'),
    (['--controller', 'mfc', '--trials', '2', '--seed', '1', '--out', 'x', '--delays', '0,x'],
     "--delays: expected comma-separated whole numbers of steps, 0 to 1000, got '0,x'"),
    (['--controller', 'mfc', '--trials', '2', '--seed', '1', '--out', 'x', '--delays', '-1'],
     '--delays: expected comma-separated whole numbers'),
    (['--controller', 'mfc', '--trials', '2', '--seed', '1', '--out', 'x', '--delays', '1,0,1'],
     "--delays: 1 is given twice in '1,0,1'"),
])
def test_usage_errors_exit_2_with_one_line(tmp_path, capsys, monkeypatch, args, word):
    monkeypatch.chdir(tmp_path)
    assert tune.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith('tune: error:') and word in err and '\n' not in err
    assert not (tmp_path / 'x').exists()


def test_unreachable_cluster_fails_fast(tmp_path, capsys):
    t0 = time.monotonic()
    code = tune.main(_tune(tmp_path, '--trials', '2', '--address', f'127.0.0.1:{_free_port()}'))
    assert code == 2 and time.monotonic() - t0 < 60
    err = capsys.readouterr().err.strip()
    assert 'no Ray cluster answers at 127.0.0.1:' in err and '\n' not in err


def _rows(path):
    with open(path, newline='') as stream:
        return list(csv.DictReader(stream))


@pytest.mark.slow
def test_same_seed_gives_the_same_best_and_resume_continues(tmp_path, capsys):
    short = ('--duration', '0.6', '--switch-at', '0.3', '--workers', '1', '--start', 'table3')
    assert tune.main(_tune(tmp_path / 'a', '--trials', '4', *short)) == 0
    assert tune.main(_tune(tmp_path / 'b', '--trials', '2', *short)) == 0
    # an existing tune is not overwritten...
    assert tune.main(_tune(tmp_path / 'b', '--trials', '4', *short)) == 2
    assert 'use --resume' in capsys.readouterr().err
    # ...but continued: 2 more trials
    assert tune.main(_tune(tmp_path / 'b', '--trials', '4', '--resume', *short)) == 0
    a, b = tmp_path / 'a' / 'out', tmp_path / 'b' / 'out'
    for name in ('journal.log', 'best.yaml', 'trials.csv', 'convergence.png', 'tune.json'):
        assert (a / name).is_file(), name
    rows_a, rows_b = _rows(a / 'trials.csv'), _rows(b / 'trials.csv')
    assert [r['trial'] for r in rows_a] == ['0', '1', '2', '3']
    assert list(rows_a[0])[:7] == list(tune.CSV_COLUMNS)
    assert list(rows_a[0])[7:-1] == tune.parameter_names('mfc')
    assert list(rows_a[0])[-1:] == list(tune.EXTRA_COLUMNS)
    # before the resume, the same seed drew the same trials (wall time aside)
    timeless = lambda rows: [{k: v for k, v in r.items() if k != 'wall_s'} for r in rows]
    assert timeless(rows_b[:2]) == timeless(rows_a[:2])
    assert len(rows_b) == 4
    # determinism: a second tune with the same seed and --workers 1 writes the same best.yaml
    assert tune.main(_tune(tmp_path / 'c', '--trials', '4', *short)) == 0
    strip = lambda text: [ln for ln in text.splitlines() if not ln.startswith('# Written')]
    assert strip((a / 'best.yaml').read_text()) == \
        strip((tmp_path / 'c' / 'out' / 'best.yaml').read_text())
    summary = json.loads((a / 'tune.json').read_text())
    best = min((r for r in rows_a if r['status'] == 'ok'), key=lambda r: float(r['objective']))
    assert summary['best']['trial'] == int(best['trial'])
    assert math.isclose(summary['best']['objective'], float(best['objective']))


@pytest.mark.slow
def test_a_delay_robust_tune_writes_the_delays_and_their_figures(tmp_path):
    short = ('--duration', '0.4', '--switch-at', '0.2', '--workers', '1', '--start', 'table3')
    assert tune.main(_tune(tmp_path, '--trials', '2', '--delays', '2,0', *short)) == 0
    out = tmp_path / 'out'
    rows = _rows(out / 'trials.csv')
    assert [r['trial'] for r in rows] == ['0', '1']
    columns = list(rows[0])
    n = len(tune.CSV_COLUMNS) + len(tune.parameter_names('mfc')) + len(tune.EXTRA_COLUMNS)
    # the columns of a nominal tune, then the worst delay and every delay's figures
    assert columns[:7] == list(tune.CSV_COLUMNS) and columns[n - 1] == 'max_joint_error_rad'
    assert columns[n:] == tune.delay_columns((0, 2)) and columns[n] == 'worst_delay'
    assert 'delay2.max_ankle_error_m' in columns
    for r in rows:
        if r['status'] != 'ok':
            continue
        per = {d: float(r[f'delay{d}.objective']) for d in (0, 2)}
        assert float(r['objective']) == max(per.values()) == per[int(r['worst_delay'])]
        assert r['max_ankle_error_m'] == r[f'delay{r["worst_delay"]}.max_ankle_error_m']
    # trial 0 at delay 0 is the nominal tune's trial 0 (Table 3), bit for bit
    nominal = tune.run_trial(_spec())
    assert float(rows[0]['delay0.objective']) == nominal['objective']
    header = [ln for ln in (out / 'best.yaml').read_text().splitlines() if ln.startswith('#')]
    assert header[1].endswith('--delays 0,2 --out DIR')
    assert 'the worst over the command delays, at ' in header[2]
    assert any(ln.startswith('# Delay-robust objective: the worst over extra command delays '
                             'of 0, 2 step(s)') for ln in header)
    assert sum(ln.startswith(('#   0 step(s): objective', '#   2 step(s): objective'))
               for ln in header) == 2
    load_gains(out / 'best.yaml')
    summary = json.loads((out / 'tune.json').read_text())
    assert summary['study'] == 'mfc@rehab@delays=0,2' and summary['command_delays'] == [0, 2]
    assert set(summary['best']['per_delay']) == {'0', '2'}
    # a robust tune is not continued as a nominal one
    assert tune.main(_tune(tmp_path, '--trials', '3', '--resume', *short)) == 2


#: Relative tolerance of a committed trial re-run on another machine of this kind. With the
#: BLAS kernels env.sh pins (exo_graph.numerics) the digits are the same on every AVX2 CPU;
#: without the pin, a well-conditioned run moves in its 13th-15th digit (measured: tde2's Table
#: 3 start 3.5e-15 relative, nftsmc's trial 1 1.4e-13, mfc's best 2e-16 between OpenBLAS's
#: SkylakeX and Haswell kernels).
REPRODUCE_RTOL = 1e-9
#: CSV columns whose values a run computes (compared within REPRODUCE_RTOL).
_VALUE_COLUMNS = ('objective', 'max_ankle_error_m', 'limit_time_s', 'tau_tv_per_s',
                  'max_joint_error_rad')


#: The scenarios whose tuned gains the tests re-run (the paper scenario's: the study's).
TUNED_SCENARIOS = ('rehab', 'rehab_device', 'rehab_spastic')


def _tune_args(scenario, law):
    """The committed tune's command line (its gains file's header), without ``--out DIR``."""
    header = tuned_gains_path(scenario, law).read_text().splitlines()[:3]
    command = next(line for line in header if line.startswith('# Command: '))
    args = command.split('ros2 run exo_control tune ', 1)[1].split()
    assert args[-2:] == ['--out', 'DIR']
    return args[:-2]


def _well_conditioned(row):
    """
    Whether a committed trial is far from instability: it succeeded and never hit a limit.

    A trial at the torque limit is near instability, and there a last-digit difference grows
    (measured between two BLAS kernels: mfc's trial 1 objective moves 0.11 %, mfanftsmc's trial
    1 succeeds under one and fails under the other).
    """
    return row['status'] == 'ok' and float(row['limit_time_s']) == 0.0


@pytest.mark.slow
@pytest.mark.parametrize('scenario', TUNED_SCENARIOS)
@pytest.mark.parametrize('law', LAWS)
def test_committed_tune_draws_the_same_first_trials(tmp_path, scenario, law):
    """
    Re-run the first 2 trials of the committed rehab tune (full 8 s runs).

    What no CPU changes is compared exactly: the parameters the seeded sampler drew (trial 0 is
    the start file's values, trial 1 the first random draw). A well-conditioned trial's status
    and values must agree within REPRODUCE_RTOL; a trial near instability is compared by its
    parameters only.
    """
    args = _tune_args(scenario, law)
    seed = args[args.index('--seed') + 1]
    start = args[args.index('--start') + 1]
    # the same budget for every law: 150 trials, one worker (a reproducible order)
    assert args[args.index('--trials') + 1] == '150' and args[args.index('--workers') + 1] == '1'
    assert start == ('table3' if scenario == 'rehab' else 'tuned:rehab')
    assert args[args.index('--scenario') + 1] == scenario
    code = tune.main(['--controller', law, '--scenario', scenario, '--trials', '2', '--seed',
                      seed, '--start', start, '--workers', '1', '--out', str(tmp_path / 'out'),
                      '--quiet'])
    assert code == 0 or code == 1  # 1: no trial succeeded among the first two (allowed)
    fresh = _rows(tmp_path / 'out' / 'trials.csv')
    old = _rows(tuned_gains_path(scenario, law).with_suffix('.trials.csv'))[:2]
    params = tune.parameter_names(law)
    assert [[r[p] for p in params] for r in fresh] == [[r[p] for p in params] for r in old]
    assert [r['trial'] for r in fresh] == [r['trial'] for r in old]
    for new, committed in zip(fresh, old):
        if not _well_conditioned(committed):
            continue
        assert new['status'] == committed['status'], (law, committed['trial'])
        for column in _VALUE_COLUMNS:
            assert math.isclose(float(new[column]), float(committed[column]),
                                rel_tol=REPRODUCE_RTOL), (law, committed['trial'], column)


@pytest.mark.slow
@pytest.mark.parametrize('scenario', TUNED_SCENARIOS)
@pytest.mark.parametrize('law', LAWS)
def test_committed_tuned_gains_reproduce_their_best_objective(scenario, law):
    """
    The committed gains file, run again, gives the objective its header and trials.csv state.

    The gains are what a user loads (``--gains``, ``gains_file:=``), so this runs the file
    itself, not the trial's parameters. Within REPRODUCE_RTOL on any machine of this kind with
    the pinned BLAS kernels (a tune's best trial can be near instability: tde2's earlier best
    moved 8.5 % between two kernels, which is why the kernels are pinned).
    """
    from exo_control.experiment import compute_metrics, Experiment
    from exo_graph.numerics import blas_core, PINNED_CORE
    assert blas_core() == PINNED_CORE, (
        f'OpenBLAS computes with {blas_core()} kernels here, not the pinned {PINNED_CORE}: run '
        'the tests through scripts/test.sh (env.sh sets OPENBLAS_CORETYPE)')
    path = tuned_gains_path(scenario, law)
    header = '\n'.join(path.read_text().splitlines()[:3])
    rows = _rows(path.with_suffix('.trials.csv'))
    best = min((r for r in rows if r['status'] == 'ok'), key=lambda r: float(r['objective']))
    assert f"best trial {best['trial']}: objective {float(best['objective']):.6g}" in header
    args = _tune_args(scenario, law)
    duration = float(args[args.index('--duration') + 1]) if '--duration' in args else 8.0
    switch_at = float(args[args.index('--switch-at') + 1]) if '--switch-at' in args else 4.0
    with Experiment(controller=law, scenario=scenario, duration=duration, switch_at=switch_at,
                    gains_path=path) as exp:
        metrics = compute_metrics(exp, exp.run())
    terms = tune.objective_terms(metrics)
    assert math.isclose(tune.objective_value(**terms), float(best['objective']),
                        rel_tol=REPRODUCE_RTOL), (law, tune.objective_value(**terms), best)
    for column, value in terms.items():
        assert math.isclose(value, float(best[column]), rel_tol=REPRODUCE_RTOL), (law, column)


#: The committed delay-robust tune (``--delays 0,1,2,3``) of the default scenario and law.
DELAY_ROBUST = tuned_gains_path('rehab', 'mfanftsmc').with_name('mfanftsmc_delay_robust.yaml')


@pytest.mark.slow
def test_committed_delay_robust_gains_reproduce_every_delay():
    """
    The delay-robust gains file, run at each of its tune's command delays, gives each delay's
    figures of its trials.csv, the worst of them is the header's objective, and its nominal
    (0-step) max ankle error is the lockstep figure the realtime simulator reads from it.
    """
    from exo_control.experiment import compute_metrics, Experiment
    from exo_sim.tracking import lockstep_figure
    header = '\n'.join(DELAY_ROBUST.read_text().splitlines()[:12])
    args = DELAY_ROBUST.read_text().splitlines()[1].split('ros2 run exo_control tune ', 1)[1]
    delays = tune.parse_delays(args.split('--delays ', 1)[1].split()[0])
    assert delays == (0, 1, 2, 3)
    rows = _rows(DELAY_ROBUST.with_suffix('.trials.csv'))
    best = min((r for r in rows if r['status'] == 'ok'), key=lambda r: float(r['objective']))
    assert f"best trial {best['trial']}: objective {float(best['objective']):.6g}" in header
    worst = 0.0
    for d in delays:
        with Experiment(controller='mfanftsmc', scenario='rehab', duration=8.0, switch_at=4.0,
                        gains_path=DELAY_ROBUST, command_delay=d) as exp:
            terms = tune.objective_terms(compute_metrics(exp, exp.run()))
        value = tune.objective_value(**terms)
        assert math.isclose(value, float(best[f'delay{d}.objective']),
                            rel_tol=REPRODUCE_RTOL), (d, value, best[f'delay{d}.objective'])
        for column, v in terms.items():
            assert math.isclose(v, float(best[f'delay{d}.{column}']), rel_tol=REPRODUCE_RTOL), \
                (d, column)
        worst = max(worst, value)
        if d == 0:
            nominal = terms['max_ankle_error_m']
    assert math.isclose(worst, float(best['objective']), rel_tol=REPRODUCE_RTOL)
    figure = lockstep_figure(DELAY_ROBUST)
    assert figure is not None and (figure.duration_s, figure.switch_at_s) == (8.0, 4.0)
    assert figure.max_ankle_error_m == pytest.approx(nominal, abs=5e-7)  # the header's 3 decimals
