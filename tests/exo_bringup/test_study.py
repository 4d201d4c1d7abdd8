"""Tests of the comparison study (``study``): plan, domains, usage errors, results, resume, and
one real quick study through Ray."""

import json
import math
import os
import re
import statistics
import sys
from pathlib import Path

import pytest

from procs import Process

from exo_bringup import study
from exo_bringup.main_job import recorded_topics
from exo_bringup.study import cli as study_cli, plan as study_plan, run as study_run
from exo_bringup.study.plan import (RunSpec, StudyError, assign_domains, bag_gaps,
                                    default_domain_base, gains_file, plan_runs, robustness_group)
from exo_bringup.study.render import (FIGURES, MARKER_BEGIN, MARKER_END, claim_verdict, mean_std,
                                      render_results, replace_section)

ROS2 = [sys.executable, '-m', 'ros2_lite.cli']
LEG = ('hip_aa', 'hip_ei', 'hip_fe', 'knee_fe', 'ankle_fe')
JOINTS = tuple(f'{s}_{j}' for s in ('left', 'right') for j in LEG)
LAWS = ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')


# ----------------------------------------------------------------------------------------------
# helpers
# ----------------------------------------------------------------------------------------------

def _table_after(md: str, heading: str):
    """Rows (lists of cell strings, header first) of the first table after ``heading``."""
    lines = md.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.lstrip('#').strip() == heading)
    rows = []
    for ln in lines[start + 1:]:
        if ln.startswith('|'):
            rows.append([c.strip() for c in ln.strip('|').split('|')])
        elif rows:
            break
    assert rows and set(rows[1][0]) == {'-'}, f'no table after {heading!r}'
    return [rows[0]] + rows[2:]


def _close(text, value, *, decimals):
    """Whether a cell shows ``value`` rounded to ``decimals``."""
    return abs(float(text) - value) <= 0.5 * 10 ** -decimals + 1e-12


def _foot(bag, side, axis):
    return bag['feet'][side]['max_abs_m'][axis]


def _bag(ly, lz, ry, rz, *, ts=4.08, slow=(0.0,) * 10, frac=(0.0,) * 10, hip=0.1):
    """A metrics.json bag entry: max ankle errors (m), per-joint slow-mode limit time and
    at-limit fraction (in JOINTS order)."""
    joints = {j: {'max_abs_e': 0.01, 'time_at_limit_s': f * 8.0, 'at_limit_fraction': f,
                  'time_at_limit_before_switch_s': s}
              for j, s, f in zip(JOINTS, slow, frac)}
    joints['left_hip_fe']['max_abs_e'] = hip
    return {'switch': {'time_s': ts}, 'joints': joints,
            'feet': {'left': {'max_abs_m': [1e-3, ly, lz]},
                     'right': {'max_abs_m': [1e-3, ry, rz]}}}


META = {'duration': 8.0, 'intention_at': 4.0, 'command': 'ros2 run exo_bringup study',
        'date': 'today', 'wall': {}, 'scenarios': {'rehab': 'slow gait', 'paper': 'fast gait'}}


def _spec(label):
    """The RunSpec of a label of the default plan."""
    return {s.label: s for s in plan_runs(LAWS, True, noise_seeds=3)}[label]


def _run_study(args, domain, timeout=600):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    proc = Process(ROS2 + ['run', 'exo_bringup', 'study', *map(str, args)], name='study',
                   new_session=True, env=env)
    try:
        code = proc.wait(timeout=timeout)
    finally:
        proc.kill_group()
    return code, proc.output


# ----------------------------------------------------------------------------------------------
# the plan and the domains
# ----------------------------------------------------------------------------------------------

def test_plan_runs_default_grid_labels_and_robustness():
    runs = plan_runs(LAWS, robustness=True)
    labels = [r.label for r in runs]
    # table3 on the scenarios without a device, rehab's gains on those with one
    groups = [('rehab', 'tuned'), ('rehab', 'table3'), ('rehab_device', 'tuned'),
              ('rehab_device', 'rehab-tuned'), ('rehab_spastic', 'tuned'),
              ('rehab_spastic', 'rehab-tuned'), ('paper', 'tuned'), ('paper', 'table3')]
    nominal = [f'{s}_{g}_{c}' for s, g in groups for c in LAWS]
    assert labels[:32] == nominal
    robust = labels[32:]
    assert len(runs) == 32 + 4 * (2 + 5) == 60 and len(set(labels)) == 60
    assert robust[:7] == ['rehab_tuned_mfc_mass-30', 'rehab_tuned_mfc_mass+30'] + [
        f'rehab_tuned_mfc_noise_s{k}' for k in range(1, 6)]
    assert robust[-1] == 'rehab_tuned_tde2_noise_s5'
    by = {r.label: r for r in runs}
    assert by['rehab_tuned_mfanftsmc_mass-30'].body_mass == 52.5
    assert by['rehab_tuned_nftsmc_mass+30'].body_mass == 97.5
    assert all(r.body_mass == 75.0 for r in runs if not r.variant.startswith('mass'))
    noisy = by['rehab_tuned_tde2_noise_s3']
    assert (noisy.noise_q_std, noisy.noise_qdot_std, noisy.noise_seed) == (1e-3, 1e-2, 3)
    assert noisy.group == ('rehab', 'tuned') and noisy.nominal_label == 'rehab_tuned_tde2'
    assert all(r.noise_q_std == 0 and r.noise_seed == 0 for r in runs if r.variant != 'noise')
    assert all(r.group == ('rehab', 'tuned') for r in runs[32:])
    assert 'noise_seed:=3' in noisy.launch_args() and 'noise_qdot_std:=0.01' in \
        noisy.launch_args()
    assert 'body_mass:=52.5' in by['rehab_tuned_mfc_mass-30'].launch_args()
    assert by['paper_table3_mfc'] == RunSpec('paper_table3_mfc', 'mfc', 'paper', 'table3')
    # rehab's tuned gains on a device scenario
    assert gains_file('rehab_spastic', 'rehab-tuned', 'mfc') == gains_file('rehab', 'tuned',
                                                                           'mfc')


