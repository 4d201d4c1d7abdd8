"""``ros2 param list/get/set/dump`` against a running node (tests/tools/param_talker.py).

The module shares one node (its own ROS domain); each command waits for it by discovery
(``--spin-time`` bounds the wait), so nothing here sleeps. Several commands run at once where
they do not depend on each other. The node must end with exit code 0 on SIGINT.
"""

import time

import pytest
import yaml

from ros2cli import assert_one_line_error, DEADLINE_S, param_talker, run_all, run_ros2

pytestmark = pytest.mark.integration

NODE = '/param_talker'


# -- value conversions (no ROS graph) -------------------------------------------------------

@pytest.mark.parametrize('text, kind, value', [
    ('3', 'integer_value', 3),
    ('-7', 'integer_value', -7),
    ('4.0', 'double_value', 4.0),
    ('1e-3', 'double_value', 0.001),
    ('-2.5E+2', 'double_value', -250.0),
    ('true', 'bool_value', True),
    ('False', 'bool_value', False),
    ('exo', 'string_value', 'exo'),
    ('', 'string_value', ''),
    ('{a: 1}', 'string_value', '{a: 1}'),
    ('[unclosed', 'string_value', '[unclosed'),
    ('__import__("os")', 'string_value', '__import__("os")'),
    ('[1, 2, 3]', 'integer_array_value', [1, 2, 3]),
    ('[1.5, 2]', 'double_array_value', [1.5, 2.0]),
    ('[true, false]', 'bool_array_value', [True, False]),
    ('[a, "b c"]', 'string_array_value', ['a', 'b c']),
    ('[1, a]', 'string_value', '[1, a]'),
])
def test_set_values_are_read_as_yaml(text, kind, value):
    from ros2_lite.param.api import parameter_value, parameter_value_from_string
    from ros2_lite.param.api import TYPE_STRINGS
    msg = parameter_value_from_string(text)
    assert parameter_value(msg) == value
    field_type = {'integer_value': 'integer', 'double_value': 'double', 'bool_value': 'boolean',
                  'string_value': 'string', 'integer_array_value': 'integer array',
                  'double_array_value': 'double array', 'bool_array_value': 'boolean array',
                  'string_array_value': 'string array'}[kind]
    assert TYPE_STRINGS[msg.type] == field_type


def test_get_lines_are_ros2cli_labels():
    from ros2_lite.param.api import format_get, parameter_value_from_string
    assert format_get(parameter_value_from_string('3')) == 'Integer value is: 3'
    assert format_get(parameter_value_from_string('4.0')) == 'Double value is: 4.0'
    assert format_get(parameter_value_from_string('on')) == 'Boolean value is: True'
    assert format_get(parameter_value_from_string('exo')) == 'String value is: exo'
    assert format_get(parameter_value_from_string('[1.5]')) == 'Double values are: [1.5]'
    assert format_get(parameter_value_from_string('[no]')) == 'Boolean values are: [False]'
    assert format_get(parameter_value_from_string("['a']")) == "String values are: ['a']"
    assert format_get(parameter_value_from_string('[1, 2]')) == 'Integer values are: [1, 2]'
    assert format_get(parameter_value_from_string('[x]'), hide_type=True) == "['x']"


def test_dump_nests_dotted_names():
    from ros2_lite.param.dump import format_dump
    text = format_dump('/n', [('a.b', 1), ('a.c', [1.5]), ('z', 'x')])
    assert text == '/n:\n  ros__parameters:\n    a:\n      b: 1\n      c:\n      - 1.5\n    z: x\n'


def test_set_refuses_an_integer_beyond_int64():
    result = run_ros2('param', 'set', NODE, 'count', str(2 ** 63))
    assert_one_line_error(result, 'ros2 param set', str(2 ** 63), '64-bit integer')


# -- against the running node ---------------------------------------------------------------

@pytest.fixture(scope='module')
def talker(module_ros_domain_id):
    with param_talker() as process:
        yield process


