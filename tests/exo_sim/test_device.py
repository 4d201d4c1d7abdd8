"""The emulated device: its configuration, the drives' measurement and the command side."""

import copy
import math
import re

import numpy as np
import numpy.testing as npt
import pytest
import yaml

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_sim.device import (CommandDelay, DriveActuation, DriveSensing, load_device_config,
                            stick_slip_arrays)

DT = 1e-3
KNEE = ALL_JOINTS.index('left_knee_fe')
PASSIVE = ALL_JOINTS.index('left_ankle_aa')
DRIVE = {'rated_torque': 60.0, 'encoder_bits': 17, 'velocity_filter_hz': 0.0,
         'delay_cycles': 0, 'current_bandwidth_hz': 0.0, 'breakaway': 10.8, 'sliding': 5.4,
         'stribeck_velocity': 0.1}


def raw(**changes):
    """A device mapping: every drive ``DRIVE`` with ``changes``."""
    return {'drives': {j: {**DRIVE, **changes} for j in ACTUATED_JOINTS}}


def config(**changes):
    return load_device_config(raw(**changes))


def zeros():
    return [0.0] * len(ALL_JOINTS)


def test_the_installed_device_and_its_sources():
    cfg = load_device_config()
    assert cfg.source.endswith('device_rehab.yaml')
    knee, ankle = cfg.drives['left_knee_fe'], cfg.drives['right_ankle_fe']
    assert (knee.encoder_bits, knee.delay_cycles, knee.current_bandwidth_hz) == (17, 3, 500.0)
    # breakaway 18 % of the rated torque, sliding half of it, Stribeck 0.1 rad/s
    assert knee.breakaway == pytest.approx(0.18 * knee.rated_torque)
    assert ankle.breakaway == pytest.approx(0.18 * ankle.rated_torque)
    assert knee.sliding == knee.breakaway / 2 and knee.stribeck_velocity == 0.1
    # one 17-bit count per 1 ms cycle is 0.048 rad/s of reported velocity
    assert knee.resolution / DT == pytest.approx(0.0479, abs=1e-4)
    assert (knee.sensing_delay, knee.actuation_delay) == (2, 1)
    assert stick_slip_arrays(cfg)[0] == tuple(cfg.drives[j].breakaway for j in ACTUATED_JOINTS)


def test_the_quantizer_grid():
    cfg = config(encoder_bits=8)
    count = 2 * math.pi / 256
    sensing = DriveSensing(cfg, dt=DT)
    for angle, want in ((0.0, 0.0), (0.4 * count, 0.0), (0.6 * count, count),
                        (-0.6 * count, -count), (3.49 * count, 3 * count),
                        (100.5001 * count, 101 * count)):
        q = zeros()
        q[KNEE] = angle
        q[PASSIVE] = angle
        got, _ = DriveSensing(cfg, dt=DT).apply(q, zeros())
        assert got[KNEE] == pytest.approx(want, abs=1e-15), angle
        assert got[PASSIVE] == angle  # no drive on the passive joint: the true angle
    assert sensing.apply(zeros(), zeros())[0] == tuple(zeros())


def test_the_velocity_a_drive_reports_for_a_known_motion():
    """A constant 0.3 rad/s: the counts' difference over 1 ms, through the drive's filter."""
    cfg = config(encoder_bits=17)
    count = 2 * math.pi / 2 ** 17
    v = 0.3
    raw_sensing = DriveSensing(cfg, dt=DT)
    filtered = DriveSensing(config(velocity_filter_hz=100.0), dt=DT)
    gain = 1.0 - math.exp(-2 * math.pi * 100.0 * DT)
    vf = v                                        # the drive was moving before step 0
    previous = round((0.1 - DT * v) / count) * count
    reported = []
    for k in range(200):
        q, qdot = zeros(), zeros()
        q[KNEE], qdot[KNEE] = 0.1 + v * k * DT, v
        c = round(q[KNEE] / count) * count
        w = (c - previous) / DT
        previous = c
        vf += gain * (w - vf)
        got = raw_sensing.apply(q, qdot)
        npt.assert_allclose(got[0][KNEE], c, rtol=0, atol=1e-15)
        npt.assert_allclose(got[1][KNEE], w, rtol=0, atol=1e-9)
        npt.assert_allclose(filtered.apply(q, qdot)[1][KNEE], vf, rtol=0, atol=1e-9)
        reported.append(got[1][KNEE])
    reported = np.array(reported)
    # the raw difference is a whole number of counts per cycle: 6 or 7 at 0.3 rad/s
    steps = np.round(reported * DT / count)
    npt.assert_allclose(reported * DT / count, steps, atol=1e-6)
    assert set(steps.astype(int)) == {6, 7}
    # and it averages to the true velocity
    assert abs(reported.mean() - v) < count / DT / 100


