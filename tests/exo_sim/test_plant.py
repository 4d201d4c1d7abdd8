"""Tests of exo_sim.plant.ExoPlant on the exo_description URDF and on a hand-made URDF."""

import math

import numpy as np
import pybullet as pb
import pytest
from numpy.testing import assert_allclose

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_sim.actuators import load_actuator_config
from exo_sim.plant import ExoPlant, PlantState

ACT = [ALL_JOINTS.index(n) for n in ACTUATED_JOINTS]
DT = 1e-3
# A posture away from every joint limit (rad).
MID = {'hip_aa': 0.1, 'hip_ei': 0.0, 'hip_fe': 0.3, 'knee_fe': 0.6, 'ankle_fe': 0.0}


def mid_posture():
    return {f'{s}_{j}': v for s in ('left', 'right') for j, v in MID.items()}


def rigid_mass_matrix(plant):
    """PyBullet's own mass matrix at the plant's state (canonical order: no permutation here)."""
    q = list(plant.state().q)
    return np.array(pb.calculateMassMatrix(plant.body_id, q, physicsClientId=plant.client_id))


def mechanical_energy(plant):
    """Kinetic energy (with the rotors) plus the passive springs' energy; no gravity."""
    st = plant.state()
    qd = np.array(st.qdot)
    spring = sum(0.5 * p.stiffness * (st.q[ALL_JOINTS.index(n)] - p.rest_angle) ** 2
                 for n, p in plant.actuators.passive.items())
    return 0.5 * qd @ plant.mass_matrix() @ qd + spring


# ------------------------------------------------------------------------------ construction


def test_default_plant_basics():
    with ExoPlant() as plant:
        assert plant.joint_names == ALL_JOINTS
        assert plant.actuated_names == ACTUATED_JOINTS
        assert plant.time == 0.0 and plant.step_count == 0 and plant.dt == DT
        st = plant.state()
        assert isinstance(st, PlantState)
        assert len(st.q) == len(st.qdot) == len(st.effort) == 12
        assert st.q == (0.0,) * 12 and st.qdot == (0.0,) * 12 and st.effort == (0.0,) * 12
        assert plant.torque_limits == (120.0, 120.0, 120.0, 120.0, 80.0) * 2
        for _ in range(5):
            plant.step([0.0] * 10)
        assert plant.step_count == 5 and plant.time == pytest.approx(5 * DT)


def test_initial_positions_are_honoured():
    init = {'left_hip_fe': 0.4, 'left_knee_fe': 0.9, 'right_ankle_fe': -0.2,
            'right_ankle_aa': 0.1, 'right_hip_ei': -0.3}
    with ExoPlant(initial_positions=init) as plant:
        st = plant.state()
        for name, value in init.items():
            assert st.q[ALL_JOINTS.index(name)] == pytest.approx(value, abs=1e-12)
        others = [i for i, n in enumerate(ALL_JOINTS) if n not in init]
        assert all(st.q[i] == 0.0 for i in others)
        assert st.qdot == (0.0,) * 12
        # before any step the passive effort is the spring torque at the initial angle
        assert st.effort[ALL_JOINTS.index('right_ankle_aa')] == pytest.approx(-30.0 * 0.1)


def test_initial_velocities_are_honoured():
    vel = {'left_hip_fe': 1.5, 'right_knee_fe': -2.0, 'left_ankle_aa': 0.3}
    with ExoPlant(initial_positions={'right_knee_fe': 0.8}, initial_velocities=vel,
                  gravity=0.0) as plant:
        st = plant.state()
        for name in ALL_JOINTS:
            assert st.qdot[ALL_JOINTS.index(name)] == pytest.approx(vel.get(name, 0.0),
                                                                    abs=1e-12)
        assert st.q[ALL_JOINTS.index('right_knee_fe')] == pytest.approx(0.8)
        plant.step([0.0] * 10)
        # the knee keeps moving in the given direction (friction slows it, cannot reverse it)
        i = ALL_JOINTS.index('right_knee_fe')
        assert -2.0 < plant.state().qdot[i] < 0.0
        assert plant.state().q[i] < 0.8


def test_plants_are_independent_clients():
    with ExoPlant() as a, ExoPlant(initial_positions={'left_knee_fe': 0.5}) as b:
        assert a.client_id != b.client_id
        for _ in range(50):
            a.step([10.0] * 10)
        assert b.step_count == 0 and b.state().q[3] == pytest.approx(0.5)


