"""The realtime verdict judges command age and tracking; a divergence is named while it happens.

The simulator holds the run to what lockstep does: commands at most ``max_command_age`` steps
old on ``min_prompt_fraction`` of the joint-steps, and a max ankle error within
``max_tracking_factor`` of the lockstep figure. A lockstep figure far below what any loop
reaches (``tracking_baseline``) makes a healthy run NOT under control on tracking alone, and a
tiny ``divergence_error`` makes the divergence warning name a joint within the first second.
"""

import re

import pytest

from graph import finish_graph, realtime_graph, ros2_run

pytestmark = pytest.mark.integration

DEADLINE = 120


def _log_time(line):
    return float(re.search(r'\] \[(\d+\.\d+)\] \[', line).group(1))


@pytest.mark.parametrize('param, message', [
    ('min_prompt_fraction:=1.5', 'parameter min_prompt_fraction: expected a fraction in 0..1'),
    ('max_command_age:=-1', 'parameter max_command_age: expected an integer >= 0, got -1'),
    ('max_tracking_factor:=0.5', 'parameter max_tracking_factor: expected a number >= 1'),
    ('tracking_baseline:=-3.0', 'parameter tracking_baseline: expected mm >= 0'),
    ('divergence_error:=0.0', 'parameter divergence_error: expected rad > 0'),
])
def test_bad_judgement_parameters_are_one_line_exit_2(ros_domain_id, param, message):
    sim = ros2_run('sim', 'exo_sim', 'sim_node', '--ros-args', '-p', 'mode:=realtime',
                   '-p', param)
    try:
        code = sim.wait(timeout=DEADLINE)
    finally:
        sim.kill_group()
    assert code == 2, sim.output
    sim.assert_no_traceback()
    assert message in sim.output
    assert len([ln for ln in sim.output.splitlines() if ln.strip()]) == 1, sim.output


def test_a_run_that_tracks_worse_than_its_baseline_is_not_under_control(ros_domain_id):
    """1.5 s of realtime against a 0.01 mm "lockstep" figure: exit 3 on tracking, with the
    ratio in the verdict; a divergence warning names a joint within a second of the start."""
    procs = realtime_graph('duration:=1.5', 'tracking_baseline:=0.01',
                           'divergence_error:=0.000001', 'min_prompt_fraction:=0.0')
    seen = {}

    def until(sim):
        seen['started'] = sim.wait_for_line(r'the 1 kHz schedule starts')
        seen['diverges'] = sim.wait_for_line(r'realtime tracking diverges: \w+ is')
        seen['passed'] = sim.wait_for_line(r'realtime tracking: max ankle error [\d.]+ mm '
                                           r'passed x1\.5')
        return sim.wait(timeout=DEADLINE)
    code, codes = finish_graph(procs, until)
    sim = procs[0]
    started, diverges, passed = seen['started'], seen['diverges'], seen['passed']
    assert code == 3, sim.output[-3000:]
    assert codes == {'controllers': 0, 'gait': 0}
    assert 'tracking is judged against the lockstep max ankle error 0.01 mm (parameter ' \
           'tracking_baseline), limit x1.5' in sim.output
    assert '[WARN]' in diverges and '[WARN]' in passed
    assert _log_time(diverges) - _log_time(started) < 1.5
    verdict = re.search(r'\[ERROR\].*realtime verdict: NOT under control: fresh commands on '
                        r'.*commands at most 1 step\(s\) old on ([\d.]+)% of joint-steps \(limit '
                        r'>= 0\.00%\); tracking: max ankle error ([\d.]+) mm, x([\d.]+) of '
                        r"lockstep's 0\.01 mm \(limit x1\.5\), worst joint (\w+) ([\d.]+) rad",
                        sim.output)
    assert verdict, sim.output[-3000:]
    error_mm, ratio = float(verdict.group(2)), float(verdict.group(3))
    assert error_mm > 0.015 and ratio == pytest.approx(error_mm / 0.01, rel=0.01)
    assert re.search(r'prompt_command_fraction=[\d.]+', sim.output)
    for p in procs:
        p.assert_no_traceback()


def test_a_run_until_stopped_says_why_its_tracking_is_not_judged(ros_domain_id):
    """No duration: no lockstep figure; Ctrl-C still ends with exit 0 and the verdict says so."""
    procs = realtime_graph()

    def until(sim):
        sim.wait_for_line(r'the 1 kHz schedule starts')
        sim.wait_for_line(r'machine (keeps up|looks too slow)')
        return sim.stop()
    code, codes = finish_graph(procs, until)
    sim = procs[0]
    assert code == 0 and codes == {'controllers': 0, 'gait': 0}, sim.output[-3000:]
    assert 'tracking is measured, not judged: a run until stopped has no lockstep figure; ' \
           'set tracking_baseline' in sim.output
    assert re.search(r'realtime verdict: .*tracking: max ankle error [\d.]+ mm \(not judged: a '
                     r'run until stopped has no lockstep figure; set tracking_baseline\)',
                     sim.output), sim.output[-3000:]
    for p in procs:
        p.assert_no_traceback()
