"""Test fixture: a ROS node with typed parameters, a publisher, a subscription and services.

``param_talker.py [--ros-args ...]``: node ``param_talker`` (rename or move it with ROS
arguments) with the parameters below; publishes std_msgs/Float64 on ``torque`` (reliable,
transient local, depth 7), subscribes to std_msgs/String on ``command`` (best effort, depth 3),
serves std_srvs/Trigger on ``reset`` and is a client of std_srvs/Empty on ``calibrate``.
``max_torque`` refuses negative values (its reason: ``max_torque must not be negative``).
Prints ``ready`` once everything exists; ends cleanly (exit 0) on SIGINT.
"""

import sys

import rclpy
from rcl_interfaces.msg import SetParametersResult
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, String
from std_srvs.srv import Empty, Trigger

TORQUE_QOS = QoSProfile(depth=7, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
COMMAND_QOS = QoSProfile(depth=3, reliability=ReliabilityPolicy.BEST_EFFORT)

PARAMETERS = {
    'count': 3,
    'gain': 4.0,
    'enabled': True,
    'label': 'exo',
    'joints': ['hip', 'knee'],
    'limits': [1.5, 2.5],
    'ids': [1, 2, 3],
    'controller.kp': 10.0,
    'controller.kd': 0.5,
    'max_torque': 30.0,
}


class ParamTalker(Node):

    def __init__(self):
        super().__init__('param_talker')
        for name, value in PARAMETERS.items():
            self.declare_parameter(name, value)
        self.add_on_set_parameters_callback(self.check)
        self.publisher = self.create_publisher(Float64, 'torque', TORQUE_QOS)
        self.publisher.publish(Float64(data=1.5))
        self.create_subscription(String, 'command', lambda msg: None, COMMAND_QOS)
        self.create_service(Trigger, 'reset', self.reset)
        self.create_client(Empty, 'calibrate')

    def check(self, parameters):
        for parameter in parameters:
            if parameter.name == 'max_torque' and parameter.value < 0:
                return SetParametersResult(successful=False,
                                           reason='max_torque must not be negative')
        return SetParametersResult(successful=True)

    def reset(self, request, response):
        response.success = True
        return response


def main(args=None):
    rclpy.init(args=args)
    try:
        node = ParamTalker()
        print('ready', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