def test_close_is_idempotent_and_final():
    plant = ExoPlant()
    plant.close()
    plant.close()
    with pytest.raises(RuntimeError, match='closed'):
        plant.step([0.0] * 10)
    with pytest.raises(RuntimeError, match='closed'):
        plant.state()


def test_pelvis_and_dh_base_are_fixed_links():
    with ExoPlant(initial_positions={'left_knee_fe': 0.2}) as plant:
        base0 = plant.link_pose('dh_base')
        foot0 = plant.link_pose('left_foot_link')
        assert_allclose(base0[0], (0.0, 0.0, 1.0), atol=1e-9)  # exo.urdf: dh_base 1 m above
        assert plant.link_pose('pelvis') == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))
        for _ in range(200):
            plant.step({'left_knee_fe': 60.0})
        assert_allclose(plant.link_pose('dh_base')[0], base0[0], atol=1e-9)
        assert_allclose(plant.link_pose('dh_base')[1], base0[1], atol=1e-9)
        assert np.linalg.norm(np.subtract(plant.link_pose('left_foot_link')[0], foot0[0])) > 0.02
        with pytest.raises(ValueError, match='link'):
            plant.link_pose('nose')


# ------------------------------------------------------------------------------ physics


def test_velocity_motors_are_off_a_flexed_hip_falls():
    with ExoPlant(initial_positions={'left_hip_fe': 0.8}) as plant:
        for _ in range(300):
            plant.step([0.0] * 10)
        st = plant.state()
        i = ALL_JOINTS.index('left_hip_fe')
        assert st.q[i] < 0.8 - 0.05
        assert st.qdot[i] < -0.1


def test_without_friction_the_hip_swings_through_neutral(frictionless_config):
    with ExoPlant(actuator_config=frictionless_config,
                  initial_positions={'left_hip_fe': 0.5, 'left_knee_fe': 0.3}) as plant:
        i = ALL_JOINTS.index('left_hip_fe')
        seen = []
        for _ in range(600):
            plant.step([0.0] * 10)
            seen.append(plant.state().q[i])
        assert min(seen) < 0.0       # swung past the neutral angle
        assert max(seen[300:]) > 0.2  # and back: a pendulum, not a stop


@pytest.mark.parametrize('joint', ACTUATED_JOINTS)
def test_positive_torque_increases_the_anatomical_angle(joint):
    j = ALL_JOINTS.index(joint)
    final = {}
    for sign in (1.0, -1.0):
        with ExoPlant(gravity=0.0, initial_positions=mid_posture()) as plant:
            q0 = plant.state().q
            for _ in range(100):
                plant.step({joint: sign * 10.0})
            final[sign] = plant.state()
        other_leg = [i for i, n in enumerate(ALL_JOINTS) if n.split('_')[0] != joint.split('_')[0]]
        # the pelvis is fixed: the other leg does not move at all
        assert all(final[sign].q[i] == q0[i] for i in other_leg)
        assert all(final[sign].qdot[i] == 0.0 for i in other_leg)
    assert final[1.0].q[j] > q0[j] + 1e-3
    assert final[-1.0].q[j] < q0[j] - 1e-3
    assert final[1.0].qdot[j] > 0.0 > final[-1.0].qdot[j]


def test_saturation():
    with ExoPlant() as plant:
        cmd = [1000.0, -1000.0, 120.5, -50.0, 80.01, 0.0, 1e9, -119.0, 200.0, -1e6]
        applied = plant.step(cmd)
        assert applied == (120.0, -120.0, 120.0, -50.0, 80.0, 0.0, 120.0, -119.0, 120.0, -80.0)
        st = plant.state()
        effort, qdot = np.array(st.effort)[ACT], np.array(st.qdot)[ACT]
        # the effort differs from the saturated command only by the drive friction
        cfg = load_actuator_config()
        bound = np.array([cfg.drive(n).viscous * abs(v) + cfg.drive(n).coulomb
                          for n, v in zip(ACTUATED_JOINTS, qdot)])
        assert np.all(np.abs(effort - np.array(applied)) <= bound + 1e-9)
        applied = plant.step({'left_ankle_fe': -80.5, 'right_knee_fe': 119.0})
        assert applied == (0.0,) * 4 + (-80.0,) + (0.0,) * 3 + (119.0, 0.0)


