"""
exo_bag: rosbag2-compatible MCAP bags (ROS 2 Jazzy), the recorder, the player and ``ros2 bag``.

Modules (storage, API and command line kept apart as in rosbag2):

* :mod:`exo_bag.writer` — :class:`BagWriter` (the project's own MCAP writer), :func:`check_output`
* :mod:`exo_bag.reader` — :func:`open_bag` / :class:`BagReader` (through the ``mcap`` library)
* :mod:`exo_bag.recovery` — :func:`recover`: every complete chunk of a crashed recording
* :mod:`exo_bag.info` — :func:`format_info`, the text of ``ros2 bag info``
* :mod:`exo_bag.metadata` — rosbag2's BagMetadata (``metadata.yaml``, ``custom_data``)
* :mod:`exo_bag.qos_yaml` — QoS profiles <-> ``offered_qos_profiles`` YAML
* :mod:`exo_bag.interfaces` — type names, classes, ``ros2msg`` definitions, type hashes
* :mod:`exo_bag.cdr` — wire-exact CDR of rclpy-serialized messages
* :mod:`exo_bag.records` — MCAP record constants, encoding and parsing
* :mod:`exo_bag.recorder`, :mod:`exo_bag.player` — the ``recorder`` and ``player`` executables
* :mod:`exo_bag.verb` — the ``ros2 bag`` verb (``ros2_lite.verb`` entry point)

The names below are the public API; the recorder, player and verb are imported on their own
(they need rclpy).
"""

from exo_bag.errors import BagError, BagWriteError
from exo_bag.info import format_info
from exo_bag.interfaces import message_class, message_definition, type_hash, type_name_of
from exo_bag.qos_yaml import qos_from_yaml, qos_profiles_yaml
from exo_bag.reader import BagMessage, BagReader, open_bag, TopicInfo
from exo_bag.records import COMPRESSIONS
from exo_bag.recovery import recover, RecoverStats
from exo_bag.writer import BagWriter, check_output

__all__ = [
    'BagError', 'BagMessage', 'BagReader', 'BagWriteError', 'BagWriter', 'COMPRESSIONS',
    'RecoverStats', 'TopicInfo', 'check_output', 'format_info', 'message_class',
    'message_definition', 'open_bag', 'qos_from_yaml', 'qos_profiles_yaml', 'recover',
    'type_hash', 'type_name_of',
]
