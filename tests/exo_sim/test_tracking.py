"""The simulator's tracking monitor and the gains files' lockstep figure (exo_sim.tracking)."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from exo_description import kinematics
from exo_description.model import ACTUATED_JOINTS, ACTUATED_LEG_JOINTS, ALL_JOINTS, load_dh
from exo_description.scenario import load_scenario
from exo_gait.chunks import Chunk
from exo_sim.tracking import lockstep_figure, TrackingMonitor

STEP = 1_000_000
DH = load_dh()
#: a standing-like reference: every actuated joint at its own small angle
REF = tuple(0.05 * (i + 1) for i in range(len(ACTUATED_JOINTS)))


def chunk(start_step, n, positions=REF):
    rows = tuple(tuple(positions) for _ in range(n))
    zeros = tuple((0.0,) * len(ACTUATED_JOINTS) for _ in range(n))
    return Chunk(start_step * STEP, STEP, ACTUATED_JOINTS, rows, zeros, zeros)


def state(offsets=None):
    """The 12 joints' angles: the reference plus ``offsets`` (joint -> rad); passive at 0."""
    q = dict(zip(ACTUATED_JOINTS, REF))
    for joint, off in (offsets or {}).items():
        q[joint] += off
    return tuple(q.get(j, 0.0) for j in ALL_JOINTS)


def monitor(**kw):
    return TrackingMonitor(dh=DH, divergence_rad=kw.pop('divergence_rad', 0.2), **kw)


def test_a_state_on_its_reference_has_no_error():
    m = monitor()
    m.add_chunk(chunk(0, 20))
    for k in range(5):
        m.record(k * STEP, state())
    assert m.update() == []
    f = m.figures()
    assert f.samples == 5 and f.max_ankle_error_m == 0.0 and f.worst_joint_error_rad == 0.0


def test_joint_and_ankle_errors_are_the_largest_over_the_steps():
    m = monitor()
    m.add_chunk(chunk(0, 20))
    m.record(0, state({'left_knee_fe': 0.01}))
    m.record(STEP, state({'left_knee_fe': -0.03, 'right_hip_fe': 0.02}))
    m.record(2 * STEP, state())
    m.update()
    f = m.figures()
    assert f.samples == 3
    assert f.worst_joint == 'left_knee_fe'
    npt.assert_allclose(f.worst_joint_error_rad, 0.03, rtol=1e-12)
    npt.assert_allclose(f.joint_errors_rad['right_hip_fe'], 0.02, rtol=1e-12)
    assert f.joint_errors_rad['left_hip_aa'] == 0.0
    # the ankle error is FK(q) - FK(q_d) of each leg, the largest |x|, |y| or |z|
    expected = 0.0
    for side, joint, off in (('left', 'left_knee_fe', -0.03), ('right', 'right_hip_fe', 0.02),
                             ('left', 'left_knee_fe', 0.01)):
        names = [f'{side}_{j}' for j in ACTUATED_LEG_JOINTS]
        q_d = np.array([[REF[ACTUATED_JOINTS.index(n)] for n in names]])
        q = q_d.copy()
        q[0, names.index(joint)] += off
        err = kinematics.ankle_positions(DH[side], q) - kinematics.ankle_positions(DH[side], q_d)
        expected = max(expected, float(np.max(np.abs(err))))
    npt.assert_allclose(f.max_ankle_error_m, expected, rtol=1e-12)
    assert f.max_ankle_error_m > 0.005  # 30 mrad at the knee moves the ankle by centimetres


def test_the_figure_is_the_gain_tuners_ankle_error():
    """The same number as exo_control.metrics (the tuner's max_ankle_error_m)."""
    from exo_control.metrics import ankle_errors
    rng = np.random.default_rng(3)
    m = monitor(divergence_rad=math.inf)
    m.add_chunk(chunk(0, 50))
    qs = []
    for k in range(50):
        offsets = dict(zip(ACTUATED_JOINTS, rng.normal(0.0, 0.02, len(ACTUATED_JOINTS))))
        qs.append(state(offsets))
        m.record(k * STEP, qs[-1])
    m.update()
    worst = 0.0
    for side in ('left', 'right'):
        cols = [ALL_JOINTS.index(f'{side}_{j}') for j in ACTUATED_LEG_JOINTS]
        refs = [REF[ACTUATED_JOINTS.index(f'{side}_{j}')] for j in ACTUATED_LEG_JOINTS]
        q = np.array(qs)[:, cols]
        worst = max(worst, float(np.max(np.abs(ankle_errors(q, np.tile(refs, (50, 1)),
                                                            DH[side])))))
    npt.assert_allclose(m.figures().max_ankle_error_m, worst, rtol=1e-12)


