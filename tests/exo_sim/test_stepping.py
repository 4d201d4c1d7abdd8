"""The simulator's steppers (exo_sim.stepping): plain Python, a fake plant, hand-made times."""

import math

import pytest

from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
from exo_sim.noise import MeasurementNoise
from exo_sim.plant import PlantState
from exo_sim.stepping import (Advanced, BudgetFigures, CpuBudget, JitterStats, LockstepStepper,
                              Offer, RealtimeStepper, SlowStep, Stall)

STEP = 1_000_000
A, B = 'left_knee_fe', 'right_hip_fe'


class FakePlant:
    """Records the torques of every step; its state is the step count on every joint."""

    def __init__(self):
        self.steps = []

    def step(self, torques):
        self.steps.append(list(torques))

    def state(self):
        n = float(len(self.steps))
        return PlantState(q=(n,) * 12, qdot=(-n,) * 12, effort=(0.5,) * 12)


def tau(taus, joint):
    return taus[ACTUATED_JOINTS.index(joint)]


# ---------------------------------------------------------------------------- lockstep
def lockstep(expected=(A, B), total_steps=0, **kw):
    st = LockstepStepper(expected, total_steps=total_steps, step_timeout=1.0,
                         stall_limit=10.0, **kw)
    plant = FakePlant()
    st.start(plant, now=100.0)
    return st, plant


def test_lockstep_waits_for_every_expected_joint():
    st, plant = lockstep()
    st.cover(10 * STEP)
    assert st.offer(A, 0, 3.0) is Offer.ACCEPTED
    assert not st.ready() and st.advance(100.1) is None and plant.steps == []
    assert st.missing() == (B,)
    assert st.offer(B, 0, -2.0) is Offer.ACCEPTED
    assert st.ready()
    assert st.advance(100.2) == Advanced(step=0, after_wait=False, last=False)
    assert st.k == 1 and st.stamp_ns == STEP and st.commands == {}
    # torques in ACTUATED_JOINTS order, the joints nobody commands get zero
    (taus,) = plant.steps
    assert len(taus) == 10 and tau(taus, A) == 3.0 and tau(taus, B) == -2.0
    assert sum(abs(t) for t in taus) == 5.0
    # step 1 needs both commands again
    assert st.missing() == (A, B) and not st.ready()


def test_lockstep_ignores_commands_before_start_and_from_unexpected_joints():
    st = LockstepStepper((A,))
    assert st.offer(A, 0, 1.0) is Offer.IGNORED and st.commands == {}
    st.start(FakePlant(), 0.0)
    assert st.offer(B, 0, 1.0) is Offer.IGNORED and st.commands == {}
    assert st.offer(A, 0, 1.0) is Offer.ACCEPTED


def test_lockstep_ignores_commands_for_a_past_or_future_step():
    st, plant = lockstep(expected=(A,))
    st.cover(10 * STEP)
    st.offer(A, 0, 1.0)
    st.advance(0.0)
    assert st.k == 1
    assert st.offer(A, 0, 9.0) is Offer.WRONG_STEP          # past
    assert st.offer(A, 2 * STEP, 9.0) is Offer.WRONG_STEP   # future
    assert st.commands == {} and not st.ready()
    assert st.offer(A, STEP, 4.0) is Offer.ACCEPTED
    st.advance(0.0)
    assert [tau(t, A) for t in plant.steps] == [1.0, 4.0]


def test_lockstep_non_finite_command_is_zero_torque():
    st, plant = lockstep(expected=(A,))
    st.cover(10 * STEP)
    assert st.offer(A, 0, math.nan) is Offer.NON_FINITE
    st.advance(0.0)
    assert tau(plant.steps[0], A) == 0.0
    assert st.offer(A, STEP, math.inf) is Offer.NON_FINITE


def test_lockstep_advances_only_when_the_reference_covers_the_next_step():
    st, plant = lockstep(expected=(A,))
    st.offer(A, 0, 1.0)
    assert not st.ready()                    # no reference yet
    st.cover(STEP)                           # covers step 0 only: [0, 1 ms)
    assert not st.ready() and st.advance(0.0) is None
    st.cover(2 * STEP)                       # covers step 1
    st.cover(STEP)                           # an older chunk never shrinks the coverage
    assert st.covered_ns == 2 * STEP and st.ready()
    st.advance(0.0)
    st.offer(A, STEP, 1.0)
    assert not st.ready()                    # step 2 is not covered
    st.cover(3 * STEP)
    assert st.advance(0.0).step == 1 and len(plant.steps) == 2


