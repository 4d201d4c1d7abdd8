"""Tests of exo_sim.wearer: Riener-Edrich passive moments, the spastic reflex, its calibration."""

import copy
import math

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose, assert_array_equal

from exo_description.model import ALL_JOINTS
from exo_sim.wearer import (calibrate_reflex_gain, default_config_path, load_wearer_config,
                            riener_edrich_moments, Wearer, WEARER_JOINTS, WearerConfig)

DT = 0.001
DEG = math.pi / 180.0
IDX = {name: i for i, name in enumerate(ALL_JOINTS)}
LA, RA = IDX['left_ankle_fe'], IDX['right_ankle_fe']
LH, RH = IDX['left_hip_fe'], IDX['right_hip_fe']
LK, RK = IDX['left_knee_fe'], IDX['right_knee_fe']


@pytest.fixture
def raw():
    """A fresh deep copy of the installed wearer_spastic.yaml, as a dict."""
    with open(default_config_path(), encoding='utf-8') as stream:
        return copy.deepcopy(yaml.safe_load(stream))


def config(raw, **reflex):
    """The dict ``raw`` with some reflex fields replaced, loaded."""
    data = copy.deepcopy(raw)
    data['reflex'].update(reflex)
    return load_wearer_config(data)


def state(**values):
    """12-vector in ALL_JOINTS order, zeros except the named joints."""
    v = [0.0] * 12
    for name, x in values.items():
        v[IDX[name]] = x
    return v


def error_of(source):
    with pytest.raises(ValueError) as info:
        load_wearer_config(source)
    return str(info.value)


# --------------------------------------------------------------------------- Riener-Edrich

def test_riener_edrich_at_neutral_by_hand():
    hip, knee, ankle = riener_edrich_moments(0.0, 0.0, 0.0)
    # all angles 0: every exponential at its constant term
    assert_allclose(hip, math.exp(1.4655) - math.exp(1.3403) + 8.072, rtol=1e-14)  # 8.5815
    assert_allclose(knee, math.exp(1.800) - math.exp(-3.971) - 4.820 + math.exp(2.220),
                    rtol=1e-14)                                                    # 10.4181
    # ankle at 0 deg, knee 0: minus the paper's M_A
    assert_allclose(ankle, -(math.exp(2.1016) - math.exp(-7.9763) - 1.792), rtol=1e-14)
    assert_allclose((hip, knee, ankle), (8.5815, 10.4181, -6.3869), atol=1e-4)


def test_riener_edrich_dorsiflexed_ankle_by_hand():
    # our ankle +10 deg (dorsiflexion) = the paper's phi_A = -10 (plantarflexion positive)
    hip, knee, ankle = riener_edrich_moments(0.0, 0.0, 10.0)
    assert_allclose(ankle, -(math.exp(2.1016 + 0.843) - math.exp(-7.9763 - 1.949) - 1.792),
                    rtol=1e-14)
    assert_allclose(ankle, -17.211, atol=1e-3)  # plantarflexing, ~ -17.2 N m
    # the knee feels the stretched gastrocnemius: exp(1.800 - 0.0460 * (-10) ...)
    assert_allclose(knee, math.exp(1.800 + 0.460) - math.exp(-3.971 + 0.004) - 4.820
                    + math.exp(2.220), rtol=1e-14)                               # 13.9515
    assert_allclose(hip, math.exp(1.4655) - math.exp(1.3403) + 8.072, rtol=1e-14)


