"""exo_bringup.report: metrics, figures and HTML from synthetic bags written with BagWriter.

The report's numbers are checked against an independent decoding of the same bags with the
``mcap`` + ``mcap-ros2-support`` readers and metrics computed here with plain numpy (ankle FK
through exo_description.kinematics).
"""

import json
import re
import struct
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

pytest.importorskip('rclpy')
pytest.importorskip('matplotlib')

from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String  # noqa: E402

from exo_bringup import report  # noqa: E402
from exo_bringup.figures import Switch  # noqa: E402
from exo_bag import BagWriter  # noqa: E402
from exo_control.gains import load_gains  # noqa: E402
from exo_control.laws import FIELDS  # noqa: E402
from exo_description import kinematics  # noqa: E402
from exo_description.model import (ACTUATED_JOINTS, ACTUATED_LEG_JOINTS, ALL_JOINTS,  # noqa: E402
                                   load_dh)

DT_NS = 1_000_000
STEPS = 300
LABEL = ','.join(FIELDS)
COL = {name: i for i, name in enumerate(FIELDS)}
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'


def _time(ns):
    from builtin_interfaces.msg import Time
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _rows(k, amp, seed_phase):
    """Known step records of all 10 joints at step k (rows in FIELDS order)."""
    t = k * DT_NS / 1e9
    i = np.arange(len(ACTUATED_JOINTS))
    q_d = 0.3 * np.sin(2 * np.pi * 1.5 * t + i) + 0.1
    e = amp * (np.sin(2 * np.pi * 4 * t + 0.7 * i + seed_phase) + 0.3 * np.cos(37 * t * (i + 1)))
    q = q_d - e
    tau_unsat = 150.0 * np.sin(2 * np.pi * 3 * t + i) + 20 * np.sign(np.sin(90 * t + i))
    tau = np.clip(tau_unsat, -120.0, 120.0)
    e_hat = 0.5 * k * DT_NS / 1e9 * (1 + i)
    rows = np.zeros((len(i), len(FIELDS)))
    rows[:, COL['q_d']] = q_d
    rows[:, COL['qdot_d']] = np.cos(t + i)
    rows[:, COL['q']] = q
    rows[:, COL['qdot']] = np.sin(t - i)
    rows[:, COL['e']] = e
    rows[:, COL['x1']] = e * t
    rows[:, COL['s']] = 2 * e
    rows[:, COL['E_hat']] = e_hat
    rows[:, COL['F_hat']] = 0.1 * i
    rows[:, COL['tau_unsat']] = tau_unsat
    rows[:, COL['tau']] = tau
    return rows


