"""Stick-slip friction: the Stribeck level, the per-step solve, and the plant that sticks."""

import numpy as np
import numpy.testing as npt
import pytest

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_description.scenario import load_scenario
from exo_sim import friction
from exo_sim.friction import solve_stick_slip, stribeck_level
from exo_sim.plant import ExoPlant

DT = 1e-3


def test_the_stribeck_level():
    # F(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2): F_s at rest, F_c fast, symmetric
    npt.assert_allclose(stribeck_level([0.0, 0.1, -0.1, 10.0], 10.0, 4.0, 0.1),
                        [10.0, 4.0 + 6.0 * np.exp(-1.0), 4.0 + 6.0 * np.exp(-1.0), 4.0],
                        rtol=1e-15)


def kkt_holds(h, r, v0, idx, level, sol, tol=1e-9):
    """The step's conditions: the equation, and friction within/at its level by velocity."""
    full = np.zeros(len(r))
    full[idx] = sol.lam
    npt.assert_allclose(h @ sol.x + full, r, atol=tol)
    v = v0[idx] + DT * sol.x[idx]
    for i in range(len(idx)):
        if sol.stuck[i]:
            assert abs(v[i]) < 1e-12 and abs(sol.lam[i]) <= level[i] + tol
        else:
            assert abs(abs(sol.lam[i]) - level[i]) < tol
            assert v[i] == 0.0 or np.sign(sol.lam[i]) == np.sign(v[i]) or level[i] == 0.0


def random_problem(rng, n=6):
    a = rng.normal(size=(n, n))
    h = a @ a.T + n * np.eye(n) * 0.5
    v0 = rng.normal(scale=0.05, size=n) * (rng.random(n) < 0.6)
    r = rng.normal(scale=30.0, size=n)
    idx = np.arange(n - 1)            # the last joint: no stick-slip (a passive one)
    level = rng.uniform(0.0, 15.0, size=idx.size)
    return h, r, v0, idx, level


def test_the_solve_meets_its_conditions_on_random_steps():
    rng = np.random.default_rng(3)
    for _ in range(300):
        h, r, v0, idx, level = random_problem(rng)
        sol = solve_stick_slip(h, r, v0, DT, idx, level)
        kkt_holds(h, r, v0, idx, level, sol)


def test_a_warm_start_and_the_fallback_give_the_same_step(monkeypatch):
    rng = np.random.default_rng(4)
    for _ in range(50):
        h, r, v0, idx, level = random_problem(rng)
        cold = solve_stick_slip(h, r, v0, DT, idx, level)
        warm = solve_stick_slip(h, r, v0, DT, idx, level, cold.stuck, cold.sign)
        assert warm.iterations == 1
        npt.assert_allclose(warm.x, cold.x, atol=1e-9)
    # projected Gauss-Seidel alone (no active-set iteration) solves the same problems
    monkeypatch.setattr(friction, 'ACTIVE_SET_ITERATIONS', 0)
    rng = np.random.default_rng(4)
    for _ in range(20):
        h, r, v0, idx, level = random_problem(rng)
        pgs = solve_stick_slip(h, r, v0, DT, idx, level)
        assert pgs.iterations >= 1
        kkt_holds(h, r, v0, idx, level, pgs, tol=1e-6)


def test_one_joint_by_hand():
    """J x + lam = u on one joint at rest: it holds below F_s and accelerates by (u - F) above."""
    h = np.array([[2.0]])
    for u, x, lam, stuck in ((5.0, 0.0, 5.0, True), (-9.9, 0.0, -9.9, True),
                             (14.0, 2.0, 10.0, False), (-12.0, -1.0, -10.0, False)):
        sol = solve_stick_slip(h, np.array([u]), np.array([0.0]), DT, [0], np.array([10.0]))
        assert (sol.x[0], sol.lam[0], bool(sol.stuck[0])) == pytest.approx((x, lam, stuck))
    # moving at 0.01 rad/s against -5 N m and 10 N m of friction: (-5 - 10) / 2 = -7.5 rad/s^2
    # leaves 0.0025 rad/s after the step: it keeps sliding
    sol = solve_stick_slip(h, np.array([-5.0]), np.array([0.01]), DT, [0], np.array([10.0]))
    assert not sol.stuck[0] and sol.x[0] == pytest.approx(-7.5) and sol.lam[0] == 10.0
    # at 0.005 rad/s it would reverse within the step: it stops (x = -v0/dt), held by
    # lam = u - J x = -5 + 2 * 5 = 5 N m, within the 10 N m it can hold
    sol = solve_stick_slip(h, np.array([-5.0]), np.array([0.005]), DT, [0], np.array([10.0]))
    assert sol.stuck[0] and sol.x[0] == pytest.approx(-5.0)
    assert sol.lam[0] == pytest.approx(5.0)


def _plant(stick_slip=True, **kw):
    scenario = load_scenario('rehab_device')
    from exo_sim.device import load_device_config, stick_slip_arrays
    arrays = stick_slip_arrays(load_device_config(scenario.device_path)) if stick_slip else None
    return ExoPlant(gravity=0.0, actuator_config=scenario.actuators_path, stick_slip=arrays,
                    initial_positions={'left_knee_fe': 0.5}, **kw)


def _hold(plant, load, steps=2000):
    tau = [0.0] * 10
    tau[ACTUATED_JOINTS.index('left_knee_fe')] = load
    q0 = plant.state().q[ALL_JOINTS.index('left_knee_fe')]
    for _ in range(steps):
        plant.step(tau)
    return plant.state().q[ALL_JOINTS.index('left_knee_fe')] - q0


def test_a_joint_below_breakaway_sticks_and_above_it_slips():
    """The knee (breakaway 10.8 N m) under a constant torque, no gravity, 2 s."""
    with _plant() as plant:
        assert _hold(plant, 10.0) == 0.0            # below breakaway: it does not move at all
        assert 'left_knee_fe' in plant.stuck_joints
    with _plant() as plant:
        moved = _hold(plant, 11.5, steps=300)       # above: it breaks away and slides
        assert moved > 0.01
        assert 'left_knee_fe' not in plant.stuck_joints
    with _plant() as plant:
        assert _hold(plant, -10.0) == 0.0


def test_the_smooth_tanh_law_creeps_where_stick_slip_holds():
    """rehab's tanh Coulomb term (2 N m, v_eps 0.02 rad/s) under 1 N m: it creeps."""
    with _plant(stick_slip=False) as plant:
        creep = _hold(plant, 1.0)
    # v_eps atanh(load / F_c) = 0.02 atanh(0.5) = 0.011 rad/s, less the viscous share, for 2 s
    assert 0.015 < creep < 0.023
    with _plant() as plant:
        assert _hold(plant, 1.0) == 0.0


def test_effort_is_the_drive_torque_net_of_the_holding_friction():
    with _plant() as plant:
        _hold(plant, 7.0, steps=10)
        knee = ALL_JOINTS.index('left_knee_fe')
        assert plant.state().effort[knee] == pytest.approx(0.0, abs=1e-9)


def test_bad_stick_slip_arrays():
    for bad in (([1.0] * 10, [2.0] * 10, [0.1] * 10), ([1.0] * 9, [0.5] * 9, [0.1] * 9),
                ([1.0] * 10, [0.5] * 10, [0.0] * 10), 'abc'):
        with pytest.raises(ValueError, match='^stick_slip: expected'):
            ExoPlant(stick_slip=bad)