def test_riener_edrich_extended_hip_and_flexed_knee_by_hand():
    hip, _, _ = riener_edrich_moments(-20.0, 0.0, 0.0)
    # hip -20 deg: exp(1.4655 + 1.5) - exp(1.3403 - 0.61) + 8.072
    assert_allclose(hip, math.exp(2.9655) - math.exp(0.7303) + 8.072, rtol=1e-14)
    assert_allclose(hip, 25.4007, atol=1e-4)  # flexing
    _, knee, ankle = riener_edrich_moments(0.0, 90.0, 0.0)
    # knee 90 deg: exp(1.8 - 3.168) - exp(-3.971 + 4.455) - 4.820 + exp(2.22 - 13.5)
    assert_allclose(knee, math.exp(-1.368) - math.exp(0.484) - 4.820 + math.exp(-11.28),
                    rtol=1e-14)
    assert_allclose(knee, -6.1879, atol=1e-4)  # extending
    # knee 90 deg slackens the gastrocnemius: exp(2.1016 - 1.584) - exp(-7.9763 + 0.072) - 1.792
    assert_allclose(ankle, -(math.exp(0.5176) - math.exp(-7.9043) - 1.792), rtol=1e-14)


def test_riener_edrich_mixed_point_by_hand():
    # hip 30, knee 45, ankle -15 (plantarflexed: phi_A = +15)
    hip, knee, ankle = riener_edrich_moments(30.0, 45.0, -15.0)
    e_hip = math.exp(1.4655 - 0.153 - 2.25) - math.exp(1.3403 - 1.017 + 0.915) + 8.072
    e_knee = (math.exp(1.800 - 0.690 - 1.584 + 0.651) - math.exp(-3.971 - 0.006 + 2.2275 - 0.384)
              - 4.820 + math.exp(2.220 - 6.75))
    e_ankle = -(math.exp(2.1016 - 1.2645 - 0.792) - math.exp(-7.9763 + 2.9235 + 0.036) - 1.792)
    assert_allclose((hip, knee, ankle), (e_hip, e_knee, e_ankle), rtol=1e-13)
    assert_allclose((hip, knee, ankle), (5.0139, -3.7340, 0.7525), atol=1e-4)


def test_riener_edrich_is_vectorised():
    hip = np.array([[-20.0], [0.0]])
    knee = np.array([0.0, 90.0, 45.0])
    out = riener_edrich_moments(hip, knee, 10.0)
    for m in out:
        assert m.shape == (2, 3)
    for i in range(2):
        for j in range(3):
            one = riener_edrich_moments(hip[i, 0], knee[j], 10.0)
            assert_allclose([m[i, j] for m in out], [float(x) for x in one], rtol=1e-15)


def test_sign_conventions():
    # a dorsiflexed ankle is pushed into plantarflexion, a very plantarflexed one back up
    assert riener_edrich_moments(0.0, 0.0, 10.0)[2] < -17.0
    assert riener_edrich_moments(0.0, 0.0, -40.0)[2] > 2.0
    # an extended hip is pulled into flexion, a deeply flexed one back
    assert riener_edrich_moments(-20.0, 0.0, 0.0)[0] > 25.0
    assert riener_edrich_moments(90.0, 0.0, 0.0)[0] < -50.0
    # a deeply flexed knee is pushed into extension, a straight one into flexion
    assert riener_edrich_moments(0.0, 120.0, 0.0)[1] < -11.0
    assert riener_edrich_moments(0.0, 0.0, 0.0)[1] > 10.0
    # stiffness -dM/dq > 0 for each joint over Table 1's walking ranges (springs, not pumps)
    h, k, a = np.meshgrid(np.linspace(-10, 40, 11), np.linspace(0, 67, 12),
                          np.linspace(-20, 20, 9), indexing='ij')
    eps = 1e-5
    base = riener_edrich_moments(h, k, a)
    for i, shifted in enumerate([(h + eps, k, a), (h, k + eps, a), (h, k, a + eps)]):
        stiffness = -(riener_edrich_moments(*shifted)[i] - base[i]) / eps
        assert stiffness.min() > 0.0, i


# --------------------------------------------------------------------------- passive part

