"""exo_control.guard.InputGuard: every decision path, hand-made inputs, no ROS."""

import math

import pytest

from exo_control.guard import InputGuard, Step, Wait, Zero

MS = 1_000_000
AGE = 50 * MS          # max_state_age 0.05 s
GRACE = 50 * MS        # reference_grace 0.05 s
REF = (0.1, 0.2, 0.3)  # (q_d, qdot_d, qddot_d)
T = 2_000 * MS         # a stamp: 2 s
COVERED = T + 20 * MS  # the received chunks cover up to here


@pytest.fixture
def guard():
    return InputGuard(AGE, GRACE)


def good(guard, stamp=T, now=None):
    return guard.check(stamp, 0.05, -0.5, REF, COVERED, stamp if now is None else now)


def test_good_inputs_step_the_law(guard):
    d = good(guard, now=T + AGE)            # exactly max_state_age old: still fresh
    assert d == Step(0.1, 0.2, 0.3, 0.05, -0.5, None)
    assert type(d) is Step and d.recovered_from is None and guard.fault is None


def test_no_reference_yet_waits_and_announces_once(guard):
    first = guard.check(T, 0.05, -0.5, None, None, T)
    assert first == Wait(first=True, grace=False)
    # later waits (also with missing position/velocity: the reference is checked first)
    assert guard.check(T + MS, None, None, None, None, T + MS) == Wait(first=False, grace=False)
    assert guard.fault is None
    assert type(good(guard)) is Step


def test_missing_position_or_velocity_is_zero(guard):
    for q, qdot in ((None, 0.0), (0.0, None), (None, None)):
        d = guard.check(T, q, qdot, None, COVERED, T)
        assert type(d) is Zero
        assert d.reason == '/joint_states lacks position or velocity for this joint'
    assert guard.fault == '/joint_states lacks position or velocity for this joint'


def test_just_past_the_reference_waits_for_the_next_chunk(guard):
    assert guard.check(COVERED, 0.0, 0.0, None, COVERED, COVERED) == Wait(False, True)
    last = COVERED + GRACE - 1
    assert guard.check(last, 0.0, 0.0, None, COVERED, last) == Wait(False, True)
    assert guard.fault is None


def test_reference_run_out_beyond_the_grace_is_zero(guard):
    stamp = COVERED + GRACE
    d = guard.check(stamp, 0.0, 0.0, None, COVERED, stamp)
    assert d == Zero(f'the reference has run out (no point at t={stamp / 1e9:.3f} s)', True)
    assert d.reason == 'the reference has run out (no point at t=2.070 s)'


def test_stamp_before_the_reference_is_zero(guard):
    """No point for a stamp the chunks do not cover and that is not just past their end."""
    d = guard.check(T - 500 * MS, 0.0, 0.0, None, COVERED, T)
    assert type(d) is Zero and d.reason.startswith('the reference has run out (no point at t=1.500')


@pytest.mark.parametrize('where', range(5))
@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_nan_or_inf_in_any_input_is_zero(guard, where, bad):
    values = [0.05, -0.5, *REF]
    values[where] = bad
    d = guard.check(T, values[0], values[1], tuple(values[2:]), COVERED, T)
    assert d == Zero('NaN/inf in the inputs', True)


def test_stale_state_is_zero(guard):
    d = good(guard, now=T + AGE + 1)
    assert type(d) is Zero and d.reason == 'stale state (50.0 ms old)' and d.new
    d = good(guard, now=T + 123_456_789)
    assert d.reason == 'stale state (123.5 ms old)' and not d.new   # same kind: not new


def test_the_checks_run_in_the_nodes_order(guard):
    """NaN is reported before staleness; a missing velocity before a missing reference point."""
    assert guard.check(T, math.nan, 0.0, REF, COVERED, T + 10 * AGE).reason == \
        'NaN/inf in the inputs'
    assert guard.check(T + 10 * GRACE, 0.0, None, None, COVERED, T).reason == \
        '/joint_states lacks position or velocity for this joint'


def test_a_repeated_reason_is_not_new(guard):
    assert guard.check(T, math.nan, 0.0, REF, COVERED, T).new is True
    assert guard.check(T + MS, math.nan, 0.0, REF, COVERED, T + MS).new is False
    assert good(guard, now=T + 10 * AGE).new is True      # another reason
    assert guard.check(T, math.nan, 0.0, REF, COVERED, T).new is True