def test_dict_and_sequence_commands_are_equivalent():
    with ExoPlant() as a, ExoPlant() as b:
        for k in range(100):
            ta = a.step({'left_knee_fe': 15.0, 'right_hip_aa': -5.0})
            tb = b.step([0.0, 0.0, 0.0, 15.0, 0.0, -5.0, 0.0, 0.0, 0.0, 0.0])
            assert ta == tb
        assert a.state() == b.state()


def test_viscous_friction_dissipates_energy(frictionless_config):
    """Energy 0.5 qdot.(M + diag(J_r)).qdot + springs (no gravity) after a torque pulse."""
    pulse = {'left_hip_fe': 60.0, 'left_knee_fe': 20.0, 'left_ankle_fe': 0.3,
             'right_hip_ei': 30.0, 'right_knee_fe': 20.0}
    energies = {}
    for name in frictionless_config['passive']:  # keep the ankle A/A springs, no damper
        frictionless_config['passive'][name]['stiffness'] = 30.0
    for label, cfg in (('friction', None), ('none', frictionless_config)):
        with ExoPlant(gravity=0.0, actuator_config=cfg, initial_positions=mid_posture()) as plant:
            limits = plant.joint_limits
            for _ in range(30):
                plant.step(pulse)
            e = [mechanical_energy(plant)]
            for k in range(500):
                plant.step([0.0] * 10)
                if k % 10 == 9:
                    e.append(mechanical_energy(plant))
                # no hard stop touched: only the drive model can take energy out
                for name, q in zip(ALL_JOINTS, plant.state().q):
                    assert limits[name][0] + 0.02 < q < limits[name][1] - 0.02, name
            energies[label] = np.array(e)
    damped, free = energies['friction'], energies['none']
    assert damped[0] > 0.01 and free[0] > 0.1
    assert damped[-1] < 0.01 * damped[0]
    assert np.all(np.diff(damped) <= 1e-12)                 # never gains energy
    assert np.all(np.abs(free / free[0] - 1.0) < 0.01)      # conserved without friction


def test_passive_ankle_spring_returns_towards_zero():
    with ExoPlant(initial_positions={'left_ankle_aa': 0.15, 'right_ankle_aa': -0.1}) as plant:
        li, ri = ALL_JOINTS.index('left_ankle_aa'), ALL_JOINTS.index('right_ankle_aa')
        assert plant.state().effort[li] == pytest.approx(-4.5)
        assert plant.state().effort[ri] == pytest.approx(3.0)
        plant.step([0.0] * 10)
        assert plant.state().qdot[li] < 0.0 < plant.state().qdot[ri]
        for _ in range(499):
            plant.step([0.0] * 10)
        st = plant.state()
        assert abs(st.q[li]) < 0.01 and abs(st.q[ri]) < 0.01
        # effort of the last step: -k q_k - c qdot_{k+1}, with q_k = q_{k+1} - dt qdot_{k+1}
        for i in (li, ri):
            q_k = st.q[i] - DT * st.qdot[i]
            assert st.effort[i] == pytest.approx(-30.0 * q_k - 1.0 * st.qdot[i], abs=1e-9)


def test_effort_is_command_net_of_friction():
    """Effort = sat(cmd) - f(qdot_{k+1}): the friction at the end-of-step velocity."""
    cfg = load_actuator_config()
    with ExoPlant(initial_positions=mid_posture()) as plant:
        for _ in range(30):
            plant.step({'left_knee_fe': 40.0, 'right_hip_fe': -70.0})
        applied = plant.step({'left_knee_fe': 40.0, 'right_hip_fe': -70.0})
        st = plant.state()
        for joint in ('left_knee_fe', 'right_hip_fe', 'left_ankle_fe', 'right_hip_aa'):
            i, d = ALL_JOINTS.index(joint), cfg.drive(joint)
            v = st.qdot[i]
            f = d.viscous * v + d.coulomb * math.tanh(v / d.coulomb_velocity)
            assert st.effort[i] == pytest.approx(applied[ACTUATED_JOINTS.index(joint)] - f,
                                                 abs=1e-6)
        assert st.qdot[ALL_JOINTS.index('left_knee_fe')] > 0.1  # a case where friction matters