def test_passive_torque_in_the_wearer(raw):
    raw['passive_scale'] = {'hip_fe': 2.0, 'knee_fe': 0.5}  # ankle_fe defaults to 1.0
    raw['spastic_legs'] = []
    w = Wearer(load_wearer_config(raw), dt=DT)
    assert w.joints == WEARER_JOINTS == ('left_hip_fe', 'left_knee_fe', 'left_ankle_fe',
                                         'right_hip_fe', 'right_knee_fe', 'right_ankle_fe')
    q = state(left_hip_fe=-20 * DEG, left_knee_fe=30 * DEG, left_ankle_fe=10 * DEG,
              right_hip_fe=25 * DEG, right_knee_fe=5 * DEG, right_ankle_fe=-12 * DEG,
              left_hip_aa=0.1, right_ankle_aa=0.05)
    tau = w.torque(q, [0.0] * 12)
    expected = np.zeros(12)
    for side in ('left', 'right'):
        i = [IDX[f'{side}_{j}'] for j in ('hip_fe', 'knee_fe', 'ankle_fe')]
        m = riener_edrich_moments(*(np.array(q)[i] / DEG))
        expected[i] = [2.0 * m[0], 0.5 * m[1], m[2]]
    assert_allclose(tau, expected, rtol=1e-13, atol=1e-13)  # math.exp vs numpy's exp
    assert_allclose(w.passive_torque(q), expected, rtol=1e-13, atol=1e-13)
    others = [IDX[n] for n in ALL_JOINTS if n not in WEARER_JOINTS]
    assert_array_equal(tau[others], 0.0)
    assert_array_equal(w.reflex_torque(), 0.0)
    # numpy input gives the same
    assert_array_equal(w.torque(np.array(q), np.zeros(12)), tau)


def test_torque_checks_lengths(raw):
    w = Wearer(load_wearer_config(raw), dt=DT)
    with pytest.raises(ValueError, match=r'^q, qdot: expected 12 values each, got 11 and 12$'):
        w.torque([0.0] * 11, [0.0] * 12)
    with pytest.raises(ValueError, match=r'^q: expected 12 values, got shape \(3,\)$'):
        w.passive_torque([0.0] * 3)


# --------------------------------------------------------------------------- calibration

def test_calibration_knee_angle_and_gain(raw):
    cfg = load_wearer_config(raw)
    gain, knee = calibrate_reflex_gain(cfg)
    # the passive resistance (minus our ankle moment) at 10 deg dorsiflexion is the controls'
    assert_allclose(-riener_edrich_moments(0.0, knee, 10.0)[2], 6.21, rtol=0, atol=1e-12)
    # closed form without the small exponential: (2.1016 + 0.843 - ln(6.21 + 1.792)) / 0.0176
    # = 49.1425 deg; the neglected exp(-7.9763 - 1.949 + 0.0008 k) = 5.1e-5 N m moves the root
    # by 5.1e-5 / 0.141 N m/deg = 3.6e-4 deg (too much for the 1e-6 N m of the stretch test)
    closed = (2.9446 - math.log(8.002)) / 0.0176
    small = math.exp(-7.9763 - 1.949 + 0.0008 * closed)
    slope = 0.0176 * (6.21 + 1.792)
    assert_allclose(knee, closed - small / slope, atol=1e-7)
    assert_allclose(knee, 49.14217, atol=1e-5)
    # (9.51 - 6.21) N m over (60 - 20) deg/s, in rad/s: 0.0825 N m per deg/s = 4.7269 N m s/rad
    assert_allclose(gain, 3.30 / (40.0 * DEG), rtol=1e-12)
    assert_allclose(gain, 4.7269, atol=1e-4)
    assert_allclose(gain * DEG, 0.0825, rtol=1e-12)
    # gain_scale multiplies the calibrated gain in the model, not in the calibration
    w = Wearer(config(raw, gain_scale=2.0), dt=DT)
    assert w.calibration == (gain, knee)
    assert_allclose(w.gain, 2.0 * gain, rtol=1e-15)


