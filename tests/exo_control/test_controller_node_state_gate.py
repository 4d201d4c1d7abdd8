"""The controller process's StateGate as built from the model (exo_control.controller_node)."""

import math

import pytest

from exo_control.controller_node import state_gate
from exo_description.model import load_joint_limits

KNEE = 'left_knee_fe'


def test_gate_bounds_are_the_joint_range_with_margin_and_the_speed_limit_times_factor():
    lim = load_joint_limits().get(KNEE)
    gate = state_gate([KNEE], mode='lockstep', margin=0.1, speed_factor=2.0, max_skip=0.05)
    b = gate.bounds[KNEE]
    assert b.lower == pytest.approx(lim.lower - 0.1) and b.upper == pytest.approx(lim.upper + 0.1)
    assert b.speed == pytest.approx(2.0 * lim.velocity)
    assert list(gate.bounds) == [KNEE]


def test_lockstep_takes_only_the_next_step_realtime_skips_up_to_max_skip():
    lock = state_gate([KNEE], mode='lockstep', margin=0.1, speed_factor=2.0, max_skip=0.05)
    real = state_gate([KNEE], mode='realtime', margin=0.1, speed_factor=2.0, max_skip=0.05)
    assert lock.lockstep and lock.max_skip_ns == 1_000_000
    assert not real.lockstep and real.max_skip_ns == 50_000_000
    tiny = state_gate([KNEE], mode='realtime', margin=0.1, speed_factor=2.0, max_skip=0.0)
    assert tiny.max_skip_ns == 1_000_000          # never below one step


def test_a_state_of_the_plant_inside_its_hard_stops_is_accepted():
    lim = load_joint_limits().get(KNEE)
    gate = state_gate([KNEE], mode='lockstep', margin=0.1, speed_factor=2.0, max_skip=0.05)
    assert gate.check(0, (KNEE,), (lim.upper,), (lim.velocity,)) is None
    refusal = gate.check(1_000_000, (KNEE,), (lim.upper + 0.2,), (0.0,))
    assert refusal.kind == 'value' and refusal.cause == f'{KNEE} q finite'
    refusal = gate.check(1_000_000, (KNEE,), (0.0,), (math.inf,))
    assert refusal.cause == f'{KNEE} qdot non-finite'
