"""``ros2 node info`` against a running node (tests/tools/param_talker.py, in ``/exo``).

The command waits for the node by discovery (``--spin-time`` bounds it), then for its
endpoints; nothing here sleeps. The node must end with exit code 0 on SIGINT.
"""

import time

import pytest

from ros2cli import assert_one_line_error, DEADLINE_S, param_talker, run_all

pytestmark = pytest.mark.integration

NODE = '/exo/param_talker'
EXPECTED = f'''{NODE}
  Subscribers:
    /exo/command: std_msgs/msg/String
  Publishers:
    /exo/torque: std_msgs/msg/Float64
    /parameter_events: rcl_interfaces/msg/ParameterEvent
    /rosout: rcl_interfaces/msg/Log
  Service Servers:
    /exo/param_talker/describe_parameters: rcl_interfaces/srv/DescribeParameters
    /exo/param_talker/get_parameter_types: rcl_interfaces/srv/GetParameterTypes
    /exo/param_talker/get_parameters: rcl_interfaces/srv/GetParameters
    /exo/param_talker/get_type_description: type_description_interfaces/srv/GetTypeDescription
    /exo/param_talker/list_parameters: rcl_interfaces/srv/ListParameters
    /exo/param_talker/set_parameters: rcl_interfaces/srv/SetParameters
    /exo/param_talker/set_parameters_atomically: rcl_interfaces/srv/SetParametersAtomically
    /exo/reset: std_srvs/srv/Trigger
  Service Clients:
    /exo/calibrate: std_srvs/srv/Empty
  Action Servers:

  Action Clients:

'''


@pytest.fixture(scope='module')
def talker(module_ros_domain_id):
    with param_talker('-r', '__ns:=/exo') as process:
        yield process


def test_node_info_lists_every_endpoint_by_kind(talker):
    full, relative, unknown = run_all(['node', 'info', NODE], ['node', 'info', 'exo/param_talker'],
                                      ['node', 'info', '/exo/nobody', '--spin-time', '0.5'])
    deadline = time.monotonic() + DEADLINE_S
    while full.stdout != EXPECTED and time.monotonic() < deadline:
        full = run_all(['node', 'info', NODE])[0]  # discovery was slow: ask again
    for result in (full, relative):
        assert result.returncode == 0, result.stderr
        assert result.stderr == ''
    assert full.stdout == EXPECTED
    assert relative.stdout.startswith(f'{NODE}\n  Subscribers:\n    /exo/command: ')
    assert_one_line_error(unknown, 'ros2 node info', "Unable to find node '/exo/nobody'",
                          'not discovered within 0.5 s')
    assert unknown.stdout == ''