def test_calibration_reproduced_by_a_simulated_stretch(raw):
    raw['spastic_legs'] = ['left']
    cfg = config(raw, threshold_std_deg_s=0.0)
    w = Wearer(cfg, dt=DT)
    assert w.thresholds == {'left': 20.0 * DEG}
    knee = w.calibration.knee_deg * DEG
    v = 60.0 * DEG  # the calibration's stretch velocity
    # ankle from -50 deg at 60 deg/s: 10 deg dorsiflexion at step 1000 (1 s: the 40 ms delay
    # and 50 time constants of the activation have passed)
    for n in range(1001):
        ankle = (-50.0 + 60.0 * n / 1000.0) * DEG
        q = state(left_knee_fe=knee, right_knee_fe=knee, left_ankle_fe=ankle, right_ankle_fe=ankle)
        tau = w.torque(q, state(left_ankle_fe=v, right_ankle_fe=v))
    assert ankle == 10.0 * DEG
    assert_allclose(-tau[LA], 9.51, rtol=0, atol=1e-6)   # the spastic leg: Chung's spastic mean
    assert_allclose(-tau[RA], 6.21, rtol=0, atol=1e-9)   # the control leg: the controls' mean
    assert_allclose(-w.reflex_torque()[LA], 3.30, rtol=0, atol=1e-6)


# --------------------------------------------------------------------------- reflex

def run_velocity(w, ankle_velocities, leg='left'):
    """Reflex torques at the ankle of ``leg`` for a sequence of its ankle velocities."""
    out = []
    for v in ankle_velocities:
        w.torque([0.0] * 12, state(**{f'{leg}_ankle_fe': v}))
        out.append(w.reflex_torque()[IDX[f'{leg}_ankle_fe']])
    return np.array(out)


def test_delay_with_a_velocity_impulse_and_step(raw):
    w = Wearer(config(raw, threshold_std_deg_s=0.0, activation_time_constant=0.0), dt=DT)
    assert w.delay_steps == 40 and w.alpha == 1.0
    thr = 20.0 * DEG
    v = 50.0 * DEG
    impulse = np.zeros(100)
    impulse[10] = v
    tau = run_velocity(w, impulse)
    expected = np.zeros(100)
    expected[50] = -w.gain * (v - thr)  # exactly 40 steps later, one step long
    assert_array_equal(tau, expected)
    w = Wearer(config(raw, threshold_std_deg_s=0.0, activation_time_constant=0.0), dt=DT)
    step = np.where(np.arange(100) >= 10, v, 0.0)
    tau = run_velocity(w, step)
    assert_array_equal(tau[:50], 0.0)
    assert_array_equal(tau[50:], -w.gain * (v - thr))


def test_no_delay_and_other_step_sizes(raw):
    w = Wearer(config(raw, threshold_std_deg_s=0.0, activation_time_constant=0.0, delay=0.0),
               dt=DT)
    assert w.delay_steps == 0
    tau = run_velocity(w, [0.0, 1.0, 0.0])
    assert_array_equal(tau, [0.0, -w.gain * (1.0 - 20.0 * DEG), 0.0])
    w = Wearer(config(raw, delay=0.040), dt=0.002)  # 20 steps of 2 ms
    assert w.delay_steps == 20
    w = Wearer(config(raw, delay=0.003), dt=0.001)  # 0.003 / 0.001 = 2.9999999999999996
    assert w.delay_steps == 3


def test_threshold_no_torque_below_linear_above(raw):
    w = Wearer(config(raw, threshold_std_deg_s=0.0, activation_time_constant=0.0, delay=0.0),
               dt=DT)
    thr = w.thresholds['left']
    assert thr == 20.0 * DEG
    below = np.array([-5.0, -thr, 0.0, 0.5 * thr, 0.999 * thr, thr])
    assert_array_equal(run_velocity(w, below), 0.0)
    above = thr + np.array([1e-3, 0.1, 0.5, 1.0, 3.0])
    tau = run_velocity(w, above)
    assert_allclose(tau, -w.gain * (above - thr), rtol=1e-12)
    slope = np.diff(tau) / np.diff(above)
    assert_allclose(slope, -w.gain, rtol=1e-9)