def test_the_delay_shown_by_an_impulse_in_and_out():
    """A one-step jump of the angle reaches the reported state ``sensing_delay`` steps late."""
    for cycles, late in ((0, 0), (1, 0), (3, 2), (4, 3)):
        sensing = DriveSensing(config(delay_cycles=cycles, encoder_bits=32), dt=DT)
        out = []
        for k in range(10):
            q = zeros()
            q[KNEE] = 1.0 if k == 4 else 0.0
            out.append(sensing.apply(q, zeros())[0][KNEE])
        assert [round(v, 6) for v in out] == [1.0 if k == 4 + late else 0.0 for k in range(10)]
    # the command side: one cycle whenever there is a delay; 0 N m before the first command
    for cycles, late in ((0, 0), (1, 1), (3, 1)):
        actuation = DriveActuation(config(delay_cycles=cycles), dt=DT, limits=[120.0] * 10)
        out = [actuation.apply([10.0 if k == 4 else 0.0] + [0.0] * 9)[0] for k in range(10)]
        assert out == [10.0 if k == 4 + late else 0.0 for k in range(10)], cycles


def test_the_current_loop_lag_and_the_saturation():
    f = 500.0
    actuation = DriveActuation(config(current_bandwidth_hz=f), dt=DT, limits=[120.0] * 10)
    a = 2 * math.pi * f * DT
    torque = 0.0
    for _ in range(5):
        got = actuation.apply([50.0] + [0.0] * 9)[0]
        # the step's mean of the first-order response from ``torque`` towards 50 N m
        assert got == pytest.approx(50.0 + (torque - 50.0) * (1 - math.exp(-a)) / a, rel=1e-12)
        torque = 50.0 + (torque - 50.0) * math.exp(-a)
    # a command beyond the limit is clipped before the loop: it settles at the limit
    ideal = DriveActuation(config(), dt=DT, limits=[120.0] * 10)
    assert ideal.apply([500.0, -500.0] + [1.0] * 8)[:3] == [120.0, -120.0, 1.0]


def test_the_command_delay_line_by_hand():
    """N = 2: u_{k-2}, and zero torque in steps 0 and 1, before any command has arrived."""
    delay = CommandDelay(steps=2, size=3)
    commands = [[1.0, 10.0, -1.0], [2.0, 20.0, -2.0], [3.0, 30.0, -3.0], [4.0, 40.0, -4.0],
                [5.0, 50.0, -5.0]]
    out = np.array([delay.apply(u) for u in commands])
    npt.assert_array_equal(out, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 10.0, -1.0],
                                 [2.0, 20.0, -2.0], [3.0, 30.0, -3.0]])
    # no saturation, no lag: any value comes out as it went in, N steps later
    one = CommandDelay(steps=1, size=1)
    assert [one.apply([v])[0] for v in (1e6, -3.5, 0.25)] == [0.0, 1e6, -3.5]
    # N = 0: the commands pass through
    none = CommandDelay(steps=0, size=2)
    assert none.apply((7.0, -8.0)) == [7.0, -8.0]


def test_the_command_delay_of_one_step_is_the_drives_command_side_delay():
    """Within the limits and with an ideal current loop, DriveActuation's delay is the same."""
    rng = np.random.default_rng(5)
    drive = DriveActuation(config(delay_cycles=1), dt=DT, limits=[120.0] * 10)
    delay = CommandDelay(steps=1)
    for _ in range(20):
        u = rng.uniform(-100.0, 100.0, 10).tolist()
        assert delay.apply(u) == drive.apply(u)