def test_lockstep_last_step_needs_no_reference_and_finishes():
    st, plant = lockstep(expected=(A,), total_steps=2)
    st.cover(2 * STEP)
    st.offer(A, 0, 1.0)
    assert st.advance(0.0) == Advanced(0, False, False)
    st.offer(A, STEP, 1.0)                   # step 1 is the last: step 2 need not be covered
    assert st.advance(0.0) == Advanced(1, False, True)
    assert st.finished and st.k == 2
    st.offer(A, 2 * STEP, 1.0)
    assert not st.ready() and st.advance(0.0) is None and len(plant.steps) == 2
    assert st.check(1e6) == []               # a finished run has no slow steps


def test_lockstep_reports_missing_joints_after_step_timeout_once():
    st, _ = lockstep()
    st.cover(10 * STEP)
    st.offer(B, 0, 1.0)
    assert st.check(100.9) == []
    (event,) = st.check(101.5)
    assert event == SlowStep(step=0, waited=1.5, missing=(A,), slow_steps=1)
    assert st.check(102.0) == []             # once per step
    st.offer(A, 0, 1.0)
    assert st.advance(102.5) == Advanced(step=0, after_wait=True, last=False)
    # the next step's wait starts at the advance
    assert st.check(103.4) == []
    (event,) = st.check(103.6)
    assert event.step == 1 and event.missing == (A, B) and event.slow_steps == 2
    assert st.slow_steps == 2


def test_lockstep_slow_step_waiting_for_the_reference_has_no_missing_joints():
    st, _ = lockstep(expected=(A,))
    st.offer(A, 0, 1.0)
    (event,) = st.check(102.0)
    assert event.missing == ()


def test_lockstep_stalls_after_stall_limit():
    st, plant = lockstep()
    st.cover(10 * STEP)
    st.offer(A, 0, 1.0)
    assert [type(e) for e in st.check(101.5)] == [SlowStep]
    assert st.check(109.9) == []
    (event,) = st.check(110.5)
    assert event == Stall(step=0, waited=10.5, missing=(B,))
    assert st.finished
    st.offer(B, 0, 1.0)
    assert st.advance(111.0) is None and plant.steps == []
    assert st.check(120.0) == []


def test_lockstep_slow_and_stall_in_one_check():
    st, _ = lockstep()
    events = st.check(111.0)
    assert [type(e) for e in events] == [SlowStep, Stall]
    assert events[0].missing == events[1].missing == (A, B)


def test_lockstep_observation_carries_the_stamp_and_the_noise():
    noise = MeasurementNoise(ALL_JOINTS, ACTUATED_JOINTS, q_std=0.01, qdot_std=0.1, seed=3)
    st = LockstepStepper((A,), noise)
    st.start(FakePlant(), 0.0)
    st.cover(10 * STEP)
    st.offer(A, 0, 0.0)
    st.advance(0.0)
    obs = st.observe()
    want_q, want_v = MeasurementNoise(ALL_JOINTS, ACTUATED_JOINTS, q_std=0.01, qdot_std=0.1,
                                      seed=3).apply((1.0,) * 12, (-1.0,) * 12)
    assert obs.stamp_ns == STEP and obs.q == want_q and obs.qdot == want_v
    assert obs.effort == (0.5,) * 12
    # without noise the plant's state passes through
    st2, _ = lockstep(expected=(A,))
    assert st2.observe().q == (0.0,) * 12


def test_lockstep_bad_arguments():
    with pytest.raises(ValueError):
        LockstepStepper(())
    with pytest.raises(ValueError):
        LockstepStepper(('no_such_joint',))
    with pytest.raises(ValueError):
        LockstepStepper((A,), total_steps=-1)


def test_lockstep_with_the_real_plant_equals_stepping_the_plant():
    from exo_sim.plant import ExoPlant
    with ExoPlant(initial_positions={A: 0.3}) as stepped, \
            ExoPlant(initial_positions={A: 0.3}) as direct:
        st = LockstepStepper(ACTUATED_JOINTS, total_steps=5)
        st.start(stepped, 0.0)
        st.cover(100 * STEP)
        for k in range(5):
            for i, j in enumerate(ACTUATED_JOINTS):
                st.offer(j, k * STEP, 0.5 * i - 2.0)
            assert st.advance(0.0).step == k
            direct.step([0.5 * i - 2.0 for i in range(10)])
        assert st.finished
        assert stepped.state() == direct.state()