def test_recovery_resets_the_law_once(guard):
    good(guard)
    guard.check(T + MS, math.inf, 0.0, REF, COVERED, T + MS)
    d = good(guard, stamp=T + 2 * MS)
    assert type(d) is Step and d.recovered_from == 'NaN/inf in the inputs'
    assert guard.fault is None
    assert good(guard, stamp=T + 3 * MS).recovered_from is None


def test_waiting_keeps_the_fault(guard):
    """A grace wait is not good input: the fault stays until a step, which then resets."""
    guard.check(T, math.nan, 0.0, REF, COVERED, T)
    assert guard.check(COVERED, 0.0, 0.0, None, COVERED, COVERED) == Wait(False, True)
    assert guard.fault == 'NaN/inf in the inputs'
    assert good(guard).recovered_from == 'NaN/inf in the inputs'


def test_after_a_zero_a_new_same_reason_after_recovery_is_new_again(guard):
    assert guard.check(T, None, 0.0, None, COVERED, T).new
    good(guard)
    assert guard.check(T, None, 0.0, None, COVERED, T).new


def test_parameters_are_integers():
    g = InputGuard(0.05 * 1e9, 1.5e7)
    assert (g.max_state_age_ns, g.reference_grace_ns) == (50_000_000, 15_000_000)
    assert g.fault is None


# ---------------------------------------------------------------------------- StateGate
def _gate(max_skip=1_000_000):
    from exo_control.guard import Bounds, StateGate
    return StateGate({'j': Bounds(-1.0, 2.0, 10.0)}, step_ns=1_000_000, max_skip_ns=max_skip)


def _sample(gate, stamp_ms, q=0.5, qdot=0.0, names=('x', 'j')):
    return gate.check(stamp_ms * 1_000_000, names, (0.0, q), (0.0, qdot))


def test_state_gate_lockstep_accepts_only_the_next_step():
    gate = _gate()
    assert _sample(gate, 0) is None and gate.last_ns == 0
    assert _sample(gate, 1) is None
    dup = _sample(gate, 1)
    assert dup.kind == 'stamp' and 'duplicate stamp t=0.001 s' in dup.reason
    back = _sample(gate, 0)
    assert 'goes back from t=0.001 s' in back.reason
    ahead = _sample(gate, 100_001)
    assert 'is not the next step t=0.002 s' in ahead.reason
    skip = _sample(gate, 3)                     # a skipped step is refused in lockstep
    assert skip is not None and gate.last_ns == 1_000_000
    assert _sample(gate, 2) is None
    assert gate.refused == {'stamp': 4, 'value': 0}


def test_state_gate_realtime_skips_and_resynchronises_only_on_a_stream():
    gate = _gate(max_skip=50_000_000)
    assert _sample(gate, 0) is None
    assert _sample(gate, 30) is None            # a skip within 50 ms
    forged = _sample(gate, 100_000_000)         # one far-future sample: never followed
    assert 'jumps 99999.970 s ahead' in forged.reason
    assert _sample(gate, 31) is None            # the real stream goes on
    # the process was stopped for 2 s: the stream is accepted after 3 consecutive samples
    assert _sample(gate, 2031) is not None
    assert _sample(gate, 2035) is not None
    assert _sample(gate, 2036) is None and gate.last_ns == 2_036_000_000
    assert _sample(gate, 2037) is None


def test_state_gate_refuses_impossible_values_and_missing_joints():
    gate = _gate()
    assert _sample(gate, 0, q=1e3).kind == 'value'
    assert 'j: q = 1000.0 rad is impossible' in _sample(gate, 0, q=1e3).reason
    assert 'q = nan' in _sample(gate, 0, q=float('nan')).reason
    assert 'qdot = 11.0 rad/s is beyond' in _sample(gate, 0, qdot=11.0).reason
    assert 'qdot = inf' in _sample(gate, 0, qdot=float('inf')).reason
    assert _sample(gate, 0, names=('x', 'y')).reason == 'no joint j'
    assert gate.check(0, ('j',), (), ()).reason == 'no position or velocity for j'
    assert gate.last_ns is None                 # nothing was accepted
    assert _sample(gate, 0, q=2.0, qdot=-10.0) is None   # the bounds themselves are fine


def test_state_gate_bad_arguments():
    from exo_control.guard import StateGate
    with pytest.raises(ValueError, match='max_skip_ns'):
        StateGate({}, step_ns=1_000_000, max_skip_ns=10)
