"""Bags written before the typed messages are still read (report and replay).

tests/data/graph_float64_multi_array is a 0.05 s graph recording (switch at 0.02 s) of the
old contract: ``/<joint>/controller_state`` as std_msgs/msg/Float64MultiArray and
``/gait/mode`` as std_msgs/msg/String (tests/data/README.md).
"""

import json
from pathlib import Path

import pytest

from graph import Process, ROS2

from exo_bag import open_bag
from exo_bringup import report
from exo_description.model import ACTUATED_JOINTS
from exo_graph import contract

OLD_GRAPH_BAG = Path(__file__).resolve().parent.parent / 'data' / 'graph_float64_multi_array'
STEPS = 50


def test_the_old_bag_has_the_old_types():
    with open_bag(OLD_GRAPH_BAG) as bag:
        types = {name: t.type for name, t in bag.topics.items()}
    assert types[contract.MODE_TOPIC] == 'std_msgs/msg/String'
    for j in ACTUATED_JOINTS:
        assert types[contract.controller_state_topic(j)] == 'std_msgs/msg/Float64MultiArray'


def test_report_reads_an_old_bag(tmp_path, capsys):
    out = tmp_path / 'report'
    assert report.main([str(OLD_GRAPH_BAG), '--out', str(out)]) == 0
    doc = json.loads((out / 'metrics.json').read_text())
    (bag,) = doc['bags'].values()
    assert bag['samples'] == STEPS
    # the old String modes: Ts is the /clock time the gait node published `transition` at
    assert bag['switch']['source'] == '/gait/mode'
    assert bag['switch']['time_s'] == pytest.approx(0.021, abs=1e-9)
    assert set(bag['joints']) == set(ACTUATED_JOINTS)
    assert (out / 'report.html').is_file()


@pytest.mark.integration
def test_replay_reads_an_old_bag():
    proc = Process(ROS2 + ['run', 'exo_bringup', 'replay', str(OLD_GRAPH_BAG)], name='replay',
                   new_session=True)
    try:
        code = proc.wait(300)
    finally:
        proc.kill_group()
    proc.assert_no_traceback()
    assert code == 0, proc.output[-3000:]
    verdict = [line for line in proc.lines if line.startswith('replay: OK')]
    assert verdict and f'{STEPS} steps x 10 joints equal bit for bit' in verdict[-1], proc.output
