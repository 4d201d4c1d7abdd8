"""Tests of the disturbance sweep (``exo_bringup.study.sweep``): the plan's mappings, one point,
the ratios, determinism across processes, the figure, the Markdown and the argument errors.

Short runs (0.3 s, switch at 0.15 s), two laws and two values per sweep, rehab's tuned gains
(the rehab_spastic ones may not exist yet)."""

import copy
import json
import math
from types import MappingProxyType

import pytest
import yaml

from exo_bringup.study import sweep as sw
from exo_description.scenario import load_scenario, tuned_gains_path

LAWS = ('mfc', 'mfanftsmc')
VALUES = {'breakaway': (0, 18), 'delay': (1, 3), 'reflex_gain': (0, 2)}
SHORT = {'duration': 0.3, 'switch_at': 0.15}
HIP, ANKLE = 'left_hip_fe', 'right_ankle_fe'


def _gains(laws=LAWS):
    return {law: tuned_gains_path('rehab', law) for law in laws}


def _strip(entry):
    """An entry without its wall time (the one number that differs between runs)."""
    return {k: v for k, v in entry.items() if k != 'wall_s'}


def _files():
    sc = load_scenario('rehab_spastic')
    with open(sc.device_path, encoding='utf-8') as f:
        device = yaml.safe_load(f)
    with open(sc.wearer_path, encoding='utf-8') as f:
        wearer = yaml.safe_load(f)
    return device, wearer


def _tables(md):
    """Every table of ``md``: lists of rows (cells), header first, separator dropped."""
    tables, rows = [], []
    for line in md.splitlines() + ['']:
        if line.startswith('|'):
            rows.append([c.strip() for c in line.strip().strip('|').split('|')])
        elif rows:
            assert set(rows[1][0]) == {'-'}
            tables.append([rows[0]] + rows[2:])
            rows = []
    return tables


@pytest.fixture(scope='module')
def points():
    return sw.plan_sweep(laws=LAWS, sweeps=VALUES)


@pytest.fixture(scope='module')
def swept(points):
    """The small sweep, run once with two worker processes (spawned)."""
    calls = []
    result = sw.run_sweep(points, gains=_gains(), workers=2,
                          progress=lambda done, total, entry: calls.append((done, total, entry)),
                          **SHORT)
    return result, calls


# ----------------------------------------------------------------------------------------------
# the plan
# ----------------------------------------------------------------------------------------------

def test_sweeps_are_read_only_and_hold_the_scenario_values():
    assert isinstance(sw.SWEEPS, MappingProxyType)
    with pytest.raises(TypeError):
        sw.SWEEPS['delay'] = None
    assert sw.SWEEPS['breakaway'].values == (0, 5, 10, 15, 18, 20, 25)
    assert sw.SWEEPS['delay'].values == (1, 2, 3, 4)
    assert sw.SWEEPS['reflex_gain'].values == (0.0, 0.5, 1.0, 1.5, 2.0)
    nominal = sw.scenario_values()
    assert nominal == {'breakaway': 18.0, 'delay': 3, 'reflex_gain': 1.0}
    for name, value in nominal.items():
        assert value in sw.SWEEPS[name].values
    assert len(sw.plan_sweep()) == 3 * (7 + 4 + 5)