def test_plan_runs_robustness_group_and_options():
    assert robustness_group(('paper', 'rehab'), ('table3', 'tuned')) == ('paper', 'tuned')
    assert robustness_group(('rehab',), ('table3',)) == ('rehab', 'table3')
    runs = plan_runs(('mfc',), True, scenarios=('paper',), gain_sets=('table3',), noise_seeds=2)
    assert [r.label for r in runs] == ['paper_table3_mfc', 'paper_table3_mfc_mass-30',
                                       'paper_table3_mfc_mass+30', 'paper_table3_mfc_noise_s1',
                                       'paper_table3_mfc_noise_s2']
    assert [r.label for r in plan_runs(('tde2', 'mfc'), False, scenarios=('rehab',),
                                       gain_sets=('table3', 'tuned'))] == [
        'rehab_table3_tde2', 'rehab_table3_mfc', 'rehab_tuned_tde2', 'rehab_tuned_mfc']
    with pytest.raises(StudyError, match='--noise-seeds 0: expected >= 1'):
        plan_runs(('mfc',), True, noise_seeds=0)


def test_domains_are_distinct_in_range_and_follow_the_environment():
    domains = assign_domains(44, 43)
    assert domains == list(range(43, 87))
    wrapped = assign_domains(10, 228)
    assert wrapped == [228, 229, 230, 231, 232, 0, 1, 2, 3, 4]
    full = assign_domains(233, 100)
    assert sorted(full) == list(range(0, 233))
    assert default_domain_base({'ROS_DOMAIN_ID': '42'}) == 43
    assert default_domain_base({'ROS_DOMAIN_ID': '232'}) == 0
    assert default_domain_base({}) == 1 and default_domain_base({'ROS_DOMAIN_ID': ''}) == 1
    with pytest.raises(StudyError, match='only 233 exist'):
        assign_domains(234, 0)
    with pytest.raises(StudyError, match='--domain-base 233: expected 0..232'):
        assign_domains(1, 233)
    with pytest.raises(StudyError, match="ROS_DOMAIN_ID='x' is not an integer"):
        default_domain_base({'ROS_DOMAIN_ID': 'x'})


# ----------------------------------------------------------------------------------------------
# usage errors
# ----------------------------------------------------------------------------------------------

@pytest.fixture
def no_tuned(monkeypatch, tmp_path):
    """Tuned gains files that do not exist (tmp_path/tuned/<scenario>/<law>.yaml)."""
    import exo_description.scenario as sc
    monkeypatch.setattr(sc, 'tuned_gains_path',
                        lambda s, law: tmp_path / 'tuned' / s / f'{law}.yaml')
    return tmp_path / 'tuned'


