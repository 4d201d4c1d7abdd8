"""The controller node's start-up checks: tde2's TDE stability condition M_bar < 2 J, with J from
the model (exo_description.inertia, no PyBullet), and the laws' declared checks."""

import sys
from dataclasses import replace

import pytest

from procs import Process

from exo_control.controller_node import joint_inertia
from exo_control.gains import gains_for, load_gains
from exo_control.laws import CONTROLLERS, TDE2
from exo_description.model import ACTUATED_JOINTS
from exo_description.scenario import load_scenario
from exo_sim.plant import ExoPlant

ROS2 = [sys.executable, '-m', 'ros2_lite.cli']


@pytest.fixture(scope='module')
def inertia():
    """J per actuated joint as the node computes it: neutral pose, 75 kg / 1.75 m wearer."""
    return joint_inertia(ACTUATED_JOINTS, scenario='paper')


def test_j_is_the_plants_effective_inertia_at_the_neutral_pose(inertia):
    for scenario in ('paper', 'rehab'):
        got = joint_inertia(['left_knee_fe', 'right_hip_fe'], scenario=scenario)
        assert set(got) == {'left_knee_fe', 'right_hip_fe'}
        with ExoPlant(actuator_config=load_scenario(scenario).actuators_path) as plant:
            for joint, value in got.items():
                assert value == pytest.approx(plant.effective_inertia(joint), rel=1e-9)


def test_condition_is_strict_at_twice_the_inertia(inertia):
    j = inertia['left_ankle_fe']
    gains = gains_for('tde2', 'left_ankle_fe', load_gains())
    (below,) = TDE2.startup_checks(replace(gains, m_bar=2 * j * (1 - 1e-9)), j,
                                   joint='left_ankle_fe')
    (at,) = TDE2.startup_checks(replace(gains, m_bar=2 * j), j, joint='left_ankle_fe')
    assert below.ok is True and at.ok is False
    assert 'violated for left_ankle_fe' in at.message


def test_inertia_grows_with_the_wearer_and_depends_on_the_pose(inertia):
    heavy = joint_inertia(['left_hip_fe'], body_mass=97.5, scenario='paper')['left_hip_fe']
    light = joint_inertia(['left_hip_fe'], body_mass=52.5, scenario='paper')['left_hip_fe']
    assert light < inertia['left_hip_fe'] < heavy
    bent = joint_inertia(['left_hip_fe'], scenario='paper',
                         positions={'left_knee_fe': 1.2})['left_hip_fe']
    assert bent < inertia['left_hip_fe']  # a flexed knee brings the shank closer to the hip axis


def test_shipped_tde2_gains_satisfy_the_condition(inertia):
    table = load_gains()
    for j in ACTUATED_JOINTS:
        checks = TDE2.startup_checks(gains_for('tde2', j, table), inertia[j], joint=j)
        assert all(c.ok for c in checks), checks


def test_only_laws_that_ask_for_j_get_it():
    """The first-order laws declare no start-up check; tde2 declares one and needs J."""
    table = load_gains()
    for name, law in CONTROLLERS.items():
        gains = gains_for(name, 'left_knee_fe', table)
        if law.needs_joint_inertia:
            assert len(law.startup_checks(gains, 1.0, joint='left_knee_fe')) >= 1
            with pytest.raises(ValueError, match='needs the joint inertia'):
                law.startup_checks(gains, None)
        else:
            assert law.startup_checks(gains, None, joint='left_knee_fe') == ()


def test_node_logs_a_warning_naming_joint_m_bar_and_j(ros_domain_id, inertia):
    proc = Process(ROS2 + ['run', 'exo_control', 'mfanftsmc_node', '--ros-args', '-p',
                           'controller:=tde2', '-p', 'joints:=[left_knee_fe,left_hip_fe]',
                           '-p', 'scenario:=paper', '-p', 'gain_m_bar:=3.0'],
                   name='controllers', new_session=True)
    try:
        warn = proc.wait_for_line(r'TDE stability condition .* violated', timeout=60)
        ok = proc.wait_for_line(r'TDE stability condition .* holds', timeout=60)
        code = proc.stop()
    finally:
        proc.kill_group()
    assert 'WARN' in warn and 'left_knee_fe' in warn and 'M_bar = 3 kg m^2' in warn
    assert 'effective inertia at the neutral pose, wearer 75 kg / 1.75 m' in warn
    assert f'J = {inertia["left_knee_fe"]:.4g} kg m^2' in warn
    assert 'INFO' in ok and 'left_hip_fe' in ok and f'J = {inertia["left_hip_fe"]:.4g}' in ok
    assert code == 0
    proc.assert_no_traceback()


def test_bad_body_mass_exits_2_with_one_line(ros_domain_id):
    proc = Process(ROS2 + ['run', 'exo_control', 'mfanftsmc_node', '--ros-args', '-p',
                           'controller:=tde2', '-p', 'joints:=[left_knee_fe]', '-p',
                           'scenario:=paper', '-p', 'body_mass:=0.0'], name='controllers',
                   new_session=True)
    try:
        code = proc.wait(timeout=60)
    finally:
        proc.kill_group()
    lines = [ln for ln in proc.output.splitlines() if ln.startswith('error')]
    assert code == 2 and lines == ['error: parameter body_mass: expected a number > 0, got 0.0']


def test_a_gain_the_law_does_not_declare_exits_2_with_one_line(ros_domain_id):
    """tde2 has no Kp: ``gain_kp`` is refused, not silently ignored."""
    proc = Process(ROS2 + ['run', 'exo_control', 'mfanftsmc_node', '--ros-args', '-p',
                           'controller:=tde2', '-p', 'joints:=[left_knee_fe]', '-p',
                           'scenario:=paper', '-p', 'gain_kp:=3.0'], name='controllers',
                   new_session=True)
    try:
        code = proc.wait(timeout=60)
    finally:
        proc.kill_group()
    lines = [ln for ln in proc.output.splitlines() if ln.startswith('error')]
    assert code == 2 and len(lines) == 1, proc.output
    assert lines[0].startswith('error: parameter gain_kp: law tde2 has no such gain (its gain '
                               'parameters: gain_m_bar, gain_sigma1,')
