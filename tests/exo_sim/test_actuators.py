"""Tests of exo_sim.actuators: configuration loading and checking, the drive model functions."""

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose, assert_array_equal

from exo_description.model import ACTUATED_JOINTS, ACTUATED_LEG_JOINTS
from exo_sim import actuators
from exo_sim.actuators import (PASSIVE_JOINTS, DriveBank, default_config_path, friction_slope,
                               friction_torque, load_actuator_config, passive_torque, saturate)

# --------------------------------------------------------------------------------- config


def test_default_config_is_installed_and_complete():
    path = default_config_path()
    assert path.is_file()
    assert 'share' in path.parts and 'exo_sim' in path.parts
    cfg = load_actuator_config()
    assert tuple(cfg.drives) == ACTUATED_JOINTS
    assert tuple(cfg.passive) == PASSIVE_JOINTS == ('left_ankle_aa', 'right_ankle_aa')
    assert cfg.source == str(path)


def test_default_torque_limits_match_the_brief():
    cfg = load_actuator_config()
    expected = {'hip_aa': 120.0, 'hip_ei': 120.0, 'hip_fe': 120.0, 'knee_fe': 120.0,
                'ankle_fe': 80.0}
    for name in ACTUATED_JOINTS:
        assert cfg.drive(name).torque_limit == expected[name.split('_', 1)[1]]


def test_both_legs_share_the_drive_of_each_joint_type():
    cfg = load_actuator_config()
    for joint in ACTUATED_LEG_JOINTS:
        assert cfg.drive(f'left_{joint}') == cfg.drive(f'right_{joint}')
    assert cfg.passive['left_ankle_aa'] == cfg.passive['right_ankle_aa']


def test_default_values_are_plausible_and_stabilise_mfc():
    """Reflected inertias in the expected band, and b above the MFC bound b > J*Kp.

    J is a lower estimate of each joint's worst-case walking inertia in the exo_description URDF
    (rigid part as documented in actuators.yaml) plus J_r; Kp from Table 3.
    """
    cfg = load_actuator_config()
    kp = {'hip_aa': 20.0, 'hip_ei': 20.0, 'hip_fe': 15.0, 'knee_fe': 10.0, 'ankle_fe': 50.0}
    j_rigid = {'hip_aa': 7.5, 'hip_ei': 2.6, 'hip_fe': 4.9, 'knee_fe': 0.7, 'ankle_fe': 0.031}
    for joint in ACTUATED_LEG_JOINTS:
        d = cfg.drive(f'left_{joint}')
        if joint == 'ankle_fe':
            assert 0.01 <= d.reflected_inertia <= 0.2
        else:
            assert 0.5 <= d.reflected_inertia <= 1.0
        assert d.viscous > 1.2 * (j_rigid[joint] + d.reflected_inertia) * kp[joint], joint
    pas = cfg.passive['left_ankle_aa']
    assert (pas.stiffness, pas.damping, pas.rest_angle) == (30.0, 1.0, 0.0)


def test_reflected_inertia_is_n_squared_rotor():
    d = actuators.DriveParameters(torque_limit=1.0, gear_ratio=80.0, rotor_inertia=5e-6,
                                  viscous=0.0, coulomb=0.0, coulomb_velocity=0.01)
    assert d.reflected_inertia == pytest.approx(0.032)
    cfg = load_actuator_config()
    assert cfg.drive('left_hip_fe').reflected_inertia == pytest.approx(100.0 ** 2 * 6e-5)


def test_path_and_dict_give_the_same_config(tmp_path, default_config):
    from_dict = load_actuator_config(default_config)
    file = tmp_path / 'a.yaml'
    file.write_text(yaml.safe_dump(default_config))
    from_path = load_actuator_config(file)
    from_str = load_actuator_config(str(file))
    assert dict(from_dict.drives) == dict(from_path.drives) == dict(from_str.drives)
    assert dict(from_dict.passive) == dict(from_path.passive)
    assert from_dict.source == '<dict>' and from_path.source == str(file)


def test_config_is_read_only():
    cfg = load_actuator_config()
    with pytest.raises(TypeError):
        cfg.drives['left_hip_fe'] = None
    with pytest.raises(AttributeError):
        cfg.drive('left_hip_fe').viscous = 0.0


def _edit(cfg, section, joint, **fields):
    cfg[section][joint] = dict(cfg[section][joint], **fields)
    return cfg


@pytest.mark.parametrize('mutate, words', [
    (lambda c: c['drives'].pop('right_knee_fe'), ['missing joint', 'right_knee_fe']),
    (lambda c: c['drives'].__setitem__('left_toe', c['drives']['left_hip_fe']),
     ['unknown joint', 'left_toe']),
    (lambda c: c['passive'].pop('left_ankle_aa'), ['passive', 'left_ankle_aa']),
    (lambda c: c.pop('drives'), ['drives', 'mapping']),
    (lambda c: c.__setitem__('extra', 1), ['unknown top-level', 'extra']),
    (lambda c: _edit(c, 'drives', 'left_hip_fe', viscous=-1.0), ['left_hip_fe.viscous', '>= 0']),
    (lambda c: _edit(c, 'drives', 'left_hip_fe', torque_limit=0.0),
     ['left_hip_fe.torque_limit', '> 0']),
    (lambda c: _edit(c, 'drives', 'left_ankle_fe', coulomb_velocity=0.0),
     ['left_ankle_fe.coulomb_velocity']),
    (lambda c: _edit(c, 'drives', 'left_knee_fe', gear_ratio=float('nan')),
     ['left_knee_fe.gear_ratio', 'finite']),
    (lambda c: _edit(c, 'drives', 'left_knee_fe', coulomb='2'), ['left_knee_fe.coulomb',
                                                                  'number']),
    (lambda c: _edit(c, 'drives', 'left_knee_fe', coulomb=True), ['left_knee_fe.coulomb']),
    (lambda c: _edit(c, 'drives', 'left_knee_fe', armature=1.0), ['unknown field', 'armature']),
    (lambda c: c['drives']['left_knee_fe'].pop('rotor_inertia'),
     ['missing field', 'rotor_inertia']),
    (lambda c: _edit(c, 'passive', 'right_ankle_aa', stiffness=-30.0),
     ['right_ankle_aa.stiffness']),
    (lambda c: c['drives'].__setitem__('left_hip_aa', 5), ['left_hip_aa', 'mapping']),
])
def test_bad_config_raises_naming_the_problem(default_config, mutate, words):
    mutate(default_config)
    with pytest.raises(ValueError) as info:
        load_actuator_config(default_config)
    message = str(info.value)
    assert message.startswith('actuator_config')
    assert '\n' not in message
    for word in words:
        assert word in message


