"""Numerical tests of the gait core: ranges, continuity, the eqs. (25)-(26) mode switch."""

import math

import numpy as np
import numpy.testing as npt
import pytest

from exo_description import kinematics
from exo_description.model import ACTUATED_JOINTS, load_dh, load_joint_limits
from exo_gait.gait import (BaseGait, GaitParameters, GaitReference, ModeSwitch,
                           load_gait_config, stamp_to_time, transient)

DT = 1e-3


@pytest.fixture(scope='module', params=['paper', 'rehab'])
def config(request):
    """Each scenario's gait (the paper's ~1 m/s gait and the rehabilitation-speed one)."""
    from exo_description.scenario import load_scenario
    return load_gait_config(load_scenario(request.param).gait_path)


@pytest.fixture(scope='module')
def base(config):
    return BaseGait(config[0])


def positions(ref, times):
    return np.array([ref.evaluate(t).position for t in times])


def test_transient_function_values():
    assert transient(1.0, 0.0) == (0.0, 0.0, 0.0)
    value, rate, _ = transient(1.0, 0.5)
    assert value == pytest.approx(0.5)
    assert rate == pytest.approx(math.pi / 2)  # (1/2) * pi/T0 * cos(0)
    assert transient(1.0, 1.0)[0] == 1.0
    assert transient(1.0, 3.0) == (1.0, 0.0, 0.0)
    value, _, _ = transient(2.0, 0.5)  # (1/2)(1 + sin(pi (0.25 - 0.5)))
    assert value == pytest.approx(0.5 * (1 + math.sin(-math.pi / 4)))


def test_slow_mode_inside_table1_walking_range(base):
    limits = load_joint_limits()
    lower, upper = limits.bounds(ACTUATED_JOINTS, walking=True)
    q = positions(base, np.arange(0.0, 2 * base.period, DT))
    tol = 1e-12
    for j, name in enumerate(ACTUATED_JOINTS):
        assert q[:, j].min() >= lower[j] - tol, name
        assert q[:, j].max() <= upper[j] + tol, name


def test_fast_mode_inside_joint_limits(base, config):
    limits = load_joint_limits()
    lower, upper = limits.bounds(ACTUATED_JOINTS)
    ref = GaitReference(base, ModeSwitch(switch_time=1.0, **config[1]))
    q = positions(ref, np.arange(0.0, 4.0, DT))
    assert np.all(q >= np.array(lower)) and np.all(q <= np.array(upper))


def test_hip_setpoints_held_and_legs_half_cycle_apart(base):
    times = np.arange(0.0, base.period, 5 * DT)
    q = positions(base, times)
    for name in ('left_hip_aa', 'left_hip_ei', 'right_hip_aa', 'right_hip_ei'):
        npt.assert_allclose(q[:, ACTUATED_JOINTS.index(name)], 0.0, atol=1e-12)
    shifted = positions(base, times + base.period / 2)
    npt.assert_allclose(shifted[:, 5:], q[:, :5], atol=1e-12)


def test_base_gait_is_periodic_and_velocity_is_derivative(base):
    times = np.arange(0.0, base.period, 7 * DT)
    npt.assert_allclose(positions(base, times + base.period), positions(base, times), atol=1e-10)
    h = 1e-6
    for t in (0.0123, 0.2, 0.34, 0.5):  # not at a phase boundary (jerk jumps there)
        ref = base.evaluate(t)
        num = (np.array(base.position(t + h)) - np.array(base.position(t - h))) / (2 * h)
        npt.assert_allclose(ref.velocity, num, atol=1e-5)
        hv = 1e-4
        acc = (np.array(base.evaluate(t + hv).velocity)
               - np.array(base.evaluate(t - hv).velocity)) / (2 * hv)
        npt.assert_allclose(ref.acceleration, acc, atol=5e-3)


def test_ankle_follows_the_planned_path(base):
    dh = load_dh()
    for t in (0.0, 0.1, 0.25, 0.42, 0.55):
        q = np.array(base.position(t))
        for index, side in enumerate(('left', 'right')):
            leg = dh[side]
            hip = kinematics.forward_kinematics(leg, np.zeros(5))[2][:3, 3]
            ankle = kinematics.ankle_position(leg, q[5 * index:5 * index + 5])
            phase = t / base.period + base.params.phase_offset[index]
            forward, up = base.ankle_offset(phase)
            npt.assert_allclose(ankle - hip, [0.0, up, forward], atol=1e-9)


def test_stance_moves_back_at_walking_speed(base):
    p = base.params
    f0, _ = base.ankle_offset(0.1)
    f1, _ = base.ankle_offset(0.1 + 0.01 / p.period)  # 10 ms later, still in stance
    assert (f0 - f1) / 0.01 == pytest.approx(p.speed)
    # swing comes forward with clearance above the stance arc
    _, up_stance_end = base.ankle_offset(p.duty - 1e-9)
    peak_phase = p.duty + p.clearance_peak * (1 - p.duty)
    _, up_peak = base.ankle_offset(peak_phase)
    assert up_peak > up_stance_end