def test_plan_puts_the_values_into_the_mappings(points):
    device, wearer = _files()
    drives = device['drives']
    assert [(p.sweep, p.value, p.law) for p in points] == [
        (s, v, law) for s, values in VALUES.items() for v in values for law in LAWS]
    at = {(p.sweep, p.value, p.law): p for p in points}
    # breakaway 0 %: no friction at all
    d0 = at['breakaway', 0, 'mfc'].device['drives']
    assert all(d['breakaway'] == 0.0 and d['sliding'] == 0.0 for d in d0.values())
    # 18 %: the device file's own values, exactly (10.8 / 5.4 hip and knee, 7.2 / 3.6 ankle)
    p18 = at['breakaway', 18, 'mfanftsmc']
    assert p18.nominal and p18.device['drives'][HIP]['breakaway'] == 10.8
    assert p18.device['drives'][HIP]['sliding'] == 5.4
    assert p18.device['drives'][ANKLE]['breakaway'] == 7.2
    assert p18.device['drives'][ANKLE]['sliding'] == 3.6
    assert p18.device == device and p18.wearer == wearer
    # 5 %: of each drive's rated torque, sliding half of it
    d5 = sw.plan_sweep(laws=('mfc',), sweeps={'breakaway': (5,)})[0].device['drives']
    assert (d5[HIP]['breakaway'], d5[HIP]['sliding']) == (3.0, 1.5)
    assert (d5[ANKLE]['breakaway'], d5[ANKLE]['sliding']) == (2.0, 1.0)
    # delay: every drive, the rest the scenario's
    p1 = at['delay', 1, 'mfc']
    assert {d['delay_cycles'] for d in p1.device['drives'].values()} == {1}
    assert p1.device['drives'][HIP]['breakaway'] == drives[HIP]['breakaway']
    assert p1.wearer == wearer and not p1.nominal
    assert at['delay', 3, 'mfc'].nominal
    assert {d['delay_cycles'] for d in at['delay', 3, 'mfc'].device['drives'].values()} == {3}
    # reflex gain: only reflex.gain_scale changes
    p2 = at['reflex_gain', 2, 'mfc']
    assert p2.wearer['reflex']['gain_scale'] == 2.0 and p2.device == device
    assert at['reflex_gain', 0, 'mfc'].wearer['reflex']['gain_scale'] == 0.0
    rest = {k: v for k, v in p2.wearer['reflex'].items() if k != 'gain_scale'}
    assert rest == {k: v for k, v in wearer['reflex'].items() if k != 'gain_scale'}
    # every point has its own copies (the file's anchors share hip entries)
    p1.device['drives'][HIP]['delay_cycles'] = 99
    assert p1.device['drives']['right_hip_fe']['delay_cycles'] == 1
    assert at['delay', 1, 'mfanftsmc'].device['drives'][HIP]['delay_cycles'] == 1


# ----------------------------------------------------------------------------------------------
# running
# ----------------------------------------------------------------------------------------------

KEYS = {'status', 'reason', 'max_ankle_error_m', 'feet_max_abs_m', 'limit_slow_s', 'limit_s',
        'tde_error_rms_Nm', 'tde_error_max_Nm', 'wall_s'}


def test_run_point_keys_and_same_numbers_as_the_worker(points, swept):
    result, _ = swept
    point = points[1]  # breakaway 0 %, mfanftsmc
    out = sw.run_point(point, gains=_gains(), **SHORT)
    assert set(out) == KEYS
    assert out['status'] == 'ok' and out['reason'] == ''
    feet = out['feet_max_abs_m']
    assert set(feet) == {'left', 'right'} and all(len(v) == 3 for v in feet.values())
    assert out['max_ankle_error_m'] == max(max(v) for v in feet.values()) > 0
    assert 0 <= out['limit_slow_s'] <= out['limit_s']
    assert 0 < out['tde_error_rms_Nm'] <= out['tde_error_max_Nm']
    assert out['wall_s'] > 0
    entry = result['points'][1]
    assert (entry['sweep'], entry['value'], entry['law']) == ('breakaway', 0, 'mfanftsmc')
    assert _strip(entry) == {'sweep': 'breakaway', 'value': 0, 'law': 'mfanftsmc',
                             'nominal': False, **_strip(out)}


def test_sweep_result_progress_and_a_ratio_by_hand(points, swept):
    result, calls = swept
    assert [c[0] for c in calls] == list(range(1, len(points) + 1))
    assert {c[1] for c in calls} == {len(points)}
    assert sorted((c[2]['sweep'], c[2]['value'], c[2]['law']) for c in calls) == sorted(
        (p.sweep, p.value, p.law) for p in points)
    assert all(p['status'] == 'ok' for p in result['points'])
    meta = result['meta']
    assert meta['laws'] == list(LAWS) and meta['scenario'] == 'rehab_spastic'
    assert [s['name'] for s in meta['sweeps']] == list(VALUES)
    assert [tuple(s['values']) for s in meta['sweeps']] == list(VALUES.values())
    assert meta['gains'] == {law: str(p) for law, p in _gains().items()}
    assert meta['workers'] == 2 and meta['start_method'] == 'spawn'
    back = json.loads(json.dumps(result, allow_nan=False))  # JSON-serialisable, strictly
    at = {(p['sweep'], p['value'], p['law']): p for p in result['points']}
    num = at['delay', 1, 'mfanftsmc']['max_ankle_error_m']
    den = at['delay', 1, 'mfc']['max_ankle_error_m']
    rat = sw.ratios(result)
    assert set(rat) == set(VALUES) and set(rat['delay']) == {1, 3}
    assert rat['delay'][1] == {'mfanftsmc/mfc': num / den}
    assert sw.ratios(back)['delay'][1]['mfanftsmc/mfc'] == num / den
    # the nominal point is the same run in every sweep
    for law in LAWS:
        runs = [{k: v for k, v in _strip(p).items() if k not in ('sweep', 'value')}
                for p in result['points'] if p['nominal'] and p['law'] == law]
        assert len(runs) == 2 and runs[0] == runs[1]  # breakaway 18 %, delay 3 (not gain 0, 2)


