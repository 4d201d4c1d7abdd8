"""exo_description.inertia: the effective joint inertia from the model equals PyBullet's.

The controllers' TDE check takes J from :func:`exo_description.inertia.effective_inertia` (no
PyBullet); the plant's :meth:`exo_sim.plant.ExoPlant.effective_inertia` is the reference.
"""

import math

import pytest

from exo_description.inertia import effective_inertia, reflected_inertia, rigid_joint_inertia
from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_description.scenario import load_scenario, scenario_names
from exo_sim.actuators import load_actuator_config
from exo_sim.plant import ExoPlant

POSES = {
    'neutral': None,
    'swing': {'left_hip_fe': 0.6, 'left_knee_fe': 1.1, 'left_ankle_fe': -0.2,
              'right_hip_fe': -0.15, 'right_knee_fe': 0.1, 'right_ankle_fe': 0.15},
    'twisted': {'left_hip_aa': 0.2, 'left_hip_ei': 0.5, 'left_hip_fe': 0.3, 'left_knee_fe': 0.8,
                'left_ankle_aa': 0.1, 'right_hip_aa': -0.1, 'right_hip_ei': -0.4,
                'right_ankle_fe': 0.3, 'right_ankle_aa': -0.15},
}


@pytest.mark.parametrize('body_mass, body_height', [(75.0, 1.75), (52.5, 1.6), (97.5, 1.9)])
@pytest.mark.parametrize('pose', sorted(POSES))
def test_equals_the_plant_at_several_poses_and_wearers(body_mass, body_height, pose):
    actuators = load_scenario('rehab').actuators_path
    got = effective_inertia(actuators, body_mass=body_mass, body_height=body_height,
                            positions=POSES[pose])
    assert tuple(got) == ALL_JOINTS
    with ExoPlant(body_mass=body_mass, body_height=body_height, actuator_config=actuators,
                  initial_positions=POSES[pose]) as plant:
        for joint in ALL_JOINTS:
            assert got[joint] == pytest.approx(plant.effective_inertia(joint), rel=1e-6), joint


def test_pose_matters_where_it_should():
    neutral = rigid_joint_inertia()
    bent = rigid_joint_inertia(positions={'left_knee_fe': 1.2})
    assert bent['left_hip_fe'] < neutral['left_hip_fe']       # the shank comes closer to the axis
    assert bent['left_knee_fe'] == pytest.approx(neutral['left_knee_fe'], rel=1e-12)
    assert bent['right_hip_fe'] == pytest.approx(neutral['right_hip_fe'], rel=1e-12)
    assert neutral['left_hip_fe'] == pytest.approx(neutral['right_hip_fe'], rel=1e-9)


@pytest.mark.parametrize('scenario', scenario_names())
def test_reflected_inertia_equals_exo_sims_loader(scenario):
    path = load_scenario(scenario).actuators_path
    got = reflected_inertia(path)
    cfg = load_actuator_config(path)
    assert tuple(got) == ACTUATED_JOINTS
    for joint in ACTUATED_JOINTS:
        assert got[joint] == cfg.drive(joint).reflected_inertia
    assert got['left_hip_fe'] == pytest.approx(0.6) and got['left_ankle_fe'] == pytest.approx(0.032)


def test_effective_is_rigid_plus_reflected():
    path = load_scenario('paper').actuators_path
    rigid, rotor = rigid_joint_inertia(), reflected_inertia(path)
    j = effective_inertia(path)
    for joint in ALL_JOINTS:
        assert j[joint] == rigid[joint] + rotor.get(joint, 0.0)


def test_hand_made_urdf():
    """One link of 2 kg at 0.5 m on a z axis with Izz 0.1, behind a fixed joint: 0.1 + 2*0.25."""
    urdf = '''<robot name="r">
      <link name="base"/>
      <joint name="j" type="revolute"><parent link="base"/><child link="a"/>
        <origin xyz="0 0 1" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
      <link name="a"><inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="1"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.05"/></inertial></link>
      <joint name="f" type="fixed"><parent link="a"/><child link="b"/>
        <origin xyz="0 0 0" rpy="0.3 0 0"/></joint>
      <link name="b"><inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="1"/>
        <inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.05"/></inertial></link>
    </robot>'''
    got = rigid_joint_inertia(urdf, positions={'j': 0.7})
    # link b's inertia is tilted by the fixed joint's roll: its z moment is 0.05 cos^2(0.3)
    assert got == {'j': pytest.approx(0.05 + 0.05 * math.cos(0.3) ** 2 + 2 * 0.25)}


@pytest.mark.parametrize('source, match', [
    ({'drives': {}}, r'drives\.left_hip_aa: missing'),
    ({'drives': 3}, r'drives: expected a mapping'),
    ({'drives': {j: {'gear_ratio': 100.0, 'rotor_inertia': -1.0} for j in ACTUATED_JOINTS}},
     r'rotor_inertia >= 0'),
    ({'drives': {j: {'gear_ratio': 'x', 'rotor_inertia': 1.0} for j in ACTUATED_JOINTS}},
     r'gear_ratio: expected a number'),
])
def test_bad_actuator_config(source, match):
    with pytest.raises(ValueError, match=match):
        reflected_inertia(source)


def test_bad_pose_and_urdf():
    with pytest.raises(ValueError, match=r"unknown joint 'left_elbow'"):
        rigid_joint_inertia(positions={'left_elbow': 0.1})
    with pytest.raises(ValueError, match='finite'):
        rigid_joint_inertia(positions={'left_knee_fe': math.nan})
    with pytest.raises(ValueError, match='not valid XML'):
        rigid_joint_inertia('<robot')