# ---------------------------------------------------------------------------- realtime
DT = 1e-3


def realtime(expected=(A, B), timeout_ns=20 * STEP, total_steps=0, t0=50.0):
    st = RealtimeStepper(expected, command_timeout_ns=timeout_ns, total_steps=total_steps)
    plant = FakePlant()
    st.start(plant, t0)
    return st, plant


def run_on_time(st, n):
    """Step ``n`` times exactly at the deadlines; the status flags."""
    return [st.step(st.deadline()) for _ in range(n)]


def test_realtime_schedule():
    st, plant = realtime(t0=50.0)
    assert st.deadline() == 50.0
    run_on_time(st, 3)
    assert st.k == st.steps == 3 and len(plant.steps) == 3
    assert st.deadline() == pytest.approx(50.003, abs=1e-12)
    assert st.stamp_ns == 3 * STEP and st.sim_time_s == 0.003


def test_realtime_holds_the_newest_command_per_joint():
    st, plant = realtime()
    st.command(A, 0, 7.0)
    run_on_time(st, 5)
    assert [tau(t, A) for t in plant.steps] == [7.0] * 5
    st.command(A, 5 * STEP, 8.0)
    st.command(A, 3 * STEP, 9.0)             # older than the held one: not taken
    st.step(st.deadline())
    assert tau(plant.steps[-1], A) == 8.0
    st.command(A, 5 * STEP, 10.0)            # same stamp: the later one wins
    st.step(st.deadline())
    assert tau(plant.steps[-1], A) == 10.0
    assert st.latest[A] == (10.0, 5 * STEP, None)


def test_realtime_zeroes_a_command_older_than_command_timeout():
    st, plant = realtime(timeout_ns=3 * STEP)
    st.command(A, 0, 7.0)
    st.command(B, 0, 1.0)
    run_on_time(st, 5)                       # steps 0..4: age 0..4 ms
    assert [tau(t, A) for t in plant.steps] == [7.0, 7.0, 7.0, 7.0, 0.0]
    assert st.safe_off_steps == {A: 1, B: 1}
    st.command(A, 5 * STEP, 2.0)             # a fresh one ends the safe torque off
    run_on_time(st, 1)
    assert tau(plant.steps[-1], A) == 2.0
    assert st.safe_off_steps == {A: 1, B: 2}
    assert st.safe_torque_off()


def test_realtime_missing_and_non_finite_commands_count_per_expected_joint():
    st, plant = realtime(expected=(A, B))
    assert st.command(B, 0, math.nan) == 'non-finite effort nan'    # refused: not held
    st.command('left_hip_aa', 0, 3.0)        # not expected: applied, never counted
    run_on_time(st, 4)
    assert all(tau(t, A) == 0.0 and tau(t, B) == 0.0 for t in plant.steps)
    assert all(tau(t, 'left_hip_aa') == 3.0 for t in plant.steps)
    assert st.safe_off_steps == {A: 4, B: 4}
    values = st.status_values()
    assert values['safe_torque_off_steps/left_knee_fe'] == 4
    assert 'safe_torque_off_steps/left_hip_aa' not in values
    # a joint nobody expects gets zero torque when silent, and no counter
    st2, plant2 = realtime(expected=(A,))
    st2.command(A, 0, 1.0)
    run_on_time(st2, 2)
    assert st2.safe_off_steps == {A: 0} and not st2.safe_torque_off()
    assert tau(plant2.steps[0], B) == 0.0


def test_realtime_counts_late_commands():
    st = RealtimeStepper((A,), command_timeout_ns=20 * STEP)
    st.command(A, 0, 1.0)                    # before the start: never late
    st.start(FakePlant(), 0.0)
    run_on_time(st, 5)                       # k = 5: state 4 answers the current step
    st.command(A, 4 * STEP, 1.0)             # answers the last published state: on time
    st.command(A, 3 * STEP, 1.0)             # one step behind it: late
    st.command(B, 0, 1.0)                    # any joint's late command counts
    assert st.late_commands == 2
    assert st.status_values()['late_commands'] == 2


