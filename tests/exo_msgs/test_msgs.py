"""exo_msgs: the typed messages match the graph's contract, round-trip, and carry the right hash.

* ``ControllerState``: ``header``, ``joint``, then the step record's fields in
  :data:`exo_control.laws.FIELDS` order (the names of the Float64MultiArray layout label,
  :data:`exo_control.messages.CONTROLLER_STATE_LABEL`), lower-cased as msg field names must be
  (``E_hat`` -> ``e_hat``), every one a float64.
* ``GaitMode``: ``stamp``, ``mode``, ``switch_time``, ``transient_end``; its ``MODE_*``
  constants are :data:`exo_graph.contract.MODES`, in the same order.
* CDR round trip through rclpy's serialize/deserialize (NaN included).
* The RIHS01 type hash in the installed ``share/exo_msgs/msg/<Name>.json`` equals the one the
  class's C type support reports (``_TYPE_SUPPORT``'s ``get_type_hash_func``) and the one rclpy
  puts in the graph for a publisher of the type.
"""

import ctypes
import json
import math
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
import pytest
import rclpy
from rclpy.serialization import deserialize_message, serialize_message

from exo_control.laws import FIELDS
from exo_control.messages import CONTROLLER_STATE_LABEL
from exo_graph import contract
from exo_msgs.msg import ControllerState, GaitMode

STATE_FIELDS = [name.lower() for name in FIELDS]
GAIT_MODE_FIELDS = {'stamp': 'builtin_interfaces/Time', 'mode': 'string',
                    'switch_time': 'double', 'transient_end': 'double'}


def test_controller_state_fields_follow_the_step_record():
    assert CONTROLLER_STATE_LABEL.split(',') == list(FIELDS)  # the layout label: same names
    fields = ControllerState.get_fields_and_field_types()
    assert list(fields) == ['header', 'joint'] + STATE_FIELDS
    assert fields['header'] == 'std_msgs/Header'
    assert fields['joint'] == 'string'
    assert {fields[name] for name in STATE_FIELDS} == {'double'}
    assert len(STATE_FIELDS) == 11 == len(set(STATE_FIELDS))


def test_gait_mode_fields_and_modes():
    assert GaitMode.get_fields_and_field_types() == GAIT_MODE_FIELDS
    assert list(GaitMode.get_fields_and_field_types()) == list(GAIT_MODE_FIELDS)
    assert (GaitMode.MODE_SLOW, GaitMode.MODE_TRANSITION, GaitMode.MODE_FAST) == contract.MODES


def test_controller_state_round_trip():
    values = dict(zip(STATE_FIELDS, (0.1, 0.2, 0.09, 0.19, 0.01, 1e-5, -3e-3, 0.5, -1.25,
                                     42.0, 30.0)))
    msg = ControllerState(joint='left_knee_fe', **values)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 4, 1_000_000
    back = deserialize_message(serialize_message(msg), ControllerState)
    assert back == msg
    assert [getattr(back, name) for name in STATE_FIELDS] == list(values.values())
    assert (back.header.stamp.sec, back.header.stamp.nanosec, back.joint) == \
        (4, 1_000_000, 'left_knee_fe')


@pytest.mark.parametrize('mode', contract.MODES)
def test_gait_mode_round_trip(mode):
    scheduled = mode != 'slow'
    msg = GaitMode(mode=mode, switch_time=4.0 if scheduled else math.nan,
                   transient_end=5.0 if scheduled else math.nan)
    msg.stamp.sec, msg.stamp.nanosec = (4, 1_000_000) if scheduled else (0, 0)
    back = deserialize_message(serialize_message(msg), GaitMode)
    assert (back.mode, back.stamp.sec, back.stamp.nanosec) == \
        (mode, msg.stamp.sec, msg.stamp.nanosec)
    if scheduled:
        assert (back.switch_time, back.transient_end) == (4.0, 5.0)
    else:  # NaN before a switch is scheduled (NaN != NaN: compared by isnan)
        assert math.isnan(back.switch_time) and math.isnan(back.transient_end)


def installed_hash(name: str) -> str:
    path = Path(get_package_share_directory('exo_msgs'), 'msg', f'{name}.json')
    hashes = {h['type_name']: h['hash_string']
              for h in json.loads(path.read_text(encoding='utf-8'))['type_hashes']}
    value = hashes[f'exo_msgs/msg/{name}']
    assert value.startswith('RIHS01_') and len(value) == len('RIHS01_') + 64, value
    return value


class _TypeHash(ctypes.Structure):
    """``rosidl_type_hash_t`` (rosidl_runtime_c/type_hash.h)."""

    _fields_ = [('version', ctypes.c_uint8), ('value', ctypes.c_uint8 * 32)]


_GET_HASH = ctypes.CFUNCTYPE(ctypes.POINTER(_TypeHash), ctypes.c_void_p)


class _MessageTypeSupport(ctypes.Structure):
    """``rosidl_message_type_support_t`` (rosidl_runtime_c/message_type_support_struct.h)."""

    _fields_ = [('typesupport_identifier', ctypes.c_char_p), ('data', ctypes.c_void_p),
                ('func', ctypes.c_void_p), ('get_type_hash_func', _GET_HASH),
                ('get_type_description_func', ctypes.c_void_p),
                ('get_type_description_sources_func', ctypes.c_void_p)]


def type_support_hash(cls) -> str:
    """Return the RIHS hash that ``cls._TYPE_SUPPORT`` (the C type support capsule) reports."""
    cls.__class__.__import_type_support__()
    capsule = cls._TYPE_SUPPORT
    api = ctypes.pythonapi
    api.PyCapsule_GetName.restype, api.PyCapsule_GetName.argtypes = \
        ctypes.c_char_p, [ctypes.py_object]
    api.PyCapsule_GetPointer.restype, api.PyCapsule_GetPointer.argtypes = \
        ctypes.c_void_p, [ctypes.py_object, ctypes.c_char_p]
    pointer = api.PyCapsule_GetPointer(capsule, api.PyCapsule_GetName(capsule))
    support = _MessageTypeSupport.from_address(pointer)
    assert support.typesupport_identifier == b'rosidl_typesupport_c'
    digest = support.get_type_hash_func(pointer).contents
    return f'RIHS{digest.version:02}_{bytes(digest.value).hex()}'


@pytest.mark.parametrize('cls', [ControllerState, GaitMode], ids=lambda c: c.__name__)
def test_installed_type_hash_is_the_type_supports(cls):
    assert type_support_hash(cls) == installed_hash(cls.__name__)


def test_installed_type_hash_is_the_graphs(ros_domain_id):
    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node('exo_msgs_hash_check', context=context)
        try:
            for cls, topic in ((ControllerState, contract.controller_state_topic('left_knee_fe')),
                               (GaitMode, contract.MODE_TOPIC)):
                node.create_publisher(cls, topic, 1)
                infos = node.get_publishers_info_by_topic(topic)
                assert [(i.topic_type, str(i.topic_type_hash)) for i in infos] == \
                    [(f'exo_msgs/msg/{cls.__name__}', installed_hash(cls.__name__))]
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