def test_list_names_and_types(talker):
    plain, typed, prefixed = run_all(
        ['param', 'list', NODE],
        ['param', 'list', 'param_talker', '--param-type'],
        ['param', 'list', NODE, '--param-prefixes', 'controller'])
    for result in (plain, typed, prefixed):
        assert result.returncode == 0, result.stderr
    names = plain.stdout.splitlines()
    assert names == sorted(names)
    for name in ('count', 'gain', 'enabled', 'label', 'joints', 'limits', 'ids',
                 'controller.kp', 'controller.kd', 'use_sim_time'):
        assert f'  {name}' in names
    typed_lines = typed.stdout.splitlines()
    for line in ('  count (type: integer)', '  gain (type: double)',
                 '  enabled (type: boolean)', '  label (type: string)',
                 '  joints (type: string array)', '  limits (type: double array)',
                 '  ids (type: integer array)'):
        assert line in typed_lines
    assert prefixed.stdout == '  controller.kd\n  controller.kp\n'


def test_list_without_a_node_lists_every_node(talker):
    # a fixed spin: retried until discovery within it found the node (it may take a while)
    deadline = time.monotonic() + DEADLINE_S
    while True:
        result = run_ros2('param', 'list', '--spin-time', '1')
        if f'{NODE}:' in result.stdout.splitlines() or time.monotonic() > deadline:
            break
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert f'{NODE}:' in lines
    assert lines[lines.index(f'{NODE}:') + 1:][:2] == ['  controller.kd', '  controller.kp']


def test_get_prints_the_typed_value(talker):
    # the labels of the other types: test_get_lines_are_ros2cli_labels
    names = ['count', 'gain', 'joints', 'ids']
    results = run_all(*[['param', 'get', NODE, name] for name in names],
                      ['param', 'get', 'param_talker', 'controller.kp', '--hide-type'])
    for result in results:
        assert result.returncode == 0, result.stderr
    assert [r.stdout for r in results] == [
        'Integer value is: 3\n',
        'Double value is: 4.0\n',
        "String values are: ['hip', 'knee']\n",
        'Integer values are: [1, 2, 3]\n',
        '10.0\n',
    ]


def test_set_then_get(talker):
    result = run_ros2('param', 'set', NODE, 'label', 'walking')
    assert result.returncode == 0, result.stderr
    assert result.stdout == 'Set parameter successful\n'
    assert run_ros2('param', 'get', NODE, 'label').stdout == 'String value is: walking\n'


def test_the_node_refusing_prints_its_reason(talker):
    wrong_type, rejected = run_all(['param', 'set', NODE, 'count', 'many'],
                                   ['param', 'set', NODE, 'max_torque', '-1.0'])
    assert_one_line_error(wrong_type, 'Setting parameter failed', 'Wrong parameter type',
                          code=1)
    assert_one_line_error(rejected, 'Setting parameter failed: max_torque must not be negative',
                          code=1)
    assert wrong_type.stdout == rejected.stdout == ''
    # the values are unchanged: test_dump_is_a_parameter_file (after this test)


def test_unknown_parameter_is_a_usage_error(talker):
    get, set_ = run_all(['param', 'get', NODE, 'nope'], ['param', 'set', NODE, 'nope', '1'])
    assert_one_line_error(get, 'ros2 param get', 'Parameter not set', "'nope'", NODE)
    assert_one_line_error(set_, 'ros2 param set', 'Setting parameter failed', "'nope'", NODE)


def test_unknown_node_is_a_usage_error(talker):
    results = run_all(['param', 'get', '/nobody', 'count', '--spin-time', '0.5'],
                      ['param', 'set', 'nobody', 'count', '1', '--spin-time', '0.5'],
                      ['param', 'list', '/nobody', '--spin-time', '0.5'],
                      ['param', 'dump', '/nobody', '--spin-time', '0.5'])
    for verb, result in zip(('get', 'set', 'list', 'dump'), results):
        assert_one_line_error(result, f'ros2 param {verb}', "Node not found: '/nobody'",
                              'not discovered within 0.5 s')
        assert result.stdout == ''


def test_dump_is_a_parameter_file(talker):
    result = run_ros2('param', 'dump', 'param_talker')
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f'{NODE}:\n  ros__parameters:\n')
    parameters = yaml.safe_load(result.stdout)[NODE]['ros__parameters']
    assert parameters['count'] == 3             # not 'many' (refused)
    assert parameters['max_torque'] == 30.0     # not -1.0 (refused)
    assert parameters['enabled'] is True
    assert parameters['joints'] == ['hip', 'knee']
    assert parameters['limits'] == [1.5, 2.5]
    assert parameters['ids'] == [1, 2, 3]
    assert parameters['controller'] == {'kp': 10.0, 'kd': 0.5}
    assert parameters['use_sim_time'] is False