@pytest.mark.parametrize('kwargs, message', [
    ({'steps': -1}, 'command delay steps: must be >= 0, got -1'),
    ({'steps': 1.5}, 'command delay steps: expected a whole number, got 1.5'),
    ({'steps': True}, 'command delay steps: expected a whole number, got True'),
    ({'steps': 1, 'size': 0}, 'command delay size: must be > 0, got 0'),
])
def test_a_bad_command_delay_is_refused(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        CommandDelay(**kwargs)
    with pytest.raises(TypeError):
        CommandDelay(2)   # keyword-only


def test_a_command_delay_refuses_the_wrong_number_of_commands():
    with pytest.raises(ValueError, match='expected 10 commands, got 9'):
        CommandDelay(steps=1).apply([0.0] * 9)


BAD = [
    (lambda d: d['drives']['left_knee_fe'].update(encoder_bits=7),
     'drives.left_knee_fe.encoder_bits: must be 8-32 bits per turn, got 7'),
    (lambda d: d['drives']['left_knee_fe'].update(encoder_bits=33),
     'drives.left_knee_fe.encoder_bits: must be 8-32 bits per turn, got 33'),
    (lambda d: d['drives']['left_knee_fe'].update(encoder_bits=17.5),
     'drives.left_knee_fe.encoder_bits: expected a whole number, got 17.5'),
    (lambda d: d['drives']['left_knee_fe'].update(delay_cycles=-1),
     'drives.left_knee_fe.delay_cycles: must be >= 0 cycles, got -1'),
    (lambda d: d['drives']['left_knee_fe'].update(breakaway=5.0),
     'drives.left_knee_fe.breakaway: 5.0 N m is below the sliding friction 5.4 N m (a joint '
     'breaks away at no less than it slides)'),
    (lambda d: d['drives']['left_knee_fe'].update(sliding=-1.0),
     'drives.left_knee_fe.sliding: must be >= 0, got -1.0'),
    (lambda d: d['drives']['left_knee_fe'].update(stribeck_velocity=0.0),
     'drives.left_knee_fe.stribeck_velocity: must be > 0, got 0.0'),
    (lambda d: d['drives']['left_knee_fe'].update(backlash=0.1),
     'drives.left_knee_fe: unknown field(s) backlash (known: rated_torque, encoder_bits, '
     'velocity_filter_hz, delay_cycles, current_bandwidth_hz, breakaway, sliding, '
     'stribeck_velocity)'),
    (lambda d: d['drives']['left_knee_fe'].pop('sliding'),
     'drives.left_knee_fe: missing field(s) sliding'),
    (lambda d: d['drives'].pop('right_ankle_fe'), 'drives: missing joint(s) right_ankle_fe'),
    (lambda d: d['drives'].update(left_ankle_aa=dict(DRIVE)),
     'drives: unknown joint(s) left_ankle_aa'),
    (lambda d: d.update(bus='ethercat'), 'unknown top-level key(s) bus (known: drives)'),
    (lambda d: d['drives']['left_knee_fe'].update(rated_torque=float('nan')),
     'drives.left_knee_fe.rated_torque'),
]


@pytest.mark.parametrize('change, message', BAD)
def test_bad_device_files_are_one_line_naming_the_field(tmp_path, change, message):
    data = copy.deepcopy(raw())
    change(data)
    path = tmp_path / 'device.yaml'
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError) as err:
        load_device_config(path)
    text = str(err.value)
    assert text.startswith(f'device_config: {path}: ') and message in text, text
    assert '\n' not in text


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ValueError, match=r'^device_config: .*nope.yaml: cannot read: '):
        load_device_config(tmp_path / 'nope.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('drives: [1\n')
    with pytest.raises(ValueError, match=r'^device_config: .*bad.yaml: not valid YAML: '):
        load_device_config(bad)
