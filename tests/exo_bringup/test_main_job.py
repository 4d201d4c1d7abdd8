"""The main job (``ros2 run exo_bringup main_job``) end to end, with and without its bag.

Launch_testing style: the job starts the lockstep graph, holds step 0 until the gait node and
the recorder are matched, publishes the intention, and computes its metrics: from the bag the
recorder wrote (default) or from the controller states its own node collected
(``--no-record``). Lockstep is deterministic, so both give the same metrics.
"""

import json
import os
import pathlib

import pytest

from procs import Process

pytestmark = [pytest.mark.integration, pytest.mark.slow]

DURATION_S = 1.0
INTENTION_AT_S = 0.5
#: Keys of metrics.json that are the run's physics (wall time and the file's origin aside).
PHYSICS = ('controller', 'scenario', 'duration_s', 'steps', 'dt_s', 'joints', 'feet',
           'switch_at_s')


def _main_job(out: pathlib.Path, *args) -> Process:
    return Process(['ros2', 'run', 'exo_bringup', 'main_job', '--duration', str(DURATION_S),
                    '--intention-at', str(INTENTION_AT_S), '--out', str(out), *args],
                   name='main_job', new_session=True)


def _run(out: pathlib.Path, *args) -> dict:
    job = _main_job(out, *args)
    try:
        job.wait_for_line(r'the gait node (and the recorder )?subscribed: the simulation may '
                          r'start')
        job.wait_for_line(r'published intention "fast" at sim t = 0\.5')
        code = job.wait()
    finally:
        job.kill_group()
    assert code == 0, job.output
    assert 'Traceback' not in job.output
    assert 'Traceback' not in (out / 'launch.log').read_text()
    assert 'switch time Ts = ' in job.output and 'metrics: ' in job.output
    return json.loads((out / 'metrics.json').read_text())


def test_main_job_metrics_come_from_the_bag_and_equal_the_collected_ones(tmp_path,
                                                                          ros_domain_id):
    recorded = _run(tmp_path / 'bagged')
    bag = tmp_path / 'bagged' / 'bag'
    assert sorted(os.listdir(bag)) == ['bag_0.mcap', 'metadata.yaml']
    collected = _run(tmp_path / 'collected', '--no-record')
    assert not (tmp_path / 'collected' / 'bag').exists()
    assert recorded['steps'] == collected['steps'] == int(DURATION_S * 1000)
    # the switch was scheduled at the first uncovered chunk after the intention (<= 60 ms)
    assert INTENTION_AT_S <= recorded['switch_at_s'] <= INTENTION_AT_S + 0.1
    for key in PHYSICS:
        assert recorded[key] == collected[key], key


def test_main_job_refuses_a_non_empty_out_folder(tmp_path, ros_domain_id):
    (tmp_path / 'taken').mkdir()
    (tmp_path / 'taken' / 'x').write_text('')
    job = _main_job(tmp_path / 'taken')
    assert job.wait() == 2
    lines = job.output.strip().splitlines()
    assert len(lines) == 1 and 'is not empty' in lines[0], job.output