def test_a_divergence_is_named_once_per_joint():
    m = monitor(divergence_rad=0.1)
    m.add_chunk(chunk(0, 20))
    m.record(0, state())
    m.record(STEP, state({'right_knee_fe': 0.15}))
    m.record(2 * STEP, state({'right_knee_fe': 0.25}))
    events = m.update()
    assert len(events) == 1
    e = events[0]
    assert e.joint == 'right_knee_fe' and e.time_s == 0.001
    npt.assert_allclose(e.error_rad, 0.15, rtol=1e-9)
    assert e.text().startswith('realtime tracking diverges: right_knee_fe is 0.150 rad off its '
                               'reference at t = 0.001 s (threshold 0.1 rad)')
    m.record(3 * STEP, state({'right_knee_fe': 0.3, 'left_hip_aa': -0.2}))
    assert [ev.joint for ev in m.update()] == ['left_hip_aa']


def test_states_wait_for_their_reference_and_older_ones_are_unmatched():
    m = monitor()
    m.record(0, state())                      # before any chunk: waits
    m.record(STEP, state())
    assert m.update() == [] and m.figures().samples == 0
    m.add_chunk(chunk(0, 2))
    m.update()
    assert m.figures().samples == 2 and m.unmatched == 0
    m.add_chunk(chunk(10, 5))                 # a gap: steps 2..9 have no reference
    m.record(3 * STEP, state())
    m.record(10 * STEP, state())
    m.update()
    assert m.figures().samples == 3 and m.unmatched == 1


def test_a_chunk_without_every_joint_is_ignored_and_bad_arguments_are_refused():
    m = monitor()
    rows = ((0.0,),) * 3
    m.add_chunk(Chunk(0, STEP, ('left_knee_fe',), rows, rows, rows))
    m.record(0, state())
    m.update()
    assert m.figures().samples == 0
    with pytest.raises(ValueError, match='divergence_rad: must be > 0'):
        TrackingMonitor(dh=DH, divergence_rad=0.0)
    with pytest.raises(ValueError, match='joints: not in state_joints'):
        TrackingMonitor(dh=DH, divergence_rad=0.2, state_joints=ACTUATED_JOINTS[:3])


def test_lockstep_figure_of_the_committed_tuned_gains():
    path = load_scenario('rehab').gains_path('mfanftsmc')
    fig = lockstep_figure(path)
    assert fig is not None
    assert fig.max_ankle_error_m == pytest.approx(0.007368, abs=1e-12)
    assert (fig.duration_s, fig.switch_at_s) == (8.0, 4.0)
    assert fig.holds_for(8.0, 4.0)
    assert not fig.holds_for(3.0, 4.0) and not fig.holds_for(8.0, -1.0)
    for scenario in ('rehab', 'rehab_device', 'rehab_spastic'):
        for law in ('mfanftsmc', 'mfc', 'nftsmc', 'tde2'):
            assert lockstep_figure(load_scenario(scenario).gains_path(law)) is not None


def test_lockstep_figure_of_a_delay_robust_header_is_the_nominal_one(tmp_path):
    path = tmp_path / 'g.yaml'
    path.write_text(
        '# Seed 1, 10 trials; best trial 7: objective 30.1 (the worst over the command delays, '
        'at 3 step(s): max ankle error 21.500 mm, 0.100 s at the torque limit).\n'
        '# Objective: ...; 8 s run with the switch at 4 s.\n'
        '# Delay-robust objective: the worst over extra command delays of 0, 3 step(s) (...). '
        'The best trial at each delay:\n'
        '#   0 step(s): objective 12.2 (max ankle error 9.250 mm, 0.000 s at the torque limit).\n'
        '#   3 step(s): objective 30.1 (max ankle error 21.500 mm, 0.100 s at the torque limit).\n'
        'version: 1\n', encoding='utf-8')
    fig = lockstep_figure(path)
    assert fig.max_ankle_error_m == pytest.approx(0.00925, abs=1e-12)
    assert (fig.duration_s, fig.switch_at_s) == (8.0, 4.0)


def test_no_lockstep_figure_without_a_tuners_header(tmp_path):
    assert lockstep_figure(load_scenario('paper').gains_path('mfanftsmc')) is None  # Table 3
    assert lockstep_figure(tmp_path / 'missing.yaml') is None
    other = tmp_path / 'short.yaml'
    other.write_text('# Seed 1, 5 trials; best trial 2: objective 3 (max ankle error 1.000 mm, '
                     '...).\n# Objective as above over a 2 s run.\nversion: 1\n',
                     encoding='utf-8')
    assert lockstep_figure(other) is None
