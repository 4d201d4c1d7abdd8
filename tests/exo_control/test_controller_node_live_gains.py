"""Live gains on the controller node (exo_control.controller_node).

In-process (one JointControllerNode on its own rclpy context and ROS domain, fed decoded states
and a reference chunk the way its InputFanout feeds it, no executor): a ``gain_<key>`` set is
validated by the start-up path, refused with its reason or kept pending, applied at the next
step the law answers (equal, bit for bit, to a law retuned at that step) and published on
``/<joint>/gain_changes``. Processes (launch_testing style: exit code, one error line, no
traceback): a ``gain_<key>`` the law does not have, given for one joint's node only (``-p
node:param:=``, a params-file section), and a gain of the wrong type, are start-up errors.
"""

import math
import struct

import pytest
import rclpy
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message

from procs import Process

from exo_control.controller_node import JointControllerNode
from exo_control.gains import gains_for, load_gains
from exo_control.laws import make_controller
from exo_description.scenario import load_scenario
from exo_gait.chunks import Chunk
from exo_graph import contract
from exo_graph.codecs import JointStateDecoder
from exo_graph.stamps import stamp_ns_of
from exo_sim.messages import joint_state_msg
from graph import ROS2

JOINT = 'left_knee_fe'
STEP = contract.STEP_NS
N = 60
_F11 = struct.Struct('<11d')


def _inputs(k):
    """Reference (q_d, qdot_d) and measured (q, qdot) of step k: an error that moves."""
    return 0.1 + 0.002 * k, 0.2, 0.1 + 0.001 * k + 0.0005 * math.sin(k), 0.15


@pytest.fixture
def context(ros_domain_id):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


@pytest.fixture
def table():
    return load_gains(load_scenario('rehab').gains_path('mfc'))


@pytest.fixture
def node(context, table):
    n = JointControllerNode(joint=JOINT, controller='mfc', table=table, context=context)
    n.events = []
    n.gain_pub.publish = n.events.append  # what it publishes on /<joint>/gain_changes
    n.on_chunk(Chunk(0, STEP, (JOINT,), tuple((_inputs(k)[0],) for k in range(N)),
                     tuple((_inputs(k)[1],) for k in range(N)), ((0.0,),) * N))
    n.decoder = JointStateDecoder()
    yield n
    n.destroy_node()


def _step(node, k):
    """Hand state k to the node as its process's InputFanout does; return its step record."""
    _, _, q, qdot = _inputs(k)
    msg = node.decoder.decode(serialize_message(joint_state_msg(k * STEP, [JOINT], [q], [qdot],
                                                                [0.0])))
    node.now_ns = k * STEP
    node._record = None
    node.on_state(msg)
    assert node._record is not None, f'no command at step {k}'
    return node._record


def _law_step(law, k):
    q_d, qdot_d, q, qdot = _inputs(k)
    return law.step(q_d, qdot_d, 0.0, q, qdot)


def _set(node, **values):
    """One atomic set of gain parameters (doubles unless given as a Parameter)."""
    params = [v if isinstance(v, Parameter) else Parameter(k, Parameter.Type.DOUBLE, v)
              for k, v in values.items()]
    return node.set_parameters_atomically(params)


def test_a_bad_value_is_refused_with_its_reason_and_changes_nothing(node, table):
    start = node.law.gains
    for values, reason in (({'gain_kp': -1.0}, 'left_knee_fe: mfc: Kp must be >= 0, got -1.0'),
                           ({'gain_alpha': math.nan}, 'alpha must be finite, got nan'),
                           ({'gain_tau_max': 0.0}, 'tau_max must be > 0'),
                           ({'gain_p': 10.0}, 'p/l must satisfy 1 < p/l < 2'),   # cross-field
                           ({'gain_kp': Parameter('gain_kp', Parameter.Type.INTEGER, 4)},
                            "Wrong parameter type, expected 'Type.DOUBLE'")):
        result = _set(node, **values)
        assert not result.successful and reason in result.reason, (values, result.reason)
    assert node._new_gains is None
    with pytest.raises(ParameterUninitializedException):
        node.get_parameter('gain_kp')  # not stored
    law = make_controller('mfc', gains_for('mfc', JOINT, table))
    recs = [_step(node, k) for k in range(10)]
    assert node.law.gains is start and node.events == []
    assert [_F11.pack(*r) for r in recs] == [_F11.pack(*_law_step(law, k)) for k in range(10)]