@pytest.mark.parametrize('args, match', [
    (['--duration', '0'], '--duration 0: expected > 0'),
    (['--duration', 'nan'], '--duration nan: expected a finite number'),
    (['--duration', 'abc'], "argument --duration: invalid float value: 'abc'"),
    (['--duration', '2', '--intention-at', '2'], '--intention-at 2: expected 0 <= t'),
    (['--controllers', 'mfc,pid'], "unknown controller 'pid'"),
    (['--controllers', 'mfc,mfc'], "'mfc' given twice"),
    (['--scenarios', 'rehab,moon'], "--scenarios: unknown scenario 'moon' (known: paper, rehab"),
    (['--scenarios', 'rehab,'], '--scenarios'),
    (['--gain-sets', 'table3,best'], "--gain-sets: unknown gain set 'best'; choose from tuned, "
                                     "rehab-tuned, table3"),
    (['--switch-at', '3', '--intention-at', '3'], '--switch-at and --intention-at: give one'),
    (['--switch-at', '9'], '--switch-at 9: expected 0 <= t < --duration (8 s)'),
    (['--gain-sets', 'table3,table3'], "'table3' given twice"),
    (['--noise-seeds', '0'], '--noise-seeds 0: expected >= 1'),
    (['--noise-seeds', 'x'], "argument --noise-seeds: invalid int value: 'x'"),
    (['--domain-base', '233'], '--domain-base 233: expected 0..232'),
    (['--domain-base', '-1'], '--domain-base -1: expected 0..232'),
    (['--domain-base', '1.5'], "argument --domain-base: invalid int value: '1.5'"),
    (['--workers', '0'], '--workers 0: expected >= 1'),
    (['--address', '127.0.0.1:1'], '--address: no Ray cluster answers at 127.0.0.1:1'),
    (['--address', 'localhost:x'], "--address: 'localhost:x' is not host:port"),
    (['--bogus'], 'unrecognized arguments: --bogus'),
])
def test_bad_arguments_exit_2_with_one_line(args, match, capsys, tmp_path):
    base = ['--gain-sets', 'table3'] if '--gain-sets' not in args else []
    assert study.main(base + args + ['--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and err.startswith('study: error: '), err
    assert match in err
    assert not (tmp_path / 'o').exists()


def test_missing_tuned_gains_name_the_file_and_the_tune_command(no_tuned, capsys, tmp_path):
    assert study.main(['--scenarios', 'paper', '--controllers', 'tde2',
                       '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert f'({no_tuned / "paper" / "tde2.yaml"} is missing)' in err
    assert '`ros2 run exo_control tune --controller tde2 --scenario paper' in err
    assert not (tmp_path / 'o').exists()


def test_bad_output_and_readme_exit_2_with_one_line(capsys, tmp_path):
    busy = tmp_path / 'busy'
    busy.mkdir()
    (busy / 'x').write_text('x')
    readme = tmp_path / 'README.md'
    readme.write_text('# no markers\n')
    foreign = tmp_path / 'foreign'
    (foreign / 'rehab_table3_mfc').mkdir(parents=True)
    (foreign / 'rehab_table3_mfc' / 'notes.txt').write_text('mine')
    common = ['--scenarios', 'rehab', '--gain-sets', 'table3', '--controllers', 'mfc']
    cases = [(['--out', str(busy)], 'exists and is not empty (use --resume'),
             (['--out', str(foreign), '--resume'],
              'is not an unfinished run of the study (holds notes.txt)'),
             (['--out', str(tmp_path / 'o'), '--readme', str(tmp_path / 'nope.md')],
              'cannot read it'),
             (['--out', str(tmp_path / 'o'), '--readme', str(readme)], 'once each, found 0'),
             (['--out', str(tmp_path / 'o'), '--docs', str(busy / 'x')], 'is not a folder')]
    for args, match in cases:
        assert study.main(common + args) == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and match in err, err
    assert readme.read_text() == '# no markers\n'
    assert (foreign / 'rehab_table3_mfc' / 'notes.txt').read_text() == 'mine'


# ----------------------------------------------------------------------------------------------
# results.md from a hand-made metrics.json
# ----------------------------------------------------------------------------------------------

def test_replace_section_keeps_the_markers_and_everything_outside():
    text = f'# T\nintro\n{MARKER_BEGIN}\nold table\nold text\n{MARKER_END}\ntail\n'
    new = replace_section(text, '\nNEW\nsection\n')
    assert new == f'# T\nintro\n{MARKER_BEGIN}\nNEW\nsection\n{MARKER_END}\ntail\n'
    assert replace_section(new, 'NEW\nsection') == new  # idempotent
    with pytest.raises(StudyError, match='found 2 and 1'):
        replace_section(f'{MARKER_BEGIN} a {MARKER_BEGIN} b {MARKER_END}', 'x')
    with pytest.raises(StudyError, match='comes before'):
        replace_section(f'{MARKER_END} a {MARKER_BEGIN}', 'x')


def test_claim_verdict_hand_cases():
    def r(ly, lz, ry, rz):
        return {'left': {'y': ly, 'z': lz}, 'right': {'y': ry, 'z': rz}}
    assert claim_verdict(r(0.4, 0.45, 0.25, 0.3)) == {'left': True, 'right': True,
                                                      'overall': 'yes'}
    assert claim_verdict(r(0.4, 0.5, 0.2, 0.2))['overall'] == 'partly'  # left z at 0.50
    assert claim_verdict(r(0.4, 0.4, 0.2, 0.31)) == {'left': True, 'right': False,
                                                     'overall': 'partly'}
    assert claim_verdict(r(1.1, 0.9, 0.8, None))['overall'] == 'no'


# Noise seeds of the hand case: left y of rehab_tuned_mfc's three noisy runs (m).
NOISY_LY = (0.0102, 0.0110, 0.0094)


def _doc():
    """Two scenarios x two gain sets (mfc, mfanftsmc, nftsmc nominal), robustness for mfc."""
    slow = (0.0,) * 10
    bags = {
        # rehab tuned: MFANFTSMC meets the claim (4/10, 40/100 left; 5/20, 50/200 right)
        'rehab_tuned_mfc': _bag(0.010, 0.100, 0.020, 0.200, frac=(0.002,) * 10),
        'rehab_tuned_mfanftsmc': _bag(0.004, 0.040, 0.005, 0.050,
                                      frac=(0.0, 0.01) + (0.0,) * 8),
        'rehab_tuned_nftsmc': _bag(0.020, 0.050, 0.010, 0.100),
        # rehab table3: MFANFTSMC worse; slow-mode limit time 0.25 + 0.5 s
        'rehab_table3_mfc': _bag(0.04, 0.40, 0.05, 0.38),
        'rehab_table3_mfanftsmc': _bag(0.056, 0.425, 0.049, 0.417,
                                       slow=(0.25, 0.5) + (0.0,) * 8, frac=(0.05,) * 10),
        'rehab_table3_nftsmc': _bag(0.04, 0.40, 0.05, 0.38),
        'rehab_tuned_mfc_mass-30': _bag(0.011, 0.090, 0.020, 0.220),
        'rehab_tuned_mfc_mass+30': _bag(0.009, 0.100, 0.021, 0.200),
    }
    for seed, ly in enumerate(NOISY_LY, 1):
        bags[f'rehab_tuned_mfc_noise_s{seed}'] = _bag(ly, 0.100, 0.020, 0.200 + 0.01 * seed,
                                                      slow=slow)
    runs = [s for s in plan_runs(('mfc', 'mfanftsmc', 'nftsmc'), True, scenarios=('rehab',),
                                 gain_sets=('tuned', 'table3'), noise_seeds=3)
            if s.variant == 'nominal' or s.controller == 'mfc']
    assert sorted(s.label for s in runs) == sorted(bags)
    return {'bags': bags}, runs


def test_render_results_tables_from_hand_made_metrics():
    doc, runs = _doc()
    meta = dict(META, wall={'rehab_tuned_mfc': (40.0, 0.2)})
    md = render_results(doc, runs, meta, figures=[('report_rehab_tuned/fig7.png',
                                                   'rehab_tuned_fig7', 'errors')],
                        level=2, title='T')
    assert md.startswith('# T\n')
    assert '- scenario `rehab`: slow gait' in md and '- gains `tuned`: ' in md
    tuned = _table_after(md, 'rehab, tuned gains')
    assert tuned[0][:3] == ['run', 'law', 'Ts (s)']
    assert [r[0] for r in tuned[1:]] == [
        'rehab_tuned_mfc', 'rehab_tuned_mfanftsmc', 'rehab_tuned_nftsmc',
        'rehab_tuned_mfc_mass-30', 'rehab_tuned_mfc_mass+30', 'rehab_tuned_mfc_noise_s1',
        'rehab_tuned_mfc_noise_s2', 'rehab_tuned_mfc_noise_s3']
    # mfc: x 1 mm, 10.0/100.0/20.0/200.0 mm (y, z), no TDE error in the hand-made metrics, no
    # slow-mode limit, 0.2 % of the samples at the limit
    assert tuned[0][3:10] == ['left x (mm)', 'left y (mm)', 'left z (mm)', 'right x (mm)',
                              'right y (mm)', 'right z (mm)', 'TDE error rms (N m)']
    assert tuned[1] == ['rehab_tuned_mfc', 'mfc', '4.080', '1.0', '10.0', '100.0', '1.0',
                        '20.0', '200.0', '–', '0.000', '0.20', '40', '0.20']
    assert tuned[2][10:] == ['0.000', '0.10', '–', '–']  # one joint at 1 %: mean 0.1 %
    table3 = _table_after(md, 'rehab, table3 gains')
    assert table3[2][10:12] == ['0.750', '5.00']  # 0.25 + 0.5 s; 5 % on every joint
    assert ('rehab, tuned gains: in slow mode (before Ts) no run touches a torque limit; over '
            'the whole run at most 0.20 % of the samples are at the limit (rehab_tuned_mfc), '
            'all runs below 1 %.') in md
    assert ('rehab, table3 gains: in slow mode (before Ts) 1 of 3 runs touch a torque limit '
            '(longest 0.750 s, rehab_table3_mfanftsmc); over the whole run at most 5.00 % of '
            'the samples are at the limit (rehab_table3_mfanftsmc), not all runs below 1 %.') \
        in md
    joints = _table_after(md, 'Left leg: maximum joint error')
    assert joints[1] == ['rehab_tuned_mfc', '0.01', '0.01', '0.1', '0.01', '0.01']
    claim = _table_after(md, "MFANFTSMC against MFC: the paper's claim")
    assert claim[1] == ['rehab, tuned gains', '0.40', '0.40', '0.25', '0.25', 'yes', 'yes']
    # 56/40, 425/400, 49/50, 417/380
    assert claim[2] == ['rehab, table3 gains', '1.40', '1.06', '0.98', '1.10', 'no', 'no']
    others = _table_after(md, 'NFTSMC and TDE2 against MFC')
    assert others[1] == ['rehab, tuned gains', 'nftsmc', '2.00', '0.50', '0.50', '0.50']
    assert others[2] == ['rehab, table3 gains', 'nftsmc', '1.00', '1.00', '1.00', '1.00']
    mass = _table_after(md, 'Robustness (rehab, tuned gains, no retuning)')
    # 11/10, 90/100, 20/20, 220/200 and 9/10, 100/100, 21/20, 200/200
    assert mass[1:] == [['rehab_tuned_mfc_mass-30', '+10 %', '-10 %', '+0 %', '+10 %'],
                        ['rehab_tuned_mfc_mass+30', '-10 %', '+0 %', '+5 %', '+0 %']]
    assert '![rehab_tuned_fig7](report_rehab_tuned/fig7.png)' in md and '*errors*' in md


def test_render_results_noise_mean_and_std_against_a_hand_calculation():
    doc, runs = _doc()
    md = render_results(doc, runs, META, figures=[])
    head = 'Sensor noise, 3 seed(s): mean ± standard deviation over the seeds of the maximum ' \
           'ankle error (mm), and the change of the mean against the nominal run.'
    noise = _table_after(md, head)
    assert noise[0] == ['law', 'left y (mm)', 'left z (mm)', 'right y (mm)', 'right z (mm)',
                        'left y', 'left z', 'right y', 'right z']
    # left y: mean (10.2 + 11.0 + 9.4)/3 = 10.2 mm; deviations 0, 0.8, -0.8 ->
    # sample std sqrt((0 + 0.64 + 0.64)/2) = 0.8 mm; right z: 210, 220, 230 -> 220 ± 10
    assert noise[1] == ['mfc', '10.2 ± 0.80', '100.0 ± 0.00', '20.0 ± 0.00', '220.0 ± 10.00',
                        '+2 %', '+0 %', '+0 %', '+10 %']
    mean, std = mean_std(NOISY_LY)
    assert math.isclose(mean, 0.0102) and math.isclose(std, 0.0008)
    assert math.isclose(std, statistics.stdev(NOISY_LY))
    assert mean_std([0.5]) == (0.5, None)
    assert ('- mfc: the maximum ankle errors (y, z, both feet) change by -10 % to +10 % with '
            "the wearer's mass -30 %/+30 %; +0 % to +10 % with the sensor noise (mean over the "
            'seeds).') in md
    assert ('sensor noise of std 0.001 rad on q and 0.01 rad/s on qdot (the controllers see '
            'the noisy q), seeds 1..3, reported as mean ± sample standard deviation over the '
            'seeds.') in md


def test_render_results_headline_yes_and_no():
    doc, runs = _doc()
    md = render_results(doc, runs, META, figures=[])
    assert ('**rehab, tuned gains: does MFANFTSMC cut the maximum ankle error by more than 50 % '
            '(left) and 70-80 % (right) against MFC? Yes.** MFANFTSMC against MFC: left foot '
            '-60 % (y, ratio 0.40) and -60 % (z, ratio 0.40); right foot -75 % (y, ratio 0.25) '
            'and -75 % (z, ratio 0.25). Both feet are within the claimed bounds.') in md
    assert '## Figures' not in md
    # the same study without tuned gains: the headline is rehab/table3, and it says no
    runs3 = [r for r in runs if r.gain_set == 'table3']
    md3 = render_results(doc, runs3, META, figures=[])
    assert ('**rehab, table3 gains: does MFANFTSMC cut the maximum ankle error by more than '
            '50 % (left) and 70-80 % (right) against MFC? No.** MFANFTSMC against MFC: left foot '
            '+40 % (y, ratio 1.40) and +6 % (z, ratio 1.06); right foot -2 % (y, ratio 0.98) '
            "and +10 % (z, ratio 1.10). MFANFTSMC's maximum error is larger than MFC's on left "
            'y, left z, right z.') in md3
    # partly: left within the bound, right not
    doc['bags']['rehab_table3_mfanftsmc'] = _bag(0.01, 0.1, 0.04, 0.3)
    md4 = render_results(doc, runs3, META, figures=[])
    assert 'against MFC? Partly: the left foot meets it, the right foot does not.**' in md4
    with pytest.raises(ValueError, match='lacks the run'):
        render_results({'bags': {}}, runs3, META, figures=[])


# ----------------------------------------------------------------------------------------------
# one run in-process: retry on an incomplete bag; resume; old figure copies
# ----------------------------------------------------------------------------------------------

def _write_bag(bag: Path, count: int):
    """A bag folder whose metadata.yaml says ``count`` messages on every needed topic."""
    import yaml
    bag.mkdir(parents=True, exist_ok=True)
    topics = ['/joint_states'] + recorded_topics()
    doc = {'rosbag2_bagfile_information': {'topics_with_message_count': [
        {'topic_metadata': {'name': t}, 'message_count': count} for t in topics]}}
    (bag / 'metadata.yaml').write_text(yaml.safe_dump(doc))


def test_bag_gaps_names_the_short_topics(tmp_path):
    _write_bag(tmp_path / 'b', 600)
    assert bag_gaps(tmp_path / 'b', 600) == []
    gaps = bag_gaps(tmp_path / 'b', 601)
    assert len(gaps) == 21 and gaps[0] == '/joint_states (600)'


def test_run_task_retries_an_incomplete_bag_and_records_its_domain(monkeypatch, tmp_path,
                                                                   ros_domain_block):
    from exo_bringup.main_job import GraphRun
    calls = []

    def fake_graph(cmd, *, duration, intention_at, log_path, observer, collect, recorder, say):
        import rclpy
        calls.append((os.environ['ROS_DOMAIN_ID'], rclpy.get_default_context().get_domain_id()))
        Path(log_path).write_text('switch to fast mode scheduled at t = 0.360 s\n')
        _write_bag(Path(log_path).parent / 'bag', 599 if len(calls) == 1 else 600)
        say('sim 0.60 / 0.60 s')
        return GraphRun(code=0, wall_s=3.0, intention_sent_at=0.3, log_path=Path(log_path))

    monkeypatch.setattr(study_run, 'run_graph', fake_graph)
    domain = ros_domain_block + 1  # the run's own domain, not the test's
    payload = {'label': 'x', 'head': 'run 1/1 x', 'run_dir': str(tmp_path / 'x'),
               'cmd': ['ros2', 'launch'], 'duration': 0.6, 'intention_at': 0.3,
               'domain': domain, 'settings': {'spec': {'label': 'x'}}}
    result = study_run.run_task(payload)
    assert result['status'] == 'ok', result
    assert calls == [(str(domain), domain)] * 2
    record = json.loads((tmp_path / 'x' / 'run.json').read_text())
    assert record == result['record']
    assert record['attempt'] == 2 and record['ros_domain_id'] == domain
    assert record['spec'] == {'label': 'x'} and record['switch_logged_s'] == 0.36
    assert math.isclose(record['rtf'], 0.2)
    assert sorted(p.name for p in (tmp_path / 'x').iterdir()) == ['bag', 'launch.log',
                                                                   'run.json']
    # always short: failed after two attempts, the message names the topic
    calls.clear()
    monkeypatch.setattr(study_run, 'ATTEMPTS', 1)
    result = study_run.run_task(dict(payload, run_dir=str(tmp_path / 'y'), duration=0.7))
    assert result['status'] == 'failed'
    assert 'the bag lacks steps of 21 topic(s), e.g. /joint_states (599) of 700' in \
        result['error'] and result['error'].endswith('after 1 attempts')


def _fake_finished(out: Path, specs, ns_like):
    for spec in specs:
        d = out / spec.label
        _write_bag(d / 'bag', 600)
        (d / 'launch.log').write_text('')
        record = {**study_plan._wanted(spec, ns_like), 'label': spec.label, 'total_wall_s': 12.0,
                  'rtf': 0.25, 'ros_domain_id': 7}
        (d / 'run.json').write_text(json.dumps(record))


def test_resume_over_a_finished_folder_only_re_renders(monkeypatch, tmp_path, capsys):
    from types import SimpleNamespace
    specs = plan_runs(('mfc', 'mfanftsmc'), False, scenarios=('rehab',), gain_sets=('table3',))
    gains = study_plan._check_gains(specs)
    ns_like = SimpleNamespace(duration=0.6, intention_at=0.3, gains=gains,
                              gains_sha={k: study_plan._sha256(p) for k, p in gains.items()})
    out = tmp_path / 'out'
    _fake_finished(out, specs, ns_like)
    doc = {'bags': {'rehab_table3_mfc': _bag(0.01, 0.1, 0.02, 0.2),
                    'rehab_table3_mfanftsmc': _bag(0.02, 0.1, 0.02, 0.2)}}
    reports = []

    def fake_report(where, bags):
        reports.append((where.name, [lb for _, lb in bags]))
        where.mkdir(parents=True, exist_ok=True)
        for f in FIGURES:
            (where / f'{f}.png').write_bytes(b'png ' + f.encode())
        return doc

    def no_ray(*a, **k):
        raise AssertionError('a finished study must not start Ray')

    monkeypatch.setattr(study_cli, '_report', fake_report)
    monkeypatch.setattr(study_cli, '_run_on_ray', no_ray)
    readme = tmp_path / 'README.md'
    readme.write_text(f'# P\n{MARKER_BEGIN}\nold ![f](docs/figures/fig6.png)\n{MARKER_END}\n')
    figs = tmp_path / 'docs' / 'figures'
    figs.mkdir(parents=True)
    for name in ('fig6.png', 'all_runs_fig9.png', 'mine.png'):
        (figs / name).write_bytes(b'old')
    args = ['--scenarios', 'rehab', '--gain-sets', 'table3', '--controllers', 'mfc,mfanftsmc',
            '--duration', '0.6', '--intention-at', '0.3', '--out', str(out), '--resume',
            '--readme', str(readme)]
    assert study.main(args) == 0, capsys.readouterr().err
    err = capsys.readouterr().err
    assert 'study: 2 of 2 run(s) already done' in err
    assert reports == [('report', ['rehab_table3_mfc', 'rehab_table3_mfanftsmc']),
                       ('report_rehab_table3', ['rehab_table3_mfc', 'rehab_table3_mfanftsmc'])]
    text = readme.read_text()
    assert text.startswith(f'# P\n{MARKER_BEGIN}\n') and text.endswith(f'{MARKER_END}\n')
    assert 'old ![f]' not in text and '### Runs' in text
    links = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert links == [f'docs/figures/rehab_table3_fig{k}.png' for k in (6, 7, 8, 9)]
    assert (figs / 'rehab_table3_fig8.png').read_bytes() == b'png fig8'
    # the old copies nothing links any more are gone; other files stay
    assert sorted(p.name for p in figs.iterdir()) == [
        'mine.png'] + [f'rehab_table3_fig{k}.png' for k in (6, 7, 8, 9)]
    rows = _table_after((out / 'results.md').read_text(), 'rehab, table3 gains')
    assert [r[-2:] for r in rows[1:]] == [['12', '0.25'], ['12', '0.25']]
    # other settings (the gains file changed since the runs): refused, one line
    record = json.loads((out / 'rehab_table3_mfc' / 'run.json').read_text())
    record['gains_sha256'] = '0' * 64
    (out / 'rehab_table3_mfc' / 'run.json').write_text(json.dumps(record))
    assert study.main(args) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and 'holds a run with other settings (gains_sha256' in err


def test_sweep_runs_once_renders_and_is_kept_on_resume(monkeypatch, tmp_path, capsys):
    """--sweep --quick over finished graph runs: the sweep's in-process runs, its section and
    figure in results.md and the README, and a --resume that keeps it."""
    from types import SimpleNamespace
    from exo_bringup.study import sweep as disturbance
    specs = plan_runs(('mfc',), False, scenarios=('rehab',), gain_sets=('table3',))
    gains = study_plan._check_gains(specs)
    ns_like = SimpleNamespace(duration=0.6, switch_at=0.3, intention_at=None, gains=gains,
                              gains_sha={k: study_plan._sha256(p) for k, p in gains.items()})
    out = tmp_path / 'out'
    _fake_finished(out, specs, ns_like)
    doc = {'bags': {'rehab_table3_mfc': _bag(0.01, 0.1, 0.02, 0.2)}}

    def fake_report(where, bags):
        where.mkdir(parents=True, exist_ok=True)
        for f in FIGURES:
            (where / f'{f}.png').write_bytes(b'png ' + f.encode())
        return doc

    monkeypatch.setattr(study_cli, '_report', fake_report)
    readme = tmp_path / 'README.md'
    readme.write_text(f'# P\n{MARKER_BEGIN}\nold\n{MARKER_END}\n')
    args = ['--scenarios', 'rehab', '--gain-sets', 'table3', '--controllers', 'mfc',
            '--duration', '0.6', '--switch-at', '0.3', '--out', str(out), '--resume',
            '--quick', '--sweep', '--readme', str(readme)]
    assert study.main(args) == 0
    err = capsys.readouterr().err
    own = disturbance.scenario_values()
    # quick: each sweep's ends and the scenario's own value, three laws
    n = sum(len({s.values[0], s.values[-1], own[k]}) for k, s in disturbance.SWEEPS.items()) * 3
    assert f'study: disturbance sweep: {n} in-process run(s), 2 process(es)' in err
    assert f'study: sweep {n}/{n} ' in err and 'failed' not in err
    result = json.loads((out / 'sweep' / 'sweep.json').read_text())
    assert result['meta']['duration_s'] == 0.6 and result['meta']['switch_at_s'] == 0.3
    assert [p['status'] for p in result['points']] == ['ok'] * n
    # the table's ratios are the points' errors divided by MFC's
    rows = _table_after((out / 'results.md').read_text(), 'Measure-to-actuate delay')
    errors = {(p['value'], p['law']): p['max_ankle_error_m'] for p in result['points']
              if p['sweep'] == 'delay'}
    for row in rows[1:]:
        value = float(row[0].split()[0])
        assert _close(row[1], errors[value, 'mfc'] * 1e3, decimals=1)
        assert _close(row[4], errors[value, 'mfanftsmc'] / errors[value, 'mfc'], decimals=2)
        assert _close(row[5], errors[value, 'tde2'] / errors[value, 'mfc'], decimals=2)
    text = readme.read_text()
    assert '### Disturbance sweep: when does the adaptive sliding term pay off?' in text
    assert '![disturbance sweep](docs/figures/rehab_spastic_sweep.png)' in text
    png = (tmp_path / 'docs' / 'figures' / 'rehab_spastic_sweep.png').read_bytes()
    assert png[:8] == b'\x89PNG\r\n\x1a\n'
    # resumed with the same points and settings: the sweep is not run again
    assert study.main(args) == 0
    err = capsys.readouterr().err
    assert 'study: disturbance sweep already done in' in err and 'sweep 1/' not in err
    # a sweep of other settings in the folder: run again
    result['meta']['duration_s'] = 0.5
    (out / 'sweep' / 'sweep.json').write_text(json.dumps(result))
    assert study.main(args) == 0
    assert 'holds a sweep of other points, settings or gains' in capsys.readouterr().err
    assert json.loads((out / 'sweep' / 'sweep.json').read_text())['meta']['duration_s'] == 0.6


# ----------------------------------------------------------------------------------------------
# a real quick study through Ray (2 runs at once, each on its own ROS domain)
# ----------------------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.integration
def test_quick_study_through_ray_on_distinct_domains(tmp_path, ros_domain_block):
    ros_domain_id = ros_domain_block  # the study's runs go on the next two, claimed too
    out, docs = tmp_path / 'out', tmp_path / 'docs'
    labels = ['rehab_table3_mfc', 'rehab_table3_mfanftsmc']
    code, output = _run_study(['--scenarios', 'rehab', '--gain-sets', 'table3', '--controllers',
                               'mfc,mfanftsmc', '--duration', '0.6', '--intention-at', '0.3',
                               '--workers', '2', '--out', out, '--docs', docs], ros_domain_id)
    assert code == 0, output
    assert 'Traceback' not in output
    assert 'study: 2 run(s) to do on a local Ray instance with 2 worker(s)' in output
    domains = []
    for i, label in enumerate(labels, 1):
        record = json.loads((out / label / 'run.json').read_text())
        assert record['spec']['controller'] == label.split('_')[-1]
        assert record['spec']['scenario'] == 'rehab' and record['duration'] == 0.6
        assert 'scenario:=rehab' in record['command']
        assert f'gains_file:={gains_file("rehab", "table3", "mfc")}' in record['command']
        assert record['intention_sent_at_s'] >= 0.3 and record['switch_logged_s'] > 0.3
        assert record['env_ros_domain_id'] == str(record['ros_domain_id'])
        domains.append(record['ros_domain_id'])
        assert re.search(rf'study: run {i}/2 {label} \(.*; ROS_DOMAIN_ID {domains[-1]}\)',
                         output)
        assert re.search(rf'study: run {i}/2 {label}: published intention "fast" at sim t = ',
                         output)
        assert re.search(rf'study: run {i}/2 {label}: done: .* real-time factor', output)
        assert bag_gaps(out / label / 'bag', 600) == []
        log = (out / label / 'launch.log').read_text()
        # the nodes got the end-of-run SIGINT (not blocked by the Ray worker's signal mask)
        assert 'escalating' not in log, log[-2000:]
    # distinct domains, none the test's own: base = the environment's domain + 1
    assert sorted(domains) == [(ros_domain_id + 1) % 233, (ros_domain_id + 2) % 233]
    metrics = json.loads((out / 'report' / 'metrics.json').read_text())
    assert metrics['order'] == labels
    for label in labels:
        bag = metrics['bags'][label]
        assert bag['samples'] == 600 and bag['scenario'] == 'rehab'
        assert bag['controller'] == label.split('_')[-1]
    md = (out / 'results.md').read_text()
    rows = {r[0]: r for r in _table_after(md, 'rehab, table3 gains')[1:]}
    assert list(rows) == labels
    for label, row in rows.items():
        b = metrics['bags'][label]
        for k, (side, axis) in enumerate([(s, a) for s in ('left', 'right') for a in (0, 1, 2)]):
            assert _close(row[3 + k], _foot(b, side, axis) * 1e3, decimals=1)
        tde = [j['tde_error']['rms_Nm'] for j in b['joints'].values()]
        assert float(row[9]) == pytest.approx(sum(tde) / len(tde), rel=5e-3)
        slow = sum(j['time_at_limit_before_switch_s'] for j in b['joints'].values())
        frac = sum(j['at_limit_fraction'] for j in b['joints'].values()) / len(b['joints'])
        assert _close(row[10], slow, decimals=3) and _close(row[11], frac * 100, decimals=2)
    claim = _table_after(md, "MFANFTSMC against MFC: the paper's claim")[1]
    want = [_foot(metrics['bags'][labels[1]], s, a) / _foot(metrics['bags'][labels[0]], s, a)
            for s in ('left', 'right') for a in (1, 2)]
    assert all(_close(c, v, decimals=2) for c, v in zip(claim[1:5], want))
    assert '**rehab, table3 gains: does MFANFTSMC cut the maximum ankle error' in md
    links = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', (docs / 'results.md').read_text())
    assert links == [f'figures/rehab_table3_fig{k}.png' for k in (6, 7, 8, 9)]
    for k in (6, 7, 8, 9):
        assert (docs / 'figures' / f'rehab_table3_fig{k}.png').read_bytes() == (
            out / 'report_rehab_table3' / f'fig{k}.png').read_bytes()


def test_render_the_payoff_table_from_hand_made_metrics():
    """Every law on rehab and the device scenarios, own and rehab's gains, with the TDE error."""
    bags, runs = {}, []
    values = {('rehab', 'tuned'): (0.010, 0.008, 1.0),
              ('rehab_device', 'tuned'): (0.020, 0.010, 3.0),
              ('rehab_device', 'rehab-tuned'): (0.030, 0.040, 4.0)}
    for (s, g), (mfc, ada, tde) in values.items():
        for law, err in (('mfc', mfc), ('mfanftsmc', ada)):
            label = f'{s}_{g}_{law}'
            bag = _bag(err / 2, err, err / 4, err / 3)
            bag['feet']['right']['max_abs_m'][0] = err / 5   # x counts too: not the max
            for j, joint in enumerate(bag['joints'].values()):
                joint['tde_error'] = {'rms_Nm': tde * (1 + (j % 2)), 'max_Nm': 9.0}
            bags[label] = bag
            runs.append(RunSpec(label, law, s, g))
    md = render_results({'bags': bags}, runs, META, figures=[])
    table = _table_after(md, 'When does the adaptive sliding term pay off?')
    assert table[0] == ['scenario, gains', 'mfc (mm)', 'mfanftsmc (mm)', 'mfc TDE error (N m)',
                        'mfanftsmc TDE error (N m)', 'mfc at limit, slow (s)',
                        'mfanftsmc at limit, slow (s)']
    # 8 / 10 = 0.80; 10 / 20 = 0.50; 40 / 30 = 1.33; TDE error: mean of 1x and 2x = 1.5x
    assert table[1] == ['rehab, tuned gains', '10.0', '8.0 (0.80)', '1.5', '1.5', '0.000',
                        '0.000']
    assert table[2][:5] == ['rehab_device, tuned gains', '20.0', '10.0 (0.50)', '4.5', '4.5']
    assert table[3][:3] == ['rehab_device, rehab-tuned gains', '30.0', '40.0 (1.33)']