def test_activation_lag(raw):
    w = Wearer(config(raw, threshold_std_deg_s=0.0), dt=DT)  # T = 20 ms, delay 40 steps
    alpha = 1.0 - math.exp(-0.001 / 0.020)  # 0.0487706
    assert_allclose(w.alpha, alpha, rtol=1e-15)
    v = 40.0 * DEG
    tau = run_velocity(w, np.full(400, v))
    r = w.gain * (v - 20.0 * DEG)
    assert_array_equal(tau[:40], 0.0)
    k = np.arange(360)
    assert_allclose(tau[40:], -r * (1.0 - (1.0 - alpha) ** (k + 1)), rtol=1e-12)
    # one time constant after the delay: 1 - 1/e of the drive (to the discretisation's exactness)
    assert_allclose(tau[40 + 19] / -r, 1.0 - math.exp(-1.0), rtol=1e-12)
    # the stretch stops: the drive holds for the delay, then the torque decays exponentially
    tail = run_velocity(w, np.zeros(100))
    a0 = -tail[39]
    assert_allclose(tail[:40], -r * (1.0 - (1.0 - alpha) ** (k[:40] + 361)), rtol=1e-12)
    assert_allclose(tail[40:80], -a0 * (1.0 - alpha) ** np.arange(1, 41), rtol=1e-12)


def test_leg_not_spastic_gets_no_reflex(raw):
    raw['spastic_legs'] = ['left']
    w = Wearer(config(raw, threshold_std_deg_s=0.0, delay=0.0), dt=DT)
    assert w.spastic_legs == ('left',) and set(w.thresholds) == {'left'}
    tau = run_velocity(w, np.full(50, 3.0), leg='right')
    assert_array_equal(tau, 0.0)
    raw['spastic_legs'] = []
    w = Wearer(load_wearer_config(raw), dt=DT)
    assert w.thresholds == {}
    for _ in range(100):
        tau = w.torque([0.0] * 12, state(left_ankle_fe=3.0, right_ankle_fe=3.0))
    assert_array_equal(w.reflex_torque(), 0.0)
    assert_array_equal(tau, w.passive_torque([0.0] * 12))


# --------------------------------------------------------------------------- strides

def hip_wave(n, period=400, amplitude=1.0, phase=0.0):
    """Hip F/E velocities of ``n`` steps: a sine with ``period`` steps."""
    t = np.arange(n)
    return amplitude * np.sin(2 * np.pi * t / period + phase)


def run_strides(w, left, right):
    thresholds, strides = [], []
    for vl, vr in zip(left, right):
        w.torque([0.0] * 12, state(left_hip_fe=vl, right_hip_fe=vr))
        thresholds.append(w.thresholds)
        strides.append(w.strides)
    return thresholds, strides


def expected_draws(seed, count, mean=20.0, std=5.0, minimum=5.0):
    rng = np.random.default_rng(seed)
    return [max(minimum * DEG, mean * DEG + std * DEG * float(rng.standard_normal()))
            for _ in range(count)]


def test_stride_detection_with_hysteresis(raw):
    w = Wearer(load_wearer_config(raw), dt=DT)
    assert w.strides == {'left': 0, 'right': 0}
    # within +-h (0.2 rad/s): never a stride
    run_strides(w, hip_wave(1000, amplitude=0.19), hip_wave(1000, amplitude=0.19))
    assert w.strides == {'left': 0, 'right': 0}
    # rising through +h without first being below -h: no stride; the first starts after a dip
    w = Wearer(load_wearer_config(raw), dt=DT)
    _, strides = run_strides(w, [0.0, 0.5, 0.0, -0.3, 0.1, 0.21, 0.5, 0.1, 0.3], [0.0] * 9)
    assert [s['left'] for s in strides] == [0, 0, 0, 0, 0, 1, 1, 1, 1]
    assert w.strides == {'left': 1, 'right': 0}
    # five periods of a sine from 0 (rising first): the first rise does not count, the next 4 do
    w = Wearer(load_wearer_config(raw), dt=DT)
    _, strides = run_strides(w, hip_wave(2000), hip_wave(2000, phase=np.pi))
    # left: four rises after dips; right (starting with a dip): five
    assert w.strides == {'left': 4, 'right': 5}
    left = np.array([s['left'] for s in strides])
    starts = np.flatnonzero(np.diff(left)) + 1
    # each stride starts at the first step above +0.2 rad/s of a rising slope
    v = hip_wave(2000)
    assert all(v[i] > 0.2 >= v[i - 1] for i in starts)