def write_bag(path, *, steps=STEPS, amp=0.02, phase=0.0, names=ALL_JOINTS, modes=True,
              joints=ACTUATED_JOINTS, label=LABEL, width=len(FIELDS), switch_steps=(100, 200),
              jitter=False, custom_data=None):
    """A graph-like bag: /clock, /joint_states, effort_command and controller_state of
    ``joints``, and (``modes``) /gait/mode slow -> transition -> fast at ``switch_steps``.

    With ``jitter`` the log (receive) times of the controller topics are shuffled within a
    step while their publish times keep the publication order.
    """
    rng = np.random.default_rng(7)
    with BagWriter(str(path), compression='zstd') as w:
        for key, value in (custom_data or {}).items():
            w.set_custom_data(key, value)
        w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        w.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        if modes:
            w.add_topic('/gait/mode', 'std_msgs/msg/String')
        for j in joints:
            w.add_topic(f'/{j}/effort_command', 'sensor_msgs/msg/JointState')
            w.add_topic(f'/{j}/controller_state', 'std_msgs/msg/Float64MultiArray')
        mode = None
        for k in range(steps):
            s = k * DT_NS
            w.write_message('/clock', Clock(clock=_time(s)), s, s)
            if modes:
                m = 'slow' if k < switch_steps[0] else (
                    'transition' if k < switch_steps[1] else 'fast')
                if m != mode:
                    w.write_message('/gait/mode', String(data=m), s + 5_000, s + 5_000)
                    mode = m
            js = JointState()
            js.header.stamp = _time(s)
            js.header.frame_id = 'pelvis'
            js.name = list(names)
            js.position = [0.01 * k] * len(names)
            js.velocity = [0.0] * len(names)
            js.effort = [1.0] * len(names)
            w.write_message('/joint_states', js, s + 10_000, s + 10_000)
            rows = _rows(k, amp, phase)
            for i, j in enumerate(ACTUATED_JOINTS):
                if j not in joints:
                    continue
                cmd = JointState()
                cmd.header.stamp = _time(s)
                cmd.name = [j]
                cmd.effort = [float(rows[i, COL['tau']])]
                pub = s + 100_000 + 2_000 * i
                log = pub + 500 + (int(rng.integers(0, 30_000)) if jitter else 0)
                w.write_message(f'/{j}/effort_command', cmd, log, pub)
                cs = Float64MultiArray()
                cs.layout.dim = [MultiArrayDimension(label=label, size=width, stride=width)]
                cs.data = [float(v) for v in rows[i, :width]] + [0.0] * max(0, width - 11)
                log = pub + 1_000 + (int(rng.integers(0, 30_000)) if jitter else 0)
                w.write_message(f'/{j}/controller_state', cs, log, pub + 700)
    return path


def mcap_files(path):
    path = Path(path)
    return sorted(path.glob('*.mcap')) if path.is_dir() else [path]