def test_realtime_jitter_and_overruns():
    st, _ = realtime(t0=10.0)
    # starts 0, 100, 50, 400 us after their deadlines: gaps of at most 1.35 ms
    for late_us in (0.0, 100.0, 50.0, 400.0):
        st.step(st.deadline() + late_us * 1e-6)
    assert st.overruns == 0
    st.step(st.deadline() + 2500e-6)         # 3.1 ms after the previous start: an overrun
    assert st.overruns == 1
    st.step(st.deadline() + 2000e-6)         # 0.5 ms after the previous start: none
    assert st.overruns == 1
    samples = [0.0, 100.0, 50.0, 400.0, 2500.0, 2000.0]
    mean = sum(samples) / len(samples)
    std = math.sqrt(sum(s * s for s in samples) / len(samples) - mean * mean)
    values = st.status_values()
    assert values['jitter_mean_us'] == pytest.approx(round(mean, 1), abs=0.051)
    assert values['jitter_std_us'] == pytest.approx(round(std, 1), abs=0.051)
    assert values['jitter_max_us'] == pytest.approx(2500.0, abs=0.051)
    assert values['steps'] == 6 and values['overruns'] == 1


def test_jitter_stats_figures():
    js = JitterStats()
    assert js.figures() == {'jitter_mean_us': 0.0, 'jitter_std_us': 0.0, 'jitter_max_us': 0.0,
                            'jitter_p50_us': 0.0, 'jitter_p99_us': 0.0}
    for x in (10.0, 20.0, 30.0):
        js.add(x)
    figs = js.figures()
    assert figs['jitter_mean_us'] == 20.0
    assert figs['jitter_std_us'] == pytest.approx(round(math.sqrt(200 / 3), 1))
    assert figs['jitter_max_us'] == 30.0 and js.count == 3


def test_realtime_status_period_and_end_of_run():
    st, _ = realtime(total_steps=2500)
    due = run_on_time(st, 2500)
    # status due at the first step started >= 1 s after the start, then 1 s after that
    assert [i for i, d in enumerate(due) if d] == [1000, 2000]
    assert st.finished and st.k == 2500


def test_realtime_status_values_order_and_types():
    st, _ = realtime(expected=(A, B))
    st.command(A, 0, 1.0)
    run_on_time(st, 3)
    values = st.status_values()
    assert list(values) == ['steps', 'overruns', 'late_commands', 'refused_commands',
                            'reference_missing_steps', 'jitter_mean_us',
                            'jitter_std_us', 'jitter_max_us', 'jitter_p50_us', 'jitter_p99_us',
                            'fresh_command_fraction', 'prompt_command_fraction', 'sim_time_s',
                            f'safe_torque_off_steps/{A}', f'safe_torque_off_steps/{B}']
    assert values['steps'] == 3 and values['sim_time_s'] == 0.003
    assert values[f'safe_torque_off_steps/{A}'] == 0
    assert values[f'safe_torque_off_steps/{B}'] == 3


def test_realtime_observation_is_state_k():
    st, _ = realtime()
    run_on_time(st, 2)
    obs = st.observe()
    assert obs.stamp_ns == 2 * STEP and obs.q == (2.0,) * 12


def test_jitter_percentiles_from_the_histogram():
    js = JitterStats()
    # 98 on-time steps (12.3 us late), one 1.5 ms late, one early (counts as 0)
    for _ in range(98):
        js.add(12.3)
    js.add(1500.2)
    js.add(-40.0)
    assert js.percentile(50) == 13.0          # upper edge of the 12 us bin
    assert js.percentile(99) == 13.0          # rank 99 of 100: still on time
    assert js.percentile(100) == 1501.0
    assert js.histogram() == {0: 1, 12: 98, 1500: 1}
    js.add(250_000.0)                          # beyond the histogram: the maximum
    assert js.percentile(100) == 250_000.0
    with pytest.raises(ValueError, match='p: expected'):
        js.percentile(0)