def test_friction_is_stable_with_a_very_steep_coulomb_law(default_config):
    """Backward Euler: v_eps = 1e-5 rad/s (slope F_c/v_eps = 2e5 N m s/rad) does not chatter."""
    for name in default_config['drives']:
        default_config['drives'][name] = dict(default_config['drives'][name],
                                              coulomb_velocity=1e-5)
    with ExoPlant(actuator_config=default_config, initial_positions=mid_posture()) as plant:
        for k in range(1500):
            plant.step({'left_ankle_fe': 3.0 * math.sin(20.0 * k * DT)})
        st = plant.state()
        assert all(math.isfinite(x) for x in st.q + st.qdot + st.effort)
        i = ALL_JOINTS.index('left_ankle_fe')
        assert abs(st.qdot[i]) < 10.0
        cfg = load_actuator_config(default_config)
        for n in ACTUATED_JOINTS:  # friction never exceeds its physical bound b|v| + F_c
            j, d = ALL_JOINTS.index(n), cfg.drive(n)
            cmd = 3.0 * math.sin(20.0 * 1499 * DT) if n == 'left_ankle_fe' else 0.0
            assert abs(cmd - st.effort[j]) <= d.viscous * abs(st.qdot[j]) + d.coulomb + 1e-6


def test_constant_torque_reaches_the_friction_limited_speed():
    # hip E/I, no gravity: terminal speed where 20 = b v + F_c tanh(v / v_eps), b = 90, F_c = 2
    with ExoPlant(gravity=0.0) as plant:
        i = ALL_JOINTS.index('left_hip_ei')
        for _ in range(1500):
            plant.step({'left_hip_ei': 20.0})
        st = plant.state()
        assert st.qdot[i] == pytest.approx((20.0 - 2.0) / 90.0, abs=2e-3)
        assert abs(st.effort[i]) < 0.2  # the drive's torque is all spent in friction


def test_reflected_inertia_enters_the_dynamics_exactly(frictionless_config):
    """One step from rest without gravity: qddot = (M + diag(J_r))^-1 tau."""
    cfg = load_actuator_config(frictionless_config)
    j_r = np.zeros(12)
    for n in ACTUATED_JOINTS:
        j_r[ALL_JOINTS.index(n)] = cfg.drive(n).reflected_inertia
    tau = np.array([5.0, -3.0, 20.0, -10.0, 2.0, 0.0, -5.0, 3.0, -20.0, 10.0, -2.0, 0.0])
    with ExoPlant(gravity=0.0, actuator_config=frictionless_config,
                  initial_positions=mid_posture()) as plant:
        m = rigid_mass_matrix(plant)
        plant.step(tau[ACT])
        qdd = np.array(plant.state().qdot) / DT
    expected = np.linalg.solve(m + np.diag(j_r), tau)
    assert_allclose(qdd, expected, rtol=1e-9, atol=1e-9)
    without = np.linalg.solve(m, tau)
    assert np.all(np.abs(qdd[ACT] - without[ACT]) > 1e-3)  # and it matters


def test_reflected_inertia_on_a_hand_made_leg(tiny_urdf, frictionless_config):
    """Ankle F/E of the hand-made URDF, every other drive locked by a huge rotor inertia.

    Rigid inertia about the ankle axis: link Iyy 0.01 + m d^2 = 1.0 * 0.1^2, plus the foot's Iyy
    0.002 (its COM is on the axis): 0.022 kg m^2; with J_r = 80^2 * 5e-6 = 0.032: 0.054.
    """
    cfg = frictionless_config
    for n in ACTUATED_JOINTS:
        if n != 'left_ankle_fe':
            cfg['drives'][n] = dict(cfg['drives'][n], gear_ratio=1000.0, rotor_inertia=1.0)
    with ExoPlant(gravity=0.0, actuator_config=cfg, urdf_text=tiny_urdf()) as plant:
        i = ALL_JOINTS.index('left_ankle_fe')
        assert plant.effective_inertia('left_ankle_fe') == pytest.approx(0.054, rel=1e-6)
        plant.step({'left_ankle_fe': 1.0})
        assert plant.state().qdot[i] / DT == pytest.approx(1.0 / 0.054, rel=1e-4)