def test_bad_sources(tmp_path):
    with pytest.raises(ValueError, match='cannot read'):
        load_actuator_config(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('drives: [unclosed\n')
    with pytest.raises(ValueError, match='not valid YAML') as err:
        load_actuator_config(bad)
    # one line, naming the file and where the YAML is wrong
    assert str(err.value) == (f"actuator_config: {bad}: not valid YAML: expected ',' or ']', "
                              "but got '<stream end>' (line 2, column 1)")
    listing = tmp_path / 'list.yaml'
    listing.write_text('- 1\n- 2\n')
    with pytest.raises(ValueError, match='mapping at the top level'):
        load_actuator_config(listing)
    with pytest.raises(ValueError, match='expected None, a path or a mapping'):
        load_actuator_config(42)


def test_drive_lookup_of_a_passive_joint_fails():
    with pytest.raises(ValueError, match='left_ankle_aa'):
        load_actuator_config().drive('left_ankle_aa')


# --------------------------------------------------------------------------------- model


def test_saturate_by_hand():
    out = saturate([150.0, -150.0, 50.0, -79.0, 81.0], [120.0, 120.0, 120.0, 80.0, 80.0])
    assert_array_equal(out, [120.0, -120.0, 50.0, -79.0, 80.0])


def test_friction_torque_by_hand():
    # b qdot + F_c tanh(qdot / v_eps) with b = 10, F_c = 2, v_eps = 0.02
    f = friction_torque([0.0, 0.02, -0.02, 3.0], 10.0, 2.0, 0.02)
    assert_allclose(f, [0.0, 0.2 + 2.0 * math.tanh(1.0), -(0.2 + 2.0 * math.tanh(1.0)),
                        30.0 + 2.0], rtol=0, atol=1e-12)
    assert f[1] == pytest.approx(1.7231883119115295)


def test_friction_opposes_motion_and_is_odd():
    qdot = np.linspace(-5.0, 5.0, 101)
    f = friction_torque(qdot, 20.0, 2.0, 0.02)
    assert np.all(f * qdot >= 0.0)
    assert_allclose(f, -friction_torque(-qdot, 20.0, 2.0, 0.02), atol=1e-12)


def test_friction_slope_is_the_derivative():
    qdot = np.array([-1.0, -0.03, -0.005, 0.0, 0.004, 0.02, 0.5])
    h = 1e-7
    numeric = (friction_torque(qdot + h, 20.0, 2.0, 0.02)
               - friction_torque(qdot - h, 20.0, 2.0, 0.02)) / (2 * h)
    assert_allclose(friction_slope(qdot, 20.0, 2.0, 0.02), numeric, rtol=1e-6)
    assert friction_slope(0.0, 20.0, 2.0, 0.02) == pytest.approx(20.0 + 2.0 / 0.02)


def test_passive_torque_by_hand():
    out = passive_torque([0.1, -0.2], [1.0, 0.0], 30.0, 1.0, 0.0)
    assert_allclose(out, [-3.0 - 1.0, 6.0], atol=1e-12)
    assert passive_torque(0.05, 0.0, 30.0, 1.0, 0.05) == 0.0


def test_drive_bank_arrays_follow_the_name_order():
    cfg = load_actuator_config()
    names = ('right_ankle_fe', 'left_hip_aa')
    bank = DriveBank(cfg, names)
    assert bank.names == names
    assert_array_equal(bank.torque_limit, [80.0, 120.0])
    assert_allclose(bank.reflected_inertia,
                    [cfg.drive(n).reflected_inertia for n in names])
    with pytest.raises(ValueError):
        bank.viscous[0] = 1.0
    assert_array_equal(bank.saturate([100.0, -200.0]), [80.0, -120.0])
    qd = np.array([0.3, -0.1])
    assert_allclose(bank.friction(qd), friction_torque(qd, bank.viscous, bank.coulomb,
                                                       bank.coulomb_velocity))
    assert_allclose(bank.friction_slope(qd), friction_slope(qd, bank.viscous, bank.coulomb,
                                                            bank.coulomb_velocity))
    full = DriveBank(cfg)
    assert full.names == ACTUATED_JOINTS


def test_source_tree_fallback_path_exists():
    # The fallback used without an ament index points at the same file in the source tree.
    src = Path(actuators.__file__).resolve().parent.parent / 'config' / 'actuators.yaml'
    assert src.is_file()
    assert src.read_text() == default_config_path().read_text()