def test_realtime_fresh_fraction_command_ages_window_and_verdict():
    st, _ = realtime(expected=(A, B), timeout_ns=3 * STEP)
    run_on_time(st, 1)                         # step 0: nothing received: both off
    st.command(A, 0, 1.0)
    st.command(B, 0, 1.0)
    run_on_time(st, 3)                         # steps 1..3: ages 1..3 ms, fresh
    st.command(A, 3 * STEP, 1.0)
    run_on_time(st, 1)                         # step 4: A age 1, B age 4 > 3: B off
    assert st.fresh_steps == 3 and st.steps == 5
    assert st.fresh_command_fraction() == pytest.approx(0.6)
    assert st.command_ages == {-1: 2, 1: 3, 2: 2, 3: 2, 4: 1}
    assert st.window() == (5, 2)
    assert st.window() == (0, 0)
    assert st.status_values()['fresh_command_fraction'] == 0.6
    verdict = st.verdict(0.5)                  # B: 2 of 5 steps off
    assert verdict.ok and verdict.worst_joint == B
    assert verdict.worst_off_fraction == pytest.approx(0.4)
    assert not st.verdict(0.01).ok
    assert 'NOT under control' in st.verdict(0.01).text()
    assert 'fresh commands on 60.00% of steps' in verdict.text()
    stats = st.statistics()
    assert stats['command_age_steps'] == {'-1': 2, '1': 3, '2': 2, '3': 2, '4': 1}
    assert sum(stats['lateness_us'].values()) == 5
    assert stats['counters'] == st.status_values()


def test_realtime_steps_the_reference_does_not_cover_count_against_the_verdict():
    st, _ = realtime(expected=(A,))
    st.command(A, 0, 0.0)
    run_on_time(st, 2)                         # no chunk yet: not counted
    assert st.uncovered_steps == 0
    st.cover(5 * STEP)                         # the reference covers stamps 0 .. 4 ms
    for k in range(2, 10):                     # zero torque, fresh: what a controller sends
        st.command(A, k * STEP, 0.0)           # once its reference has run out
        run_on_time(st, 1)
    assert st.fresh_steps == 10 and st.uncovered_steps == 5  # steps 5 .. 9
    assert st.status_values()['reference_missing_steps'] == 5
    verdict = st.verdict(0.01)
    assert not verdict.ok and verdict.worst_off_fraction == 0.0
    assert verdict.uncovered_fraction == pytest.approx(0.5)
    assert 'reference missing on 50.00% of steps;' in verdict.text()
    assert st.verdict(0.5).ok
    st.cover(3 * STEP)                         # an older chunk does not shrink the coverage
    assert st.covered_ns == 5 * STEP


def test_realtime_prompt_fraction_counts_joint_steps_at_most_the_age_and_judges():
    st, _ = realtime(expected=(A, B), timeout_ns=20 * STEP)
    st.command(A, 0, 1.0)
    run_on_time(st, 1)                         # step 0: A age 0, B none (-1)
    st.command(B, 0, 1.0)
    run_on_time(st, 2)                         # steps 1, 2: A and B ages 1, 2
    assert st.command_ages == {-1: 1, 0: 1, 1: 2, 2: 2}
    # at most 1 step old: 3 of 6 joint-steps; at most 2: 5 of 6; a missing one never
    assert st.prompt_fraction(1) == pytest.approx(0.5)
    assert st.prompt_fraction(2) == pytest.approx(5 / 6)
    assert st.prompt_fraction(0) == pytest.approx(1 / 6)
    assert st.status_values()['prompt_command_fraction'] == 0.5
    loose = st.verdict(1.0, min_prompt_fraction=0.5, max_command_age=1)
    strict = st.verdict(1.0, min_prompt_fraction=0.51, max_command_age=1)
    assert loose.ok and not strict.ok
    assert 'commands at most 1 step(s) old on 50.00% of joint-steps (limit >= 51.00%)' in \
        strict.text()
    assert st.verdict(1.0, min_prompt_fraction=0.8, max_command_age=2).ok


def test_realtime_prompt_fraction_before_any_step_is_one():
    st, _ = realtime()
    assert st.prompt_fraction(1) == 1.0