def independent_read(path):
    """Controller rows per joint (in message order) and /gait/mode, via mcap-ros2-support."""
    rows, modes = {}, []
    for file in mcap_files(path):
        with open(file, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _, channel, message, msg in reader.iter_decoded_messages():
                topic = channel.topic
                if topic.endswith('/controller_state'):
                    assert msg.layout.dim[0].label == LABEL
                    rows.setdefault(topic.split('/')[1], []).append(list(msg.data))
                elif topic == '/gait/mode':
                    modes.append((message.log_time, msg.data))
    return {j: np.array(r) for j, r in rows.items()}, modes


def independent_metrics(rows, dt):
    tau_max = {j: load_gains()[j]['tau_max'] for j in ACTUATED_JOINTS}
    joints = {}
    for j, r in rows.items():
        e, tau = r[:, COL['e']], r[:, COL['tau']]
        duration = len(e) * dt
        joints[j] = {
            'max_abs_e': np.abs(e).max(),
            'rms_e': np.sqrt(np.mean(e ** 2)),
            'max_abs_tau': np.abs(tau).max(),
            'tau_tv_per_s': np.abs(np.diff(tau)).sum() / duration,
            'time_at_limit_s': np.count_nonzero(np.abs(tau) >= 0.999 * tau_max[j]) * dt,
        }
    dh = load_dh()
    feet = {}
    for side in ('left', 'right'):
        names = [f'{side}_{j}' for j in ACTUATED_LEG_JOINTS]
        if not all(n in rows for n in names):
            continue
        q = np.column_stack([rows[n][:, COL['q']] for n in names])
        q_d = np.column_stack([rows[n][:, COL['q_d']] for n in names])
        # per-sample FK (not the vectorised closed form the report uses)
        err = np.array([kinematics.forward_kinematics(dh[side], a)[-1][:3, 3]
                        - kinematics.forward_kinematics(dh[side], b)[-1][:3, 3]
                        for a, b in zip(q, q_d)])
        feet[side] = {'max_abs_m': np.abs(err).max(axis=0),
                      'rms_m': np.sqrt(np.mean(err ** 2, axis=0))}
    return joints, feet


def run_report(args, capsys):
    code = report.main([str(a) for a in args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(code, err, *words):
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith('report: error: ')
    assert 'Traceback' not in err
    for word in words:
        assert word in lines[0], lines[0]


def png_size(path):
    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIGNATURE
    length, kind = struct.unpack('>I4s', data[8:16])
    assert kind == b'IHDR' and length == 13
    return struct.unpack('>II', data[16:24])


def check_figure(path):
    import matplotlib.image
    width, height = png_size(path)
    assert width >= 300 and height >= 300
    pixels = matplotlib.image.imread(str(path))
    assert pixels.shape[:2] == (height, width)
    assert float(np.std(pixels)) > 0


def html_links(path):
    text = Path(path).read_text(encoding='utf-8')
    return text, re.findall(r'(?:src|href)="([^"]+)"', text)


@pytest.fixture(scope='module')
def two_bags(tmp_path_factory):
    root = tmp_path_factory.mktemp('bags')
    a = write_bag(root / 'mfc', amp=0.02)
    b = write_bag(root / 'mfanftsmc', amp=0.008, phase=0.4, jitter=True)
    return a, b


@pytest.fixture(scope='module')
def two_bag_report(two_bags, tmp_path_factory):
    out = tmp_path_factory.mktemp('report') / 'out'
    code = report.main([str(two_bags[0]), str(two_bags[1]), '--out', str(out)])
    assert code == 0
    return out, json.loads((out / 'metrics.json').read_text())


# ---------------------------------------------------------------------------------- end to end

def test_metrics_equal_independent_recomputation(two_bags, two_bag_report):
    out, doc = two_bag_report
    assert doc['order'] == ['mfc', 'mfanftsmc']
    for path, label in zip(two_bags, doc['order']):
        rows, _ = independent_read(path)
        assert sorted(rows) == sorted(ACTUATED_JOINTS)
        joints, feet = independent_metrics(rows, DT_NS / 1e9)
        m = doc['bags'][label]
        assert m['samples'] == STEPS
        assert_allclose(m['dt_s'], 1e-3, rtol=1e-12)
        assert_allclose(m['duration_s'], STEPS * 1e-3, rtol=1e-12)
        assert_allclose([m['t_start_s'], m['t_end_s']], [0.0, (STEPS - 1) * 1e-3], atol=1e-12)
        assert m['missing_topics'] == [] and m['dropped_samples'] == {}
        for j in ACTUATED_JOINTS:
            for key, value in joints[j].items():
                assert_allclose(m['joints'][j][key], value, rtol=1e-12, atol=1e-15,
                                err_msg=f'{label} {j} {key}')
        assert sorted(m['feet']) == ['left', 'right']
        for side in feet:
            for key in ('max_abs_m', 'rms_m'):
                assert_allclose(m['feet'][side][key], feet[side][key], rtol=1e-9, atol=1e-15)
        # some samples are at the torque limit, and the ankle moves on y and z
        assert m['joints']['left_hip_aa']['time_at_limit_s'] > 0
        assert min(m['feet']['left']['max_abs_m'][1:]) > 1e-4


def test_switch_from_gait_mode(two_bag_report):
    _, doc = two_bag_report
    for label in doc['order']:
        sw = doc['bags'][label]['switch']
        assert sw['source'] == '/gait/mode'
        assert_allclose([sw['time_s'], sw['transient_s']], [0.1, 0.1], atol=1e-12)


def test_jittered_receive_times_use_the_effort_command_stamps(two_bag_report):
    _, doc = two_bag_report
    assert 'effort_command' in doc['bags']['mfanftsmc']['timing']
    assert doc['bags']['mfanftsmc']['samples'] == STEPS


def test_ratios_to_the_first_bag(two_bag_report):
    _, doc = two_bag_report
    first, second = (doc['bags'][k] for k in doc['order'])
    r = doc['ratios']['mfanftsmc']
    assert r['reference'] == 'mfc'
    for j in ACTUATED_JOINTS:
        assert_allclose(r['joints'][j]['max_abs_e'],
                        second['joints'][j]['max_abs_e'] / first['joints'][j]['max_abs_e'],
                        rtol=1e-12)
        assert r['joints'][j]['max_abs_e'] < 0.6  # amplitude 0.008 against 0.02
    for side in ('left', 'right'):
        expected = (np.array(second['feet'][side]['max_abs_m'])
                    / np.array(first['feet'][side]['max_abs_m']))
        assert_allclose(r['feet'][side]['max_abs_m'], expected, rtol=1e-12)


def test_figures_are_valid_pngs_and_html_links_exist(two_bag_report):
    out, doc = two_bag_report
    for name in ('fig6', 'fig7', 'fig8', 'fig9'):
        assert doc['figures'][name] == f'{name}.png'
        check_figure(out / f'{name}.png')
    assert doc['skipped_figures'] == {}
    lo, hi = doc['fig9_zoom_s']
    assert lo < 0.1 and hi > 0.2  # default zoom around Ts .. Ts + T0
    text, links = html_links(out / 'report.html')
    assert {f'fig{i}.png' for i in (6, 7, 8, 9)} <= set(links)
    for link in links:
        assert '://' not in link and not link.startswith('/')
        assert (out / link).is_file(), link
    assert '<link' not in text and '<script' not in text
    assert 'Ratios to the first bag' in text and 'mfanftsmc' in text


def test_missing_gait_mode_and_a_missing_joint(tmp_path, capsys):
    joints = tuple(j for j in ACTUATED_JOINTS if j != 'right_knee_fe')
    bag = write_bag(tmp_path / 'run_a', modes=False, joints=joints, steps=80)
    code, _, err = run_report([bag, '--out', tmp_path / 'o', '--quiet'], capsys)
    assert code == 0
    assert 'no /gait/mode' in err
    assert 'fig9 skipped' in err and '/right_knee_fe/controller_state' in err
    doc = json.loads((tmp_path / 'o' / 'metrics.json').read_text())
    m = doc['bags']['run_a']
    assert m['switch']['time_s'] is None and 'not inferred' in m['switch']['note']
    assert m['missing_topics'] == ['/right_knee_fe/controller_state']
    assert 'right' not in m['feet'] and 'left' in m['feet']
    assert 'right_knee_fe' not in m['joints'] and len(m['joints']) == 9
    for name in ('fig6', 'fig7', 'fig8'):
        check_figure(tmp_path / 'o' / f'{name}.png')
    assert not (tmp_path / 'o' / 'fig9.png').exists()
    assert doc['figures']['fig9'] is None
    text, links = html_links(tmp_path / 'o' / 'report.html')
    assert 'fig9.png' not in links and 'right_knee_fe/controller_state' in text
    for link in links:
        assert (tmp_path / 'o' / link).is_file()


def test_switch_at_for_a_bag_without_gait_mode_and_progress(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', modes=False, steps=60)
    code, out, err = run_report([bag, '--out', tmp_path / 'o', '--switch-at', '0.02',
                                 '--transient', '0.01', '--zoom', '0.01:0.04'], capsys)
    assert code == 0
    assert re.search(r'report: reading .*b \(\d+/\d+ messages\)', err)
    assert 'metrics.json' in out and 'report.html' in out
    doc = json.loads((tmp_path / 'o' / 'metrics.json').read_text())
    sw = doc['bags']['b']['switch']
    assert (sw['time_s'], sw['transient_s'], sw['source']) == (0.02, 0.01, 'command line')
    assert doc['fig9_zoom_s'] == [0.01, 0.04]


def test_labels_and_bare_mcap(tmp_path, capsys):
    (tmp_path / 'exp_mfc').mkdir()
    bare = write_bag(tmp_path / 'exp_mfc' / 'run.mcap', steps=40)
    other = write_bag(tmp_path / 'second', steps=40)
    assert report.default_label(str(bare)) == 'exp_mfc'
    code, _, _ = run_report([bare, f'{other}=tde2', '--out', tmp_path / 'o', '--quiet'], capsys)
    assert code == 0
    doc = json.loads((tmp_path / 'o' / 'metrics.json').read_text())
    assert doc['order'] == ['exp_mfc', 'tde2']
    assert 'ratios' in doc and doc['ratios']['tde2']['reference'] == 'exp_mfc'
    assert report._labelled_bags(['x', 'y'], ['A', 'B']) == [('x', 'A'), ('y', 'B')]
    assert report._labelled_bags(['x', 'y=Q'], ['A']) == [('x', 'A'), ('y', 'Q')]
    with pytest.raises(report.ReportError, match='labelled twice'):
        report._labelled_bags(['x=P'], ['A'])
    code, _, err = run_report([bare, bare, '--out', tmp_path / 'o3'], capsys)
    assert_one_line_error(code, err, 'same label')


def test_scenario_from_the_bags_metadata(tmp_path, capsys):
    rehab = write_bag(tmp_path / 'r', steps=40,
                      custom_data={'scenario': 'rehab', 'controller': 'mfc'})
    paper = write_bag(tmp_path / 'p', steps=40, custom_data={'scenario': 'paper'})
    plain = write_bag(tmp_path / 'n', steps=40)
    code, _, _ = run_report([rehab, '--out', tmp_path / 'o1', '--quiet'], capsys)
    assert code == 0
    doc = json.loads((tmp_path / 'o1' / 'metrics.json').read_text())
    assert doc['scenario'] == 'rehab'
    assert doc['bags']['r']['scenario'] == 'rehab' and doc['bags']['r']['controller'] == 'mfc'
    page = (tmp_path / 'o1' / 'report.html').read_text()
    assert 'Scenario: <b>rehab</b>' in page
    code, _, _ = run_report([rehab, paper, plain, '--out', tmp_path / 'o2', '--quiet'], capsys)
    assert code == 0
    doc = json.loads((tmp_path / 'o2' / 'metrics.json').read_text())
    assert doc['scenario'] == ['paper', 'rehab']
    assert doc['bags']['n']['scenario'] is None and doc['bags']['p']['controller'] is None
    assert 'Scenario: <b>mixed: paper, rehab</b>' in \
        (tmp_path / 'o2' / 'report.html').read_text()


def test_existing_output_needs_overwrite(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', steps=40)
    assert run_report([bag, '--out', tmp_path / 'o', '--quiet'], capsys)[0] == 0
    before = (tmp_path / 'o' / 'metrics.json').read_text()
    assert (tmp_path / 'o' / 'fig9.png').exists()
    code, _, err = run_report([bag, '--out', tmp_path / 'o', '--quiet'], capsys)
    assert_one_line_error(code, err, 'overwrite')
    assert (tmp_path / 'o' / 'metrics.json').read_text() == before
    # the replacement lacks a right-leg joint: the old fig9 must not survive
    joints = tuple(j for j in ACTUATED_JOINTS if j != 'right_hip_fe')
    partial = write_bag(tmp_path / 'b2', steps=40, joints=joints)
    code, _, _ = run_report([partial, '--out', tmp_path / 'o', '--quiet', '--overwrite'], capsys)
    assert code == 0
    assert not (tmp_path / 'o' / 'fig9.png').exists()
    assert json.loads((tmp_path / 'o' / 'metrics.json').read_text())['order'] == ['b2']


# ---------------------------------------------------------------------------------- bad input

def test_bad_path(tmp_path, capsys):
    code, _, err = run_report([tmp_path / 'nope', '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'nope')
    assert not (tmp_path / 'o').exists()


def test_non_mcap_file(tmp_path, capsys):
    junk = tmp_path / 'junk.mcap'
    junk.write_bytes(b'this is not an mcap file at all' * 10)
    code, _, err = run_report([junk, '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'junk.mcap')


def test_truncated_bag(tmp_path, capsys):
    bag = write_bag(tmp_path / 'full.mcap', steps=100)
    data = bag.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:len(data) // 2])
    code, _, err = run_report([cut, '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'cut.mcap')


def test_bag_of_another_robot(tmp_path, capsys):
    names = tuple(n.replace('knee', 'elbow') for n in ALL_JOINTS)
    bag = write_bag(tmp_path / 'arm', names=names, steps=30)
    code, _, err = run_report([bag, '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'arm', 'another robot')
    assert not (tmp_path / 'o').exists()


def test_foreign_controller_layout(tmp_path, capsys):
    bag = write_bag(tmp_path / 'other', label='a,b,c,d,e,f,g,h,i,j,k', steps=30)
    code, _, err = run_report([bag, '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'other', 'controller layout')
    bag = write_bag(tmp_path / 'wide', label=LABEL, width=12, steps=30)
    code, _, err = run_report([bag, '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'wide', 'controller layout')


def test_no_controller_state_at_all(tmp_path, capsys):
    bag = write_bag(tmp_path / 'states_only', joints=(), steps=30)
    code, _, err = run_report([bag, '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'states_only', 'controller_state')


def test_no_joint_states(tmp_path, capsys):
    with BagWriter(str(tmp_path / 'clock_only')) as w:
        w.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        w.write_message('/clock', Clock(clock=_time(0)), 0, 0)
    code, _, err = run_report([tmp_path / 'clock_only', '--out', tmp_path / 'o'], capsys)
    assert_one_line_error(code, err, 'clock_only', '/joint_states')


@pytest.mark.parametrize('args,word', [
    (['--zoom', '5'], '--zoom'),
    (['--zoom', '3:2'], '--zoom'),
    (['--zoom', '10:12'], 'outside'),
    (['--label', 'a', '--label', 'b'], '--label'),
    (['--switch-at', '-1'], '--switch-at'),
])
def test_usage_errors(tmp_path, capsys, args, word):
    bag = write_bag(tmp_path / 'b', steps=30)
    code, _, err = run_report([bag, '--out', tmp_path / 'o', '--quiet', *args], capsys)
    assert_one_line_error(code, err, word)


def test_out_is_a_file(tmp_path, capsys):
    bag = write_bag(tmp_path / 'b', steps=30)
    (tmp_path / 'f').write_text('x')
    code, _, err = run_report([bag, '--out', tmp_path / 'f'], capsys)
    assert_one_line_error(code, err, 'not a directory')


def test_missing_out_argument(capsys):
    code, _, err = run_report(['somebag'], capsys)
    assert_one_line_error(code, err, '--out')


# ---------------------------------------------------------------------------------- analysis core

def test_pair_stamps_by_publish_time():
    cmd_pub = np.array([30, 10, 20])           # received out of order
    cmd_stamp = np.array([3000, 1000, 2000])
    cs_pub = np.array([21, 11, 31])
    np.testing.assert_array_equal(report.pair_stamps(cs_pub, cmd_pub, cmd_stamp),
                                  [2000, 1000, 3000])
    # equal publish times (in-process experiment: publish = stamp) pair with the same step
    np.testing.assert_array_equal(report.pair_stamps([10, 20], [10, 20], [1, 2]), [1, 2])
    assert report.pair_stamps([5], [10], [1]) is None           # no command before
    assert report.pair_stamps([0, 0], [0, 0], [1, 2]) is None   # no publish times
    assert report.pair_stamps([], [1], [1]) is None


def test_stamps_from_log():
    out = report.stamps_from_log([5, 10, 15, 100], [10, 0, 20], [1000, 0, 2000])
    np.testing.assert_array_equal(out, [0, 1000, 1000, 2000])
    np.testing.assert_array_equal(report.stamps_from_log([5], [10], [1]), [-1])


def test_align_keeps_common_stamps_and_last_duplicate():
    stamps = {'a': np.array([0, 1, 2, 3]), 'b': np.array([1, 2, 2, 3, 4, -1])}
    rows = {'a': np.arange(4.0)[:, None], 'b': np.arange(6.0)[:, None]}
    common, aligned, dropped = report.align(stamps, rows)
    np.testing.assert_array_equal(common, [1, 2, 3])
    np.testing.assert_array_equal(aligned['a'][:, 0], [1, 2, 3])
    np.testing.assert_array_equal(aligned['b'][:, 0], [0, 2, 3])
    assert dropped == {'a': 1, 'b': 3}


def test_switch_from_modes():
    sw, note = report.switch_from_modes([0.0, 4.001, 5.001], ['slow', 'transition', 'fast'])
    assert sw == Switch(4.001, pytest.approx(1.0), '/gait/mode')
    sw, note = report.switch_from_modes([0.0, 4.0], ['slow', 'transition'])
    assert sw.time_s == 4.0 and sw.transient_s is None and 'T0 unknown' in note
    sw, note = report.switch_from_modes([0.0, 3.0], ['slow', 'fast'])
    assert (sw.time_s, sw.transient_s) == (3.0, 0.0)
    assert report.switch_from_modes([0.0], ['slow'])[0] is None
    sw, note = report.switch_from_modes([4.5], ['transition'])
    assert sw is None and 'before the bag' in note
    assert report.switch_from_modes([1.0], ['walking'])[0] is None


def test_ratio_and_ratios():
    assert report.ratio(1.0, 4.0) == 0.25
    assert report.ratio(1.0, 0.0) is None and report.ratio(None, 1.0) is None
    first = {'joints': {'j': {'max_abs_e': 2.0, 'time_at_limit_s': 0.0}},
             'feet': {'left': {'max_abs_m': [1.0, 2.0, 4.0], 'rms_m': [1.0, 1.0, 1.0]}}}
    other = {'joints': {'j': {'max_abs_e': 1.0, 'time_at_limit_s': 0.5}},
             'feet': {'left': {'max_abs_m': [0.5, 0.5, 1.0], 'rms_m': [2.0, 2.0, 2.0]}}}
    r = report.ratios(first, other)
    assert r['joints']['j'] == {'max_abs_e': 0.5, 'time_at_limit_s': None}
    assert r['feet']['left'] == {'max_abs_m': [0.5, 0.25, 0.25], 'rms_m': [2.0, 2.0, 2.0]}
    # groups of metrics (the TDE error) get their members' ratios; text is no ratio
    first['joints']['j'].update(tde_error={'rms_Nm': 2.0, 'max_Nm': 8.0}, law='mfc')
    other['joints']['j'].update(tde_error={'rms_Nm': 1.0, 'max_Nm': 2.0}, law='tde2')
    r = report.ratios(first, other)['joints']['j']
    assert r['tde_error'] == {'rms_Nm': 0.5, 'max_Nm': 0.25} and 'law' not in r
    other['joints']['j']['tde_error'] = None  # a law without an estimate
    assert report.ratios(first, other)['joints']['j']['tde_error'] == {'rms_Nm': None,
                                                                       'max_Nm': None}
    assert report.ratio('1', 2.0) is None and report.ratio(True, 2.0) is None


def test_parse_bag_arg_and_zoom(tmp_path):
    assert report.parse_bag_arg('x/bag=MFC') == ('x/bag', 'MFC')
    assert report.parse_bag_arg('x/bag') == ('x/bag', None)
    odd = tmp_path / 'a=b'
    odd.mkdir()
    assert report.parse_bag_arg(str(odd)) == (str(odd), None)
    assert report.parse_zoom('3.5:5') == (3.5, 5.0)
    with pytest.raises(report.ReportError):
        report.parse_zoom('a:b')
    assert report.default_label(str(tmp_path / 'runs' / 'bag_1')) == 'bag_1'
    assert report.default_label(str(tmp_path / 'mfc.mcap')) == 'mfc'
