"""Live gains through the graph: set on a running lockstep graph, recorded, replayed bit for bit.

One lockstep graph (mfc, recorded, until stopped) runs on its own ROS domain (launch_testing
style): once its sim time passes 20 ms, a test node sets gains of ``/mfanftsmc_left_knee_fe``
through the node's parameter services (rclpy's AsyncParameterClient): bad values first (each
refused with its reason, the run goes on), then ``gain_kp`` and ``gain_ki`` in one atomic set.
The node's ``/left_knee_fe/gain_changes`` event names the step the change took effect at; the
graph is stopped (SIGINT) 150 steps later; every process exits 0, no traceback. The bag is then
replayed: with the recorded change applied at its step the efforts are equal bit for bit, and
the same bag without the change differs first at exactly that step.
"""

import math
import re

import pytest
from rcl_interfaces.msg import ParameterEvent
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rosgraph_msgs.msg import Clock

from graph import launch, module_domain, Observer, ROS2
from procs import Process

from exo_bag import BagWriter, open_bag
from exo_graph import contract
from exo_graph import qos as graph_qos
from exo_graph.stamps import stamp_ns_of

pytestmark = pytest.mark.integration

JOINT = 'left_knee_fe'
NODE = contract.controller_node_name(JOINT)
TOPIC = contract.gain_changes_topic(JOINT)
DEADLINE = 300.0
#: Steps the graph runs on after the change (then SIGINT).
AFTER = 150
#: The live alpha (the TDE's input gain: the TDE error after the change depends on it).
ALPHA = 0.35
#: The change as the node logs it and the event lists it.
CHANGE = f'gain_kp = 4.0, gain_ki = 0.5, gain_alpha = {ALPHA}'


def _wait(future, observer, what):
    observer.wait_until(future.done, 60, what)
    return future.result()


@pytest.fixture(scope='module')
def live_run(tmp_path_factory, request):
    """(bag, launch output, refused results, the accepted result, the gain_changes event)."""
    bag = tmp_path_factory.mktemp('live') / 'bag'
    domain = module_domain(request.config)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv('ROS_DOMAIN_ID', str(domain))
        observer = Observer(domain)
        run = launch('controller:=mfc', 'record:=true', f'bag:={bag}', name='graph')
        try:
            observer.record(contract.CLOCK_TOPIC, Clock, graph_qos.CLOCK_LATEST_QOS)
            observer.record(TOPIC, ParameterEvent, graph_qos.GAIN_CHANGES_QOS)
            client = AsyncParameterClient(observer.node, NODE)
            assert client.wait_for_services(timeout_sec=DEADLINE), 'no parameter services'
            observer.wait_until(lambda: observer.sim_time() >= 0.02, DEADLINE, 'sim time 20 ms')
            refused = {}
            for name, value in (('gain_kp', -1.0), ('gain_ki', math.nan), ('gain_p', 10.0)):
                result = _wait(client.set_parameters(
                    [Parameter(name, Parameter.Type.DOUBLE, value)]), observer, name)
                refused[name] = result.results[0]
            # the project's `ros2 param`: a refused set (exit 1, the node's reason) ...
            cli = {'set': _ros2('param', 'set', '/' + NODE, 'gain_kp', '-2.0')}
            accepted = _wait(client.set_parameters_atomically(
                [Parameter('gain_kp', Parameter.Type.DOUBLE, 4.0),
                 Parameter('gain_ki', Parameter.Type.DOUBLE, 0.5),
                 Parameter('gain_alpha', Parameter.Type.DOUBLE, ALPHA)]), observer,
                'the set').result
            observer.wait_until(lambda: observer.get(TOPIC), DEADLINE, f'a {TOPIC} message')
            (event,) = observer.get(TOPIC)
            # ... and the value the node holds now
            cli['get'] = _ros2('param', 'get', '/' + NODE, 'gain_kp')
            until = stamp_ns_of(event.stamp) / 1e9 + AFTER * 1e-3
            observer.wait_until(lambda: observer.sim_time() >= until, DEADLINE,
                                f'sim time {until:.3f} s')
            code = run.stop(timeout=DEADLINE)
        finally:
            run.kill_group()
            observer.close()
    run.assert_no_traceback()
    assert code == 0, run.output[-5000:]
    return bag, run.output, refused, accepted, event, cli


def _ros2(*args):
    """Run ``ros2 ARGS`` to its end: (exit code, stdout + stderr lines)."""
    proc = Process(ROS2 + list(args), name='ros2 ' + ' '.join(args[:2]), new_session=True)
    try:
        code = proc.wait(DEADLINE)
    finally:
        proc.kill_group()
    proc.assert_no_traceback()
    return code, proc.lines


def _replay(*args):
    proc = Process(ROS2 + ['run', 'exo_bringup', 'replay', *map(str, args)], name='replay',
                   new_session=True)
    try:
        code = proc.wait(DEADLINE)
    finally:
        proc.kill_group()
    proc.assert_no_traceback()
    verdict = [ln for ln in proc.lines if ln.startswith('replay: ')
               and not ln.startswith('replay: warning')]
    assert verdict, proc.output
    return code, verdict[-1], proc.output