def test_effective_inertia_includes_reflected_inertia():
    cfg = load_actuator_config()
    with ExoPlant(initial_positions=mid_posture()) as plant:
        m = rigid_mass_matrix(plant)
        full = plant.mass_matrix()
        assert_allclose(full, full.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(full) > 0.0)
        for i, name in enumerate(ALL_JOINTS):
            j_r = cfg.drive(name).reflected_inertia if name in ACTUATED_JOINTS else 0.0
            value = plant.effective_inertia(name)
            assert value > 0.0
            assert value == pytest.approx(m[i, i] + j_r, rel=1e-12)
        assert plant.effective_inertia('left_hip_fe') - m[2, 2] == pytest.approx(0.6)
        assert plant.effective_inertia('left_ankle_aa') == pytest.approx(m[5, 5])
        with pytest.raises(ValueError, match='joint'):
            plant.effective_inertia('left_elbow')


def test_determinism_bit_identical_over_2000_steps():
    rng = np.random.default_rng(7)
    torques = rng.uniform(-60.0, 60.0, size=(2000, 10))
    init = {'left_hip_fe': 0.2, 'right_knee_fe': 0.4, 'left_ankle_aa': 0.05}
    with ExoPlant(initial_positions=init) as a, ExoPlant(initial_positions=init) as b, \
            ExoPlant(initial_positions=init) as c:
        for k in range(2000):
            ra = a.step(torques[k])
            rb = b.step(torques[k])
            assert ra == rb
            assert a.state() == b.state()
            c.step(torques[k] + (0.01 if k == 1000 else 0.0))
        assert c.state() != a.state()  # the comparison can see a difference


def test_joint_order_of_the_urdf_does_not_matter(tiny_urdf):
    rng = np.random.default_rng(3)
    torques = rng.uniform(-5.0, 5.0, size=(300, 10))
    init = {'left_hip_fe': 0.3, 'right_knee_fe': 0.2, 'right_ankle_aa': 0.1}
    with ExoPlant(urdf_text=tiny_urdf(sides=('left', 'right')), initial_positions=init) as a, \
            ExoPlant(urdf_text=tiny_urdf(sides=('right', 'left')), initial_positions=init) as b:
        assert a._to_dof is None and b._to_dof is not None  # the permuted path is exercised
        assert_allclose(b.mass_matrix(), a.mass_matrix(), atol=1e-12)
        for k in range(300):
            a.step(torques[k])
            b.step(torques[k])
        assert_allclose(b.state().q, a.state().q, atol=1e-9)
        assert_allclose(b.state().effort, a.state().effort, atol=1e-6)


def test_pd_holds_the_neutral_pose():
    """A plain PD (not the paper's laws) brings the legs from an offset back to neutral."""
    kp = np.array([1500.0, 300.0, 1500.0, 600.0, 200.0] * 2)
    kd = np.array([100.0, 20.0, 100.0, 40.0, 5.0] * 2)
    init = {'left_hip_aa': 0.1, 'left_hip_fe': 0.3, 'left_knee_fe': 0.4, 'left_ankle_fe': -0.2,
            'right_hip_ei': 0.2, 'right_hip_fe': -0.1, 'right_knee_fe': 0.2,
            'right_ankle_fe': 0.15}
    with ExoPlant(initial_positions=init) as plant:
        for _ in range(2000):
            st = plant.state()
            q, qd = np.array(st.q)[ACT], np.array(st.qdot)[ACT]
            applied = plant.step(-kp * q - kd * qd)
        st = plant.state()
        assert np.all(np.abs(np.array(st.q)[ACT]) < 0.03)
        # small residual creep where the PD torque is below the Coulomb level (tanh model)
        assert np.all(np.abs(st.qdot) < 0.02)
        assert np.all(np.abs(applied) < np.array(plant.torque_limits))


# ------------------------------------------------------------------------------ bad input