def test_an_accepted_set_takes_effect_at_the_next_step_the_law_answers(node, table):
    law = make_controller('mfc', gains_for('mfc', JOINT, table))
    recs, ref = [], []
    for k in range(N - 10):
        if k == 20:
            assert _set(node, gain_kp=4.0).successful
            assert node.law.gains.Kp != 4.0  # pending until the next step
            assert node.get_parameter('gain_kp').value == 4.0
        if k == 30:  # two sets before one step: one change with both values
            assert _set(node, gain_ki=0.5).successful
            assert _set(node, gain_alpha=0.8).successful
        if k in (20, 30):
            law.retune(gains_for('mfc', JOINT, table, {
                'Kp': 4.0, **({'Ki': 0.5, 'alpha': 0.8} if k == 30 else {})}))
        recs.append(_step(node, k))
        ref.append(_law_step(law, k))
    assert [_F11.pack(*r) for r in recs] == [_F11.pack(*r) for r in ref]
    plain = make_controller('mfc', gains_for('mfc', JOINT, table))  # never retuned
    unchanged = [_law_step(plain, k) for k in range(21)]
    assert recs[:20] == unchanged[:20] and recs[20].tau != unchanged[20].tau
    g = node.law.gains
    assert (g.Kp, g.Ki, g.alpha) == (4.0, 0.5, 0.8)
    assert node._new_gains is None
    assert [stamp_ns_of(e.stamp) for e in node.events] == [20 * STEP, 30 * STEP]
    assert {e.node for e in node.events} == {'/mfanftsmc_left_knee_fe'}
    assert [[(p.name, p.value.type, p.value.double_value) for p in e.changed_parameters]
            for e in node.events] == [[('gain_kp', 3, 4.0)],
                                      [('gain_ki', 3, 0.5), ('gain_alpha', 3, 0.8)]]
    assert not any(e.new_parameters or e.deleted_parameters for e in node.events)


def test_a_set_of_another_parameter_is_left_to_rclpy(node):
    assert _set(node, max_state_age=0.1).successful
    assert node._new_gains is None and node.events == []


# -------------------------------------------------------------------------------------------
# start-up errors (processes)
# -------------------------------------------------------------------------------------------

def _start(*ros_args):
    proc = Process(ROS2 + ['run', 'exo_control', 'mfanftsmc_node', '--ros-args',
                           '-p', 'joints:=[left_knee_fe,left_hip_fe]', *ros_args],
                   name='controllers', new_session=True)
    try:
        code = proc.wait(timeout=90)
    finally:
        proc.kill_group()
    proc.assert_no_traceback()
    return code, [ln for ln in proc.output.splitlines() if ln.startswith('error')], proc.output


def test_a_stray_gain_for_one_node_is_an_error_at_start(ros_domain_id, tmp_path):
    """A node-scoped ``gain_<key>`` the law does not have was ignored without a word."""
    code, lines, output = _start('-p', 'controller:=tde2',
                                 '-p', 'mfanftsmc_left_hip_fe:gain_kp:=3.0')
    assert code == 2 and len(lines) == 1, output
    assert lines[0].startswith('error: parameter mfanftsmc_left_hip_fe:gain_kp: law tde2 has '
                               'no such gain (its gain parameters: gain_m_bar, gain_sigma1,')
    params = tmp_path / 'params.yaml'
    params.write_text('mfanftsmc_left_knee_fe:\n  ros__parameters:\n    gain_lambda: 0.1\n'
                      '    gain_kp: 3.0\n')
    code, lines, output = _start('-p', 'controller:=mfc', '--params-file', str(params))
    assert code == 2 and len(lines) == 1, output
    assert lines[0].startswith('error: parameter mfanftsmc_left_knee_fe:gain_lambda: law mfc '
                               'has no such gain (its gain parameters: gain_alpha, gain_kp,')


def test_a_gain_of_the_wrong_type_is_an_error_at_start(ros_domain_id):
    code, lines, output = _start('-p', 'controller:=mfc', '-p', 'gain_kp:=4')
    assert code == 2 and lines == ['error: parameter gain_kp: expected a double (e.g. 4.0), got '
                                   '4 (integer)'], output