def test_threshold_redraw_with_a_seed(raw):
    raw['spastic_legs'] = ['left', 'right']
    cfg = load_wearer_config(raw)
    left, right = hip_wave(2000), hip_wave(2000, phase=np.pi)
    w = Wearer(cfg, dt=DT, seed=7)
    draws = expected_draws(7, 11)
    # construction: left first, then right
    assert w.thresholds == {'left': draws[0], 'right': draws[1]}
    thresholds, strides = run_strides(w, left, right)
    # then one draw per stride start, in time order (left before right on the same step)
    events = []
    for n in range(1, len(strides)):
        for side in ('left', 'right'):
            if strides[n][side] != strides[n - 1][side]:
                events.append((n, side))
    assert len(events) == 9
    expected = {'left': draws[0], 'right': draws[1]}
    k = 2
    for n, side in events:
        expected[side] = draws[k]
        k += 1
        assert thresholds[n] == expected, (n, side)
        assert thresholds[n - 1][side] != expected[side]
    # same seed, same thresholds; another seed, others
    again, _ = run_strides(Wearer(cfg, dt=DT, seed=7), left, right)
    assert again == thresholds
    other, _ = run_strides(Wearer(cfg, dt=DT, seed=8), left, right)
    assert other[0] != thresholds[0] and other[-1] != thresholds[-1]


def test_simultaneous_stride_starts_draw_left_first(raw):
    raw['spastic_legs'] = ['left', 'right']
    w = Wearer(load_wearer_config(raw), dt=DT, seed=3)
    run_strides(w, [-1.0, 1.0], [-1.0, 1.0])
    draws = expected_draws(3, 4)
    assert w.strides == {'left': 1, 'right': 1}
    assert w.thresholds == {'left': draws[2], 'right': draws[3]}


def test_threshold_clipped_at_its_minimum(raw):
    cfg = config(raw, threshold_mean_deg_s=5.0, threshold_std_deg_s=50.0, threshold_min_deg_s=4.0)
    w = Wearer(cfg, dt=DT, seed=1)
    seen = [w.thresholds['left']]
    for _ in range(200):
        run_strides(w, [-1.0, 1.0], [0.0, 0.0])
        seen.append(w.thresholds['left'])
    assert w.strides['left'] == 200
    assert min(seen) == 4.0 * DEG
    assert sum(s == 4.0 * DEG for s in seen) > 50  # about half the draws
    assert_allclose(seen, expected_draws(1, 201, mean=5.0, std=50.0, minimum=4.0), rtol=0)


def test_threshold_std_zero_fixes_the_threshold(raw):
    w = Wearer(config(raw, threshold_std_deg_s=0.0), dt=DT, seed=5)
    thresholds, _ = run_strides(w, hip_wave(2000), hip_wave(2000))
    assert w.strides['left'] == 4
    assert all(t == {'left': 20.0 * DEG} for t in thresholds)


# --------------------------------------------------------------------------- configuration

