"""
A small event-driven launch system, compatible with ROS 2 launch for a subset.

Structure as in launch / launch_ros: entities (:mod:`.actions`, :mod:`.execute_process`,
:mod:`.node`) with keyword-only, type-checked constructors; substitutions and conditions
resolved against a :class:`LaunchContext` (launch configurations, environment); events and
event handlers (:mod:`.events`); a :class:`LaunchService` running the event loop
(``run() -> int``); the YAML front end (:mod:`.frontend`) and the ``ros2 launch`` helpers
(:mod:`.api`).
"""

from ros2_lite.launch.actions import Action
from ros2_lite.launch.actions import DeclareLaunchArgument
from ros2_lite.launch.actions import EmitEvent
from ros2_lite.launch.actions import GroupAction
from ros2_lite.launch.actions import LaunchDescription
from ros2_lite.launch.actions import LogInfo
from ros2_lite.launch.actions import OpaqueFunction
from ros2_lite.launch.actions import RegisterEventHandler
from ros2_lite.launch.actions import SetLaunchConfiguration
from ros2_lite.launch.actions import Shutdown
from ros2_lite.launch.conditions import IfCondition
from ros2_lite.launch.conditions import UnlessCondition
from ros2_lite.launch.errors import LaunchArgumentError
from ros2_lite.launch.errors import LaunchError
from ros2_lite.launch.errors import LaunchFileError
from ros2_lite.launch.errors import SubstitutionFailure
from ros2_lite.launch.execute_process import ExecuteProcess
from ros2_lite.launch.launch_context import LaunchContext
from ros2_lite.launch.launch_service import LaunchService
from ros2_lite.launch.logging import LaunchLog
from ros2_lite.launch.node import Node
from ros2_lite.launch.node import ParameterValue

__all__ = [
    'Action', 'DeclareLaunchArgument', 'EmitEvent', 'ExecuteProcess', 'GroupAction',
    'IfCondition', 'LaunchArgumentError', 'LaunchContext', 'LaunchDescription', 'LaunchError',
    'LaunchFileError', 'LaunchLog', 'LaunchService', 'LogInfo', 'Node', 'OpaqueFunction',
    'ParameterValue', 'RegisterEventHandler', 'SetLaunchConfiguration', 'Shutdown',
    'SubstitutionFailure', 'UnlessCondition',
]