def test_prepare_ahead_of_the_torques_changes_nothing_bit_for_bit():
    from exo_description.scenario import load_scenario
    rng = np.random.default_rng(11)
    torques = rng.uniform(-40.0, 40.0, size=(600, 10))
    config = load_scenario('rehab').actuators_path  # friction: several Newton iterations
    init = {'left_hip_fe': 0.2, 'right_knee_fe': 0.4}
    with ExoPlant(actuator_config=config, initial_positions=init) as lazy, \
            ExoPlant(actuator_config=config, initial_positions=init) as ahead:
        for k in range(600):
            if k % 3:
                ahead.prepare()  # what the simulator node does while the controllers compute
            if k % 5 == 0:
                ahead.prepare()  # twice: harmless
            assert ahead.step(torques[k]) == lazy.step(torques[k])
            assert ahead.state() == lazy.state()
        ahead.prepare()
        with pytest.raises(ValueError):
            ahead.step([float('nan')] * 10)  # refused: the prepared terms stay valid
        assert ahead.step(torques[0]) == lazy.step(torques[0])
        assert ahead.state() == lazy.state()
    with pytest.raises(RuntimeError, match='closed'):
        ahead.prepare()


@pytest.mark.parametrize('torques, words', [
    ([float('nan')] + [0.0] * 9, ['torques', 'non-finite', 'left_hip_aa']),
    ([0.0] * 9 + [float('inf')], ['torques', 'right_ankle_fe']),
    ([0.0] * 9, ['torques', '10 values']),
    ([[0.0] * 10], ['torques', '10 values']),
    ({'left_toe': 1.0}, ['torques', 'left_toe']),
    ({'left_ankle_aa': 1.0}, ['torques', 'passive', 'left_ankle_aa']),
    ({'left_knee_fe': float('nan')}, ['torques', 'left_knee_fe']),
    ({'left_knee_fe': '3'}, ['torques', 'left_knee_fe']),
    ('0000000000', ['torques']),
    (['a'] * 10, ['torques']),
])
def test_bad_torques_raise_and_leave_the_plant_unchanged(torques, words):
    with ExoPlant() as plant:
        plant.step([1.0] * 10)
        before = plant.state()
        with pytest.raises(ValueError) as info:
            plant.step(torques)
        for word in words:
            assert word in str(info.value)
        assert plant.step_count == 1 and plant.state() == before


@pytest.mark.parametrize('kwargs, words', [
    ({'dt': -1e-3}, ['dt', '> 0']),
    ({'dt': 0.0}, ['dt']),
    ({'dt': float('nan')}, ['dt']),
    ({'dt': 0.1}, ['dt', 'at most']),
    ({'dt': True}, ['dt']),
    ({'gravity': -9.81}, ['gravity']),
    ({'body_mass': -75.0}, ['body_mass']),
    ({'body_height': 'tall'}, ['body_height']),
    ({'initial_positions': {'left_elbow': 0.1}}, ['initial_positions', 'left_elbow']),
    ({'initial_positions': {'left_hip_fe': float('nan')}}, ['initial_positions', 'left_hip_fe']),
    ({'initial_positions': {'left_knee_fe': -0.5}}, ['initial_positions', 'left_knee_fe',
                                                     'limits']),
    ({'initial_positions': [0.0] * 12}, ['initial_positions', 'mapping']),
    ({'initial_velocities': {'left_toe': 1.0}}, ['initial_velocities', 'left_toe']),
    ({'initial_velocities': {'left_knee_fe': float('inf')}},
     ['initial_velocities', 'left_knee_fe', 'velocity']),
    ({'actuator_config': {'drives': {}}}, ['actuator_config']),
    ({'urdf_text': ''}, ['urdf_text']),
    ({'urdf_text': '<robot name="x"><link name="pelvis"/></robot>'},
     ['urdf_text', 'missing joint']),
    ({'urdf_text': 'not xml at all'}, ['urdf_text']),
])
def test_bad_constructor_arguments_raise_naming_the_input(kwargs, words):
    with pytest.raises(ValueError) as info:
        ExoPlant(**kwargs)
    message = str(info.value)
    assert '\n' not in message
    for word in words:
        assert word in message


def test_urdf_structure_is_checked(tiny_urdf):
    with pytest.raises(ValueError, match='unexpected movable joint.*tool_joint'):
        ExoPlant(urdf_text=tiny_urdf(extra_joint=True))
    with pytest.raises(ValueError, match='missing joint.*right_ankle_aa'):
        ExoPlant(urdf_text=tiny_urdf(drop='right_ankle_aa'))


def test_constructor_is_keyword_only():
    with pytest.raises(TypeError):
        ExoPlant(75.0)  # noqa: the positional form is not allowed