def test_default_config_is_installed(raw):
    path = default_config_path()
    assert path.is_file()
    assert 'share' in path.parts and 'exo_sim' in path.parts
    assert path.name == 'wearer_spastic.yaml'
    cfg = load_wearer_config()
    assert isinstance(cfg, WearerConfig)
    assert cfg.source == str(path)
    assert cfg.spastic_legs == ('left',)
    assert dict(cfg.passive_scale) == {'hip_fe': 1.0, 'knee_fe': 1.0, 'ankle_fe': 1.0}
    r = cfg.reflex
    assert (r.gain_scale, r.delay, r.activation_time_constant, r.threshold_mean_deg_s,
            r.threshold_std_deg_s, r.threshold_min_deg_s, r.stride_hysteresis) == \
        (1.0, 0.040, 0.020, 20.0, 5.0, 5.0, 0.2)
    c = cfg.calibration
    assert (c.dorsiflexion_deg, c.target_nm, c.control_nm, c.stretch_velocity_deg_s) == \
        (10.0, 9.51, 6.21, 60.0)
    assert load_wearer_config(path) == cfg
    w = Wearer(None, dt=DT)
    assert w.config == cfg and w.delay_steps == 40


def test_optional_fields_default_to_one(raw):
    del raw['passive_scale']
    del raw['reflex']['gain_scale']
    cfg = load_wearer_config(raw)
    assert dict(cfg.passive_scale) == {'hip_fe': 1.0, 'knee_fe': 1.0, 'ankle_fe': 1.0}
    assert cfg.reflex.gain_scale == 1.0 and cfg.source == '<dict>'
    raw['spastic_legs'] = ['right', 'left']
    assert load_wearer_config(raw).spastic_legs == ('left', 'right')  # canonical order


def test_file_errors(tmp_path):
    missing = tmp_path / 'missing.yaml'
    assert error_of(missing) == f'wearer_config: {missing}: cannot read: No such file or directory'
    assert error_of(str(tmp_path)) == f'wearer_config: {tmp_path}: cannot read: Is a directory'
    bad = tmp_path / 'bad.yaml'
    bad.write_text('reflex: [1, 2\n', encoding='utf-8')
    assert error_of(bad) == (f"wearer_config: {bad}: not valid YAML: expected ',' or ']', but got "
                             "'<stream end>' (line 2, column 1)")
    bad.write_text('a: b: c\n', encoding='utf-8')
    assert error_of(bad) == (f'wearer_config: {bad}: not valid YAML: mapping values are not '
                             'allowed here (line 1, column 5)')
    bad.write_text('- 1\n- 2\n', encoding='utf-8')
    assert error_of(bad) == f'wearer_config: {bad}: expected a mapping at the top level'
    assert error_of(3) == 'wearer_config: expected None, a path or a mapping, got int'


def test_file_errors_name_the_file(raw, tmp_path):
    raw['reflex']['delay'] = -0.04
    path = tmp_path / 'w.yaml'
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    assert error_of(path) == f'wearer_config: {path}: reflex.delay: must be >= 0, got -0.04'


W = 'wearer_config: <dict>: '