def test_realtime_verdict_judges_tracking_against_the_lockstep_baseline():
    from exo_sim.tracking import TrackingFigures
    st, _ = realtime(expected=(A,))
    for k in range(4):
        st.command(A, k * STEP, 0.0)
        run_on_time(st, 1)
    figures = TrackingFigures(samples=4, max_ankle_error_m=0.0222, worst_joint=A,
                              worst_joint_error_rad=0.05, joint_errors_rad={A: 0.05})
    # x3.0 of a 7.4 mm lockstep figure: NOT under control at a x1.5 limit, whatever else
    bad = st.verdict(0.01, min_prompt_fraction=0.99, tracking=figures, baseline_m=0.0074,
                     tracking_factor=1.5)
    assert not bad.ok and bad.tracking_ratio == pytest.approx(3.0)
    assert ("tracking: max ankle error 22.20 mm, x3.00 of lockstep's 7.40 mm (limit x1.5), "
            f'worst joint {A} 0.0500 rad') in bad.text()
    assert st.verdict(0.01, tracking=figures, baseline_m=0.0074, tracking_factor=3.5).ok
    # without a baseline the tracking is reported, not judged, and the note says why
    free = st.verdict(0.01, tracking=figures, baseline_note='a run until stopped')
    assert free.ok and free.tracking_ratio is None
    assert 'tracking: max ankle error 22.20 mm (not judged: a run until stopped)' in free.text()
    # a baseline but nothing matched with the reference: not under control
    empty = TrackingFigures(samples=0, max_ankle_error_m=0.0, worst_joint=A,
                            worst_joint_error_rad=0.0, joint_errors_rad={A: 0.0})
    assert not st.verdict(0.01, tracking=empty, baseline_m=0.0074, tracking_factor=1.5).ok


def test_realtime_verdict_of_an_empty_run_is_not_under_control():
    st, _ = realtime()
    assert not st.verdict(0.01).ok


def test_realtime_refuses_future_non_finite_and_over_limit_commands():
    st = RealtimeStepper((A,), command_timeout_ns=20 * STEP, limits={A: 100.0})
    plant = FakePlant()
    st.start(plant, 0.0)
    assert st.command(A, 0, 5.0) is None
    # a command for the next step is possible (the state is on its way); further is not
    assert st.command(A, STEP, 6.0) is None
    why = st.command(A, 1000 * 10 ** 9, 7.0)
    assert why.startswith('stamped t=1000.000 s, more than one step ahead')
    assert st.command(A, 0, math.inf).startswith('non-finite')
    assert st.command(A, 0, -100.5) == 'effort -100.5 N m is beyond the torque limit 100 N m'
    assert not st.over_limit(A, -100.0)                # exactly the limit is fine
    assert st.refused == {'future': 1, 'non-finite': 1, 'over limit': 1}
    assert st.status_values()['refused_commands'] == 3
    assert st.latest[A][1] == STEP                     # the refused ones held nothing
    run_on_time(st, 1)
    assert tau(plant.steps[-1], A) == 6.0


def test_realtime_a_held_command_ages_by_receive_time_too():
    st, plant = realtime(expected=(A,), timeout_ns=20 * STEP, t0=0.0)
    # stamped for the current step, received at t = 0: fresh by stamp for 20 steps ...
    st.command(A, 0, 3.0, received=0.0)
    st.step(0.0)
    assert tau(plant.steps[-1], A) == 3.0
    # ... but the wall clock has moved 25 ms on (the schedule fell behind): safe torque off
    st.step(0.025)
    assert tau(plant.steps[-1], A) == 0.0 and st.safe_off_steps[A] == 1


def test_realtime_blocked_joint_gets_safe_torque_off():
    st, plant = realtime(expected=(A, B))
    st.command(A, 0, 1.0)
    st.command(B, 0, 2.0)
    st.blocked.add(A)
    run_on_time(st, 2)
    assert [tau(t, A) for t in plant.steps] == [0.0, 0.0]
    assert [tau(t, B) for t in plant.steps] == [2.0, 2.0]
    assert st.safe_off_steps == {A: 2, B: 0}
    st.blocked.clear()
    run_on_time(st, 1)
    assert tau(plant.steps[-1], A) == 1.0


def test_lockstep_refuses_an_over_limit_command_as_zero_torque():
    st = LockstepStepper((A,), limits={A: 50.0}, total_steps=3)
    st.start(FakePlant(), 0.0)
    assert st.offer(A, 0, 50.5) is Offer.OVER_LIMIT
    assert st.commands[A] == 0.0
    assert st.offer(A, 0, 50.0) is Offer.ACCEPTED


