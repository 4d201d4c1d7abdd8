"""``ros2 interface show``: definitions from the ament index, nested types expanded by tabs.

No ROS graph: the files come from the installed share/ folders (the venv's ROS wheels) and
from a fake package (``fake_prefix``) for an action and same-package field types.
"""

import os

from ros2_lite.ament import get_package_share_directory

JOINT_STATE_FIELDS = [
    'std_msgs/Header header',
    '\tbuiltin_interfaces/Time stamp',
    '\t\tint32 sec',
    '\t\tuint32 nanosec',
    '\tstring frame_id',
    '',
    'string[] name',
    'float64[] position',
    'float64[] velocity',
    'float64[] effort',
]


def share_file(package, relative):
    with open(os.path.join(get_package_share_directory(package), relative),
              encoding='utf-8') as stream:
        return [line.rstrip() for line in stream]


def test_show_keeps_the_file_and_expands_nested_types(ros2):
    result = ros2.run('interface', 'show', 'sensor_msgs/msg/JointState')
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    own = share_file('sensor_msgs', 'msg/JointState.msg')
    header = own.index('std_msgs/Header header')
    assert lines[:header] == own[:header]            # the comments, as written
    assert lines[header:] == JOINT_STATE_FIELDS      # nested: without comments, tab-indented
    assert result.stderr == ''


def test_no_comments(ros2):
    result = ros2.run('interface', 'show', '--no-comments', 'sensor_msgs/msg/JointState')
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [line for line in JOINT_STATE_FIELDS if line]


def test_all_comments_keeps_the_nested_ones(ros2):
    result = ros2.run('interface', 'show', '--all-comments', 'std_msgs/msg/Header')
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    stamp = lines.index('builtin_interfaces/Time stamp')
    time_lines = share_file('builtin_interfaces', 'msg/Time.msg')
    assert lines[stamp + 1:stamp + 1 + len(time_lines)] == [
        '\t' + line if line else '' for line in time_lines]


def test_service_and_stdin(ros2):
    result = ros2.run('interface', 'show', '-', '--no-comments',
                      input='rcl_interfaces/srv/GetParameters\n')
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert lines[:3] == ['string[] names', '---', 'ParameterValue[] values']
    assert lines[3:5] == ['\tuint8 type', '\tbool bool_value']
    assert lines[-1] == '\tstring[] string_array_value'


def test_action_with_same_package_types_and_trailing_comments(ros2, fake_prefix):
    fake_prefix.add_package('fake_exo')
    fake_prefix.add_share_file('fake_exo', 'msg/Target.msg',
                               '# where to go\nfloat64 angle  # rad\nuint8 MODE_FAST=1  # fast\n')
    fake_prefix.add_share_file('fake_exo', 'action/Move.action',
                               '# A move.\nTarget[2] goals\n---\nbool ok\n---\n'
                               'fake_exo/Target current # now\n')
    result = ros2.run('interface', 'show', 'fake_exo/action/Move')
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        '# A move.', 'Target[2] goals', '\tfloat64 angle', '\tuint8 MODE_FAST=1', '---',
        'bool ok', '---', 'fake_exo/Target current # now', '\tfloat64 angle',
        '\tuint8 MODE_FAST=1']
    result = ros2.run('interface', 'show', '--no-comments', 'fake_exo/action/Move')
    assert 'fake_exo/Target current' in result.stdout.splitlines()


def test_unknown_interfaces_are_usage_errors(ros2):
    cases = [
        ('std_msgs/msg/Nope', ["Unknown interface 'std_msgs/msg/Nope'", 'msg/Nope.msg']),
        ('nope_msgs/msg/X', ["Unknown interface 'nope_msgs/msg/X'", "package 'nope_msgs'",
                             'not found']),
        ('JointState', ["Invalid name 'JointState'", 'three parts']),
        ('std_msgs/foo/String', ["Invalid name 'std_msgs/foo/String'", 'msg, srv, action']),
    ]
    for identifier, fragments in cases:
        result = ros2.run('interface', 'show', identifier)
        ros2.assert_one_line_error(result, 'ros2 interface show', *fragments)
        assert result.stdout == ''