@pytest.mark.parametrize('edit, message', [
    # unknown and missing fields
    (lambda d: d.update(extra=1), 'unknown field(s) extra'),
    (lambda d: d['reflex'].update(gain=1.0), 'reflex: unknown field(s) gain'),
    (lambda d: d['calibration'].update(sd_nm=4.79), 'calibration: unknown field(s) sd_nm'),
    (lambda d: d['passive_scale'].update(ankle_aa=1.0),
     'passive_scale: unknown field(s) ankle_aa'),
    (lambda d: d.pop('reflex'), 'missing field(s) reflex'),
    (lambda d: d.pop('spastic_legs'), 'missing field(s) spastic_legs'),
    (lambda d: d['reflex'].pop('delay'), 'reflex: missing field(s) delay'),
    (lambda d: d['calibration'].pop('target_nm'), 'calibration: missing field(s) target_nm'),
    (lambda d: d.update(reflex=[1]),
     'reflex: expected a mapping with delay, activation_time_constant, threshold_mean_deg_s, '
     'threshold_std_deg_s, threshold_min_deg_s, stride_hysteresis, gain_scale'),
    # not finite, not numbers
    (lambda d: d['reflex'].update(delay=float('inf')),
     'reflex.delay: expected a finite number, got inf'),
    (lambda d: d['calibration'].update(target_nm=float('nan')),
     'calibration.target_nm: expected a finite number, got nan'),
    (lambda d: d['passive_scale'].update(knee_fe='1'),
     "passive_scale.knee_fe: expected a number, got '1'"),
    (lambda d: d['reflex'].update(gain_scale=True),
     'reflex.gain_scale: expected a number, got True'),
    # ranges
    (lambda d: d['reflex'].update(delay=-0.001), 'reflex.delay: must be >= 0, got -0.001'),
    (lambda d: d['reflex'].update(activation_time_constant=-0.02),
     'reflex.activation_time_constant: must be >= 0, got -0.02'),
    (lambda d: d['reflex'].update(threshold_std_deg_s=-5.0),
     'reflex.threshold_std_deg_s: must be >= 0, got -5.0'),
    (lambda d: d['reflex'].update(threshold_min_deg_s=0.0),
     'reflex.threshold_min_deg_s: must be > 0, got 0.0'),
    (lambda d: d['reflex'].update(threshold_min_deg_s=-1),
     'reflex.threshold_min_deg_s: must be > 0, got -1.0'),
    (lambda d: d['reflex'].update(stride_hysteresis=-0.2),
     'reflex.stride_hysteresis: must be >= 0, got -0.2'),
    (lambda d: d['reflex'].update(gain_scale=-1.0), 'reflex.gain_scale: must be >= 0, got -1.0'),
    (lambda d: d['passive_scale'].update(hip_fe=-0.5),
     'passive_scale.hip_fe: must be >= 0, got -0.5'),
    # legs
    (lambda d: d.update(spastic_legs=['left', 'middle']),
     "spastic_legs: unknown leg 'middle' (expected left or right)"),
    (lambda d: d.update(spastic_legs=['left', 'left']), "spastic_legs: 'left' listed twice"),
    (lambda d: d.update(spastic_legs='left'),
     "spastic_legs: expected a list of legs (left, right), got 'left'"),
    (lambda d: d.update(spastic_legs=None),
     'spastic_legs: expected a list of legs (left, right), got None'),
    # calibration without a solution
    (lambda d: d['calibration'].update(stretch_velocity_deg_s=20.0),
     'calibration.stretch_velocity_deg_s: must be > reflex.threshold_mean_deg_s (20.0), '
     'got 20.0'),
    (lambda d: d['calibration'].update(target_nm=6.0),
     'calibration.target_nm: must be >= calibration.control_nm (6.21), got 6.0'),
    (lambda d: d['calibration'].update(control_nm=0.0, target_nm=1.0),
     'calibration.control_nm: must be > 0, got 0.0'),
    (lambda d: d['calibration'].update(control_nm=30.0, target_nm=35.0),
     'calibration: the knee angle where the passive resistance at 10.0 deg dorsiflexion is '
     '30.0 N m, -29.2 deg, is outside 0..135 deg'),
])
def test_config_errors(raw, edit, message):
    data = copy.deepcopy(raw)
    edit(data)
    assert error_of(data) == W + message


def test_wearer_argument_errors(raw):
    cfg = load_wearer_config(raw)
    for dt in (0.0, -0.001, float('nan'), True, '0.001'):
        with pytest.raises(ValueError) as info:
            Wearer(cfg, dt=dt)
        assert str(info.value) == f'wearer: dt: expected a finite number > 0, got {dt!r}'
    for seed in (-1, 1.5, True):
        with pytest.raises(ValueError) as info:
            Wearer(cfg, dt=DT, seed=seed)
        assert str(info.value) == f'wearer: seed: expected an integer >= 0, got {seed!r}'
    with pytest.raises(ValueError) as info:
        Wearer(config(raw, delay=0.0405), dt=DT)
    assert str(info.value) == ('wearer_config: <dict>: reflex.delay: 0.0405 s is not a whole '
                               'number of steps of dt = 0.001 s')
    assert Wearer(cfg, dt=DT, seed=np.int64(4)).thresholds == \
        {'left': expected_draws(4, 1)[0]}