@pytest.mark.parametrize('blend', ['printed', 'smooth'])
def test_position_continuous_everywhere(base, config, blend):
    switch = ModeSwitch(switch_time=1.0, **{**config[1], 'blend': blend})
    ref = GaitReference(base, switch)
    times = np.arange(0.0, 4.0, DT)
    q = positions(ref, times)
    # largest step of a 1 ms sample: bounded by max speed * dt (a jump would be >> this)
    steps = np.abs(np.diff(q, axis=0))
    vmax = np.max(np.abs([ref.evaluate(t).velocity for t in times]))
    assert steps.max() <= vmax * DT * 1.01
    # and right at the switch instants
    for t in (switch.switch_time, switch.end_time):
        a = np.array(ref.evaluate(t - 1e-9).position)
        b = np.array(ref.evaluate(t + 1e-9).position)
        npt.assert_allclose(a, b, atol=1e-6)


def test_printed_blend_freezes_and_smooth_blend_keeps_velocity(base, config):
    ts = 1.0
    printed = GaitReference(base, ModeSwitch(switch_time=ts, **config[1]))
    smooth = GaitReference(base, ModeSwitch(switch_time=ts, **{**config[1], 'blend': 'smooth'}))
    before = np.array(printed.evaluate(ts).velocity)
    assert np.abs(before).max() > 0.5
    # as printed: the velocity drops to trns'(0) * (...) = 0 just after Ts
    npt.assert_allclose(printed.evaluate(ts + 1e-9).velocity, 0.0, atol=1e-6)
    npt.assert_allclose(smooth.evaluate(ts + 1e-9).velocity, before, atol=1e-4)
    te = ts + config[1]['transient']
    npt.assert_allclose(smooth.evaluate(te - 1e-9).velocity, smooth.evaluate(te + 1e-9).velocity,
                        atol=1e-4)


def test_fast_mode_period_and_excursion(base, config):
    sw = ModeSwitch(switch_time=2.0, **config[1])
    ref = GaitReference(base, sw)
    period_fast = base.period / sw.time_scale
    t_fast = np.arange(sw.end_time + 0.01, sw.end_time + 0.01 + period_fast, DT)
    q_fast = positions(ref, t_fast)
    # period is 1/S of the slow one's
    npt.assert_allclose(positions(ref, t_fast + period_fast), q_fast, atol=1e-10)
    # excursion (max - min over a cycle) is A times the slow one's
    t_slow = np.arange(0.0, base.period, DT / sw.time_scale)
    q_slow = positions(base, t_slow)
    exc_slow = q_slow.max(axis=0) - q_slow.min(axis=0)
    exc_fast = q_fast.max(axis=0) - q_fast.min(axis=0)
    moving = exc_slow > 1e-6
    assert moving.sum() == 6  # hip, knee, ankle flexion of both legs
    npt.assert_allclose(exc_fast[moving] / exc_slow[moving], sw.amplitude, rtol=2e-3)
    npt.assert_allclose(exc_fast[~moving], 0.0, atol=1e-12)  # set-points stay constant
    # eq. (25) third line literally: q_d = A * q_r(Ts + T0 + S (t - Ts - T0)) (neutral = 0)
    t = sw.end_time + 0.123
    expected = sw.amplitude * np.array(base.position(sw.end_time + sw.time_scale * 0.123))
    npt.assert_allclose(ref.evaluate(t).position, expected, atol=1e-12)
    npt.assert_allclose(ref.evaluate(t).velocity,
                        sw.amplitude * sw.time_scale
                        * np.array(base.evaluate(sw.end_time + sw.time_scale * 0.123).velocity),
                        atol=1e-9)


def test_transition_matches_eq25(base, config):
    sw = ModeSwitch(switch_time=4.0, **config[1])
    ref = GaitReference(base, sw)
    qs = np.array(base.position(4.0))
    qe = 1.2 * np.array(base.position(5.0))
    for dt in (0.1, 0.5, 0.9):
        w = 0.5 * (1 + math.sin(math.pi * (dt / 1.0 - 0.5)))
        npt.assert_allclose(ref.evaluate(4.0 + dt).position, qs + w * (qe - qs), atol=1e-12)
    assert [ref.mode(t) for t in (3.9, 4.0, 4.5, 5.0, 5.01)] == \
        ['slow', 'slow', 'transition', 'transition', 'fast']
    assert GaitReference(base).mode(100.0) == 'slow'


def test_stamps_give_identical_instants():
    assert stamp_to_time(4_000_000_000) == 4.0
    assert stamp_to_time(1_000_000) == 0.001


@pytest.mark.parametrize('kwargs, word', [
    ({'speed': -1.0}, 'speed'), ({'duty': 1.0}, 'duty'), ({'period': 0.0}, 'period'),
    ({'clearance_peak': 1.5}, 'clearance_peak'), ({'phase_offset': (0.0,)}, 'phase_offset'),
])
def test_bad_gait_parameters(kwargs, word):
    with pytest.raises(ValueError, match=word):
        GaitParameters(**kwargs)


def test_bad_switch_and_config(tmp_path):
    with pytest.raises(ValueError, match='blend'):
        ModeSwitch(switch_time=1.0, blend='linear')
    with pytest.raises(ValueError, match='switch_time'):
        ModeSwitch(switch_time=-1.0)
    bad = tmp_path / 'gait.yaml'
    bad.write_text('gait: {sped: 1.0}\n')
    with pytest.raises(ValueError, match='sped'):
        load_gait_config(bad)