def test_deterministic_in_process_and_across_processes(points, swept):
    result, _ = swept
    again = sw.run_sweep(points[:4], gains=_gains(), workers=1, **SHORT)
    assert again['meta']['start_method'] == 'in-process'
    assert [_strip(p) for p in again['points']] == [_strip(p) for p in result['points'][:4]]


def test_a_failing_run_is_a_failed_point(points, tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('not: [valid\n')
    out = sw.run_point(points[0], gains={'mfc': bad}, **SHORT)
    assert set(out) == KEYS and out['status'] == 'fail'
    assert 'bad.yaml' in out['reason'] and '\n' not in out['reason']
    assert out['max_ankle_error_m'] is None and out['feet_max_abs_m'] is None


def test_non_finite_metrics_fail_the_point(points, monkeypatch):
    from exo_control import experiment
    real = experiment.compute_metrics

    def poisoned(exp, records):
        metrics = real(exp, records)
        metrics['feet']['left']['max_abs_m'][1] = math.nan
        return metrics

    monkeypatch.setattr(experiment, 'compute_metrics', poisoned)
    out = sw.run_point(points[0], gains=_gains(), duration=0.05, switch_at=None)
    assert out['status'] == 'fail' and 'non-finite' in out['reason']
    assert out['max_ankle_error_m'] is None


# ----------------------------------------------------------------------------------------------
# figure and Markdown
# ----------------------------------------------------------------------------------------------

def _with_failure(result):
    failed = copy.deepcopy(result)
    for p in failed['points']:
        if (p['sweep'], p['value'], p['law']) == ('breakaway', 18, 'mfanftsmc'):
            p.update(status='fail', reason='non-finite state at t = 0.100 s',
                     max_ankle_error_m=None, feet_max_abs_m=None, tde_error_rms_Nm=None)
    return failed


def test_figure_is_a_png(swept, tmp_path):
    result, _ = swept
    for name, res in (('ok.png', result), ('failed.png', _with_failure(result))):
        path = tmp_path / name
        sw.sweep_figure(res, path)
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    spread = copy.deepcopy(result)  # ratios over 10x apart: the log axis
    for p in spread['points']:
        if p['law'] == 'mfanftsmc' and p['sweep'] == 'delay' and p['value'] == 1:
            p['max_ankle_error_m'] *= 50
    sw.sweep_figure(spread, tmp_path / 'log.png')
    assert (tmp_path / 'log.png').read_bytes()[:4] == b'\x89PNG'


def test_markdown_tables(swept):
    result, _ = swept
    md = sw.render_markdown(result, figure=('docs/figures/sweep.png', 'the sweep'))
    assert '<!--' not in md and md.startswith('### ')
    tables = _tables(md)
    assert len(tables) == 3
    at = {(p['sweep'], p['value'], p['law']): p for p in result['points']}
    rat = sw.ratios(result)
    for table, (name, values) in zip(tables, VALUES.items()):
        head = table[0]
        assert head[1:] == ['MFC max ankle error (mm)', 'MFANFTSMC max ankle error (mm)',
                            'MFANFTSMC/MFC', 'TDE error rms (N m), MFC',
                            'TDE error rms (N m), MFANFTSMC']
        assert len(table) == 1 + len(values)
        for row, value in zip(table[1:], values):
            assert row[0].split()[0] == f'{value:g}'
            assert ('*(scenario)*' in row[0]) == at[name, value, 'mfc']['nominal']
            assert row[1] == f'{at[name, value, "mfc"]["max_ankle_error_m"] * 1e3:.1f}'
            assert row[2] == f'{at[name, value, "mfanftsmc"]["max_ankle_error_m"] * 1e3:.1f}'
            assert row[3] == f'{rat[name][value]["mfanftsmc/mfc"]:.2f}'
            assert row[4] == f'{at[name, value, "mfc"]["tde_error_rms_Nm"]:.3g}'
    assert '![disturbance sweep](docs/figures/sweep.png)' in md
    assert sw.render_markdown(result) == sw.render_markdown(json.loads(json.dumps(result)))


def test_markdown_shows_a_failed_point(swept):
    result, _ = swept
    md = sw.render_markdown(_with_failure(result), level=2)
    assert md.startswith('## ')
    row = next(r for r in _tables(md)[0][1:] if r[0].startswith('18'))
    assert row[2] == 'fail[^sweep-1]' and row[3] == '–' and row[5] == '–'
    assert row[1] != '–'  # MFC's run is still shown
    notes = [ln for ln in md.splitlines() if ln.startswith('[^sweep-')]
    assert notes == ['[^sweep-1]: MFANFTSMC at breakaway 18 % of rated torque: non-finite '
                     'state at t = 0.100 s']
    assert sw.ratios(_with_failure(result))['breakaway'][18] == {'mfanftsmc/mfc': None}


# ----------------------------------------------------------------------------------------------
# argument errors
# ----------------------------------------------------------------------------------------------

def _one_line(exc_info, *words):
    text = str(exc_info.value)
    assert '\n' not in text and text
    for w in words:
        assert w in text, text


@pytest.mark.parametrize('kwargs, words', [
    ({'laws': ('mfc', 'pid')}, ('laws', "'pid'", 'mfanftsmc')),
    ({'laws': ()}, ('laws',)),
    ({'laws': 'mfc'}, ('laws',)),
    ({'laws': ('mfc', 'mfc')}, ('laws', 'twice')),
    ({'sweeps': {'friction': (1, 2)}}, ('sweeps', "'friction'", 'breakaway')),
    ({'sweeps': {'delay': ()}}, ('sweeps', 'delay', 'non-empty')),
    ({'sweeps': {}}, ('sweeps',)),
    ({'sweeps': {'delay': (1.5,)}}, ('delay', 'whole')),
    ({'sweeps': {'delay': (-1,)}}, ('delay',)),
    ({'sweeps': {'breakaway': (120,)}}, ('breakaway', '120')),
    ({'sweeps': {'reflex_gain': (-0.5,)}}, ('reflex_gain',)),
    ({'sweeps': {'reflex_gain': (float('nan'),)}}, ('reflex_gain', 'finite')),
    ({'sweeps': {'reflex_gain': (1, 1)}}, ('reflex_gain', 'twice')),
])
def test_plan_errors(kwargs, words):
    with pytest.raises(ValueError) as info:
        sw.plan_sweep(**kwargs)
    _one_line(info, *words)


@pytest.mark.parametrize('kwargs, words', [
    ({'duration': -1.0}, ('duration', '-1')),
    ({'duration': 0}, ('duration',)),
    ({'duration': float('inf')}, ('duration',)),
    ({'switch_at': -0.1}, ('switch_at',)),
    ({'gains': {'mfanftsmc': 'x.yaml'}}, ('gains', "'mfc'")),
    ({'gains': {'mfc': '/nonexistent/mfc.yaml', 'mfanftsmc': '/nonexistent/m.yaml'}},
     ('gains', 'does not exist')),
])
def test_run_errors(points, kwargs, words):
    args = {'gains': _gains(), **SHORT, **kwargs}
    with pytest.raises(ValueError) as info:
        sw.run_point(points[0], **args)
    _one_line(info, *words)
    with pytest.raises(ValueError) as info:
        sw.run_sweep(points[:2], **args)
    _one_line(info, *words)


@pytest.mark.parametrize('kwargs, words', [
    ({'workers': 0}, ('workers',)),
    ({'workers': 1.5}, ('workers',)),
    ({'progress': 'print'}, ('progress',)),
    ({'start_method': 'threads'}, ('start_method',)),
])
def test_run_sweep_errors(points, kwargs, words):
    with pytest.raises(ValueError) as info:
        sw.run_sweep(points[:2], gains=_gains(), **SHORT, **kwargs)
    _one_line(info, *words)
    with pytest.raises(ValueError) as info:
        sw.run_sweep([], gains=_gains(), **SHORT)
    _one_line(info, 'points')
    with pytest.raises(ValueError) as info:
        sw.run_point({'sweep': 'delay'}, gains=_gains(), **SHORT)
    _one_line(info, 'point')


def test_ratios_need_mfc_and_a_result(swept):
    result, _ = swept
    no_mfc = copy.deepcopy(result)
    no_mfc['meta']['laws'] = ['mfanftsmc']
    with pytest.raises(ValueError) as info:
        sw.ratios(no_mfc)
    _one_line(info, 'mfc')
    with pytest.raises(ValueError) as info:
        sw.ratios({'points': []})
    _one_line(info, 'result')
    with pytest.raises(ValueError) as info:
        sw.render_markdown(result, level=0)
    _one_line(info, 'level')