def test_bad_values_are_refused_and_the_change_takes_effect_at_a_step(live_run):
    _, output, refused, accepted, event, _ = live_run
    assert not refused['gain_kp'].successful
    assert refused['gain_kp'].reason == 'left_knee_fe: mfc: Kp must be >= 0, got -1.0'
    assert not refused['gain_ki'].successful and 'Ki must be finite' in refused['gain_ki'].reason
    assert not refused['gain_p'].successful and 'p/l must satisfy' in refused['gain_p'].reason
    assert 'refusing gain_kp = -1.0: left_knee_fe: mfc: Kp must be >= 0' in output
    assert accepted.successful
    step = stamp_ns_of(event.stamp) // contract.STEP_NS
    assert stamp_ns_of(event.stamp) == step * contract.STEP_NS and step >= 20
    assert event.node == '/' + NODE
    assert [(p.name, p.value.double_value) for p in event.changed_parameters] == [
        ('gain_kp', 4.0), ('gain_ki', 0.5), ('gain_alpha', ALPHA)]
    t = f'{step / 1000:.3f}'
    assert re.search(rf'\[{NODE}\]: {re.escape(CHANGE)} from step {step} '
                     rf'\(t = {t} s\)', output), output[-3000:]


def test_ros2_param_set_and_get_on_a_running_controller(live_run):
    cli = live_run[-1]
    code, lines = cli['set']
    assert code == 1 and lines == [
        'Setting parameter failed: left_knee_fe: mfc: Kp must be >= 0, got -2.0'], lines
    code, lines = cli['get']
    assert code == 0 and lines == ['Double value is: 4.0'], lines


def test_the_bag_records_the_change_and_the_parameter_events(live_run):
    bag, _, _, _, event, _ = live_run
    with open_bag(bag) as reader:
        topics = reader.topics
        (data,) = [m.data for m in reader.messages(topics=[TOPIC])]
    assert topics[TOPIC].type == contract.GAIN_CHANGES_TYPE and topics[TOPIC].count == 1
    from rclpy.serialization import deserialize_message
    assert deserialize_message(data, ParameterEvent) == event
    # /parameter_events (rclpy's, stamped with the node's clock, not the step) is recorded too
    assert topics['/parameter_events'].count >= 1


def test_replay_applies_the_recorded_change_at_its_step_bit_for_bit(live_run, ros_domain_id):
    bag, _, _, _, event, _ = live_run
    step = stamp_ns_of(event.stamp) // contract.STEP_NS
    code, verdict, output = _replay(bag)
    assert code == 0, output[-5000:]
    assert re.match(r'replay: OK: \d+ steps x 10 joints equal bit for bit to .*; max abs '
                    r'difference 0; reference: recorded; gain changes applied: 1; wall ',
                    verdict), verdict
    assert f'step {step} (t = {step / 1000:.3f} s): setting the recorded gain change of ' \
           f'{JOINT}: {CHANGE}' in output
    assert f'{CHANGE} from step {step} ' in output  # the replayed node


def test_replay_without_the_change_differs_at_its_step(live_run, ros_domain_id, tmp_path):
    bag, _, _, _, event, _ = live_run
    step = stamp_ns_of(event.stamp) // contract.STEP_NS
    stripped = tmp_path / 'stripped.mcap'
    with open_bag(bag) as reader, BagWriter(stripped) as writer:
        for key, value in reader.custom_data.items():
            writer.set_custom_data(key, value)
        for name, info in reader.topics.items():
            if name != TOPIC:
                writer.add_topic(name, info.type, qos_yaml=info.qos_yaml,
                                 type_hash=info.type_hash)
        for m in reader.messages():
            if m.topic != TOPIC:
                writer.write(m.topic, m.data, m.log_time_ns, m.publish_time_ns)
    code, verdict, output = _replay(stripped, '--joints', JOINT)
    assert code == 1, output[-5000:]
    assert verdict.startswith(f'replay: DIFFERENCE at step {step} (t = {step / 1000:.3f} s) '
                              f'joint {JOINT}: '), verdict


def test_report_takes_the_tde_error_after_the_change_with_the_new_gains(live_run, tmp_path):
    import dataclasses
    import json
    from exo_bringup import report
    from exo_control.experiment import build_controllers
    from exo_control.laws import FIELDS
    from exo_control.metrics import tde_error_metrics
    from exo_description.model import ALL_JOINTS
    from exo_description.scenario import load_scenario
    bag, _, _, _, event, _ = live_run
    run = report.read_run(str(bag), 'live', quiet=True)
    (k, values), = run.gain_changes[JOINT]
    assert list(run.gain_changes) == [JOINT]
    assert int(run.stamps[k]) == stamp_ns_of(event.stamp)
    assert values == {'gain_kp': 4.0, 'gain_ki': 0.5, 'gain_alpha': ALPHA}
    # the changed gains are the start gains with the three values replaced, nothing else
    start = report.run_controllers(run)[JOINT].gains
    (at, gains), = report.run_retunes(run)[JOINT]
    assert at == k and gains == dataclasses.replace(start, Kp=4.0, Ki=0.5, alpha=ALPHA)
    # report's metrics.json: the knee's TDE error uses alpha = ALPHA from the change on
    assert report.main([f'{bag}=live', '--out', str(tmp_path / 'out'), '--quiet']) == 0
    doc = json.loads((tmp_path / 'out' / 'metrics.json').read_text())
    got = doc['bags']['live']['joints'][JOINT]['tde_error']
    controllers = build_controllers('mfc', joints=(JOINT,), gains_path=run.custom_data[
        'gains_file'] or load_scenario(run.scenario).gains_path('mfc'))
    args = (controllers, {JOINT: run.records[JOINT]},
            {JOINT: run.true_qdot[:, ALL_JOINTS.index(JOINT)]})
    with_change = tde_error_metrics(*args, field_names=FIELDS, retunes={JOINT: [(k, gains)]})
    without = tde_error_metrics(*args, field_names=FIELDS)
    assert got == with_change[JOINT] and got != without[JOINT]