# ---------------------------------------------------------------------------- early check
class FakeCpu:
    """A CPU clock the test advances by hand (seconds)."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def _budget(steps=4):
    thread, process = FakeCpu(), FakeCpu()
    return CpuBudget(50.0, steps, thread_time=thread, process_time=process), thread, process


def test_cpu_budget_measures_the_first_steps_once():
    st, plant = realtime(t0=50.0)
    budget, thread, process = _budget(steps=4)
    st.command(A, 0, 1.0)
    st.command(B, 0, 1.0)
    for k in range(4):
        assert not budget.due(st.k)
        late = 0.0025 if k == 2 else 0.0         # step 2 starts 2.5 ms late
        st.step(st.deadline() + late)
        thread.t += 0.0002                       # 0.2 ms of CPU per 1 ms step
        process.t += 0.0005
    assert budget.due(st.k)
    figures = budget.measure(50.004, st)
    assert not budget.due(st.k)                  # once
    assert figures.steps == 4 and figures.period_s == pytest.approx(0.001)
    assert figures.step_cpu_s == pytest.approx(0.0002)
    assert figures.busy == pytest.approx(0.2)
    assert figures.process_load == pytest.approx(0.002 / 0.004)
    assert figures.late_fraction == pytest.approx(0.25)
    assert figures.off_fraction == 0.0


def test_budget_figures_judge_and_name_the_cpu_budget():
    fast = BudgetFigures(steps=500, wall_s=0.5, thread_cpu_s=0.05, process_cpu_s=0.2,
                         late_fraction=0.0, off_fraction=0.002, period_s=0.001)
    assert not fast.too_slow(0.01)
    assert fast.text(False) == (
        'realtime: the machine keeps up with the 1 kHz loop: in the first 500 steps the '
        'stepping thread used 0.100 ms of CPU per 1 ms step (10% of the period; the simulator '
        'process 0.40 CPU s per s), 0.0% of the steps started more than 1 ms late, safe torque '
        'off on 0.2% of them')
    busy = BudgetFigures(steps=500, wall_s=0.5, thread_cpu_s=0.45, process_cpu_s=0.5,
                         late_fraction=0.0, off_fraction=0.0, period_s=0.001)
    assert busy.too_slow(0.01)                   # 0.9 ms of a 1 ms period
    assert not BudgetFigures(steps=500, wall_s=0.5, thread_cpu_s=0.35, process_cpu_s=0.4,
                             late_fraction=0.0, off_fraction=0.0, period_s=0.001).too_slow(0.01)
    late = BudgetFigures(steps=500, wall_s=0.5, thread_cpu_s=0.05, process_cpu_s=0.2,
                         late_fraction=0.06, off_fraction=0.0, period_s=0.001)
    assert late.too_slow(0.01) and not late.too_slow(0.05)
    assert not BudgetFigures(steps=500, wall_s=0.5, thread_cpu_s=0.05, process_cpu_s=0.2,
                             late_fraction=0.02, off_fraction=0.0,
                             period_s=0.001).too_slow(0.01)
    starved = BudgetFigures(steps=500, wall_s=0.5, thread_cpu_s=0.05, process_cpu_s=0.2,
                            late_fraction=0.0, off_fraction=0.3, period_s=0.001)
    assert starved.too_slow(0.01)
    text = starved.text(True)
    assert text.startswith('realtime: this machine looks too slow for the 1 kHz loop: ')
    assert 'safe torque off on 30.0% of them' in text and 'NOT-under-control' in text


def test_cpu_budget_bad_window():
    with pytest.raises(ValueError, match='steps'):
        CpuBudget(0.0, 0)


def test_wake_lead_follows_the_wake_up_latency_within_its_bounds():
    from exo_sim.stepping import WakeLead
    lead = WakeLead(low=10e-6, high=200e-6, factor=2.0, alpha=0.5)
    assert lead.lead == 10e-6
    lead.observe(1.0, 1.0 + 40e-6)            # latency 40 us: EWMA (5 + 40) / 2 = 22.5 us
    assert lead.latency == pytest.approx(22.5e-6) and lead.lead == pytest.approx(45e-6)
    lead.observe(2.0, 1.9)                      # woke early: latency 0
    assert lead.lead == pytest.approx(22.5e-6)
    for _ in range(20):
        lead.observe(3.0, 3.01)                 # 10 ms late, again and again
    assert lead.lead == 200e-6                  # at most high
    for _ in range(40):
        lead.observe(4.0, 4.0)
    assert lead.lead == 10e-6                   # at least low
    for bad in ({'low': -1e-6}, {'low': 3e-4}, {'factor': 0.0}, {'alpha': 0.0}, {'alpha': 2.0}):
        with pytest.raises(ValueError):
            WakeLead(**bad)
