"""
Message helpers (the parts of rosidl_runtime_py the CLI needs, which the wheels lack).

* :func:`get_message_class` - ``'std_msgs/msg/String'`` to the Python class;
* :func:`message_to_ordereddict` / :func:`message_to_yaml` - what ``ros2 topic echo`` prints;
* :func:`set_message_fields` - fill a message from a YAML-loaded dict (``ros2 topic pub``).
"""

import array
from collections import OrderedDict
import importlib

import yaml


class SetFieldError(Exception):
    """A value that does not fit a field; ``field_name`` is the dotted path."""

    def __init__(self, field_name: str, reason: str):
        super().__init__(f"Failed to populate field '{field_name}': {reason}")
        self.field_name = field_name
        self.reason = reason


def get_message_class(message_type: str):
    """
    Return the message class of ``'pkg/msg/Name'`` (or ``'pkg/Name'``).

    Raises
    ------
    ValueError
        Malformed name, or no such package or message (the message says which).

    """
    parts = message_type.split('/') if isinstance(message_type, str) else []
    if len(parts) == 2:
        package, name = parts
    elif len(parts) == 3 and parts[1] == 'msg':
        package, _, name = parts
    else:
        raise ValueError(f"The passed message type '{message_type}' is invalid: expected "
                         "'package/msg/Message' (e.g. 'std_msgs/msg/String')")
    if not package or not name:
        raise ValueError(f"The passed message type '{message_type}' is invalid")
    try:
        module = importlib.import_module(f'{package}.msg')
    except ImportError:
        raise ValueError(f"The passed message type '{message_type}' is invalid: package "
                         f"'{package}' has no Python messages installed") from None
    cls = getattr(module, name, None)
    if cls is None or not hasattr(cls, 'get_fields_and_field_types'):
        raise ValueError(f"The passed message type '{message_type}' is invalid: package "
                         f"'{package}' has no message '{name}'")
    return cls


def message_type_name(msg_or_class) -> str:
    """``'std_msgs/msg/String'`` for a message (class or instance)."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    package = cls.__module__.split('.')[0]
    return f'{package}/msg/{cls.__name__}'


def _convert_value(value, *, truncate_length=None, no_arr=False, no_str=False):
    if isinstance(value, bytes):
        if truncate_length is not None and len(value) > truncate_length:
            return ''.join(chr(c) for c in value[:truncate_length]) + '...'
        return ''.join(chr(c) for c in value)
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, array.array):
        value = value.tolist()
    elif type(value).__module__ == 'numpy' and hasattr(value, 'tolist'):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        if no_arr:
            return f'<sequence length: <{len(value)}>>'
        items = list(value)
        truncated = truncate_length is not None and len(items) > truncate_length
        if truncated:
            items = items[:truncate_length]
        items = [_convert_value(v, truncate_length=truncate_length, no_arr=no_arr, no_str=no_str)
                 for v in items]
        return items + ['...'] if truncated else items
    if hasattr(value, '__slots__') and hasattr(value, 'get_fields_and_field_types'):
        return message_to_ordereddict(value, truncate_length=truncate_length, no_arr=no_arr,
                                      no_str=no_str)
    return value


def message_to_ordereddict(msg, *, truncate_length=None, no_arr=False, no_str=False):
    """
    Convert the message to an ordered dict of plain Python values (nested messages too).

    Strings, byte arrays and sequences longer than ``truncate_length`` are cut and end
    with ``'...'``, as in ``ros2 topic echo``.
    """
    out = OrderedDict()
    for field_name in msg.get_fields_and_field_types():
        out[field_name] = _convert_value(getattr(msg, field_name),
                                         truncate_length=truncate_length, no_arr=no_arr,
                                         no_str=no_str)
    return out


class _Dumper(yaml.SafeDumper):
    """Safe YAML dumper that writes OrderedDicts as plain mappings, in order."""


_Dumper.add_representer(
    OrderedDict, lambda dumper, data: dumper.represent_mapping(
        'tag:yaml.org,2002:map', data.items()))


def message_to_yaml(msg, *, truncate_length=None, no_arr=False, no_str=False,
                    flow_style=False) -> str:
    r"""Format the message as YAML, as ``ros2 topic echo`` prints it (``data: hello\n``)."""
    return yaml.dump(
        message_to_ordereddict(msg, truncate_length=truncate_length, no_arr=no_arr,
                               no_str=no_str),
        Dumper=_Dumper, allow_unicode=True, width=2 ** 31 - 1, default_flow_style=flow_style,
        sort_keys=False)


_INTEGER_RANGES = {
    'char': (0, 255), 'octet': (0, 255),
    'int8': (-2 ** 7, 2 ** 7 - 1), 'uint8': (0, 2 ** 8 - 1),
    'int16': (-2 ** 15, 2 ** 15 - 1), 'uint16': (0, 2 ** 16 - 1),
    'int32': (-2 ** 31, 2 ** 31 - 1), 'uint32': (0, 2 ** 32 - 1),
    'int64': (-2 ** 63, 2 ** 63 - 1), 'uint64': (0, 2 ** 64 - 1),
}


def _basic_value(value, type_name: str, path: str):
    if type_name == 'boolean':
        if isinstance(value, bool):
            return value
        raise SetFieldError(path, f'expected true or false, got {value!r}')
    if type_name in ('float', 'double', 'long double'):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise SetFieldError(path, f'expected a number, got {value!r}')
    if type_name in ('char', 'octet') or 'int' in type_name:
        if isinstance(value, bool):
            raise SetFieldError(path, f'expected an integer, got {value!r}')
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if type_name == 'char' and isinstance(value, str) and len(value) == 1:
            value = ord(value)
        if not isinstance(value, int):
            raise SetFieldError(path, f'expected an integer, got {value!r}')
        low, high = _INTEGER_RANGES.get(type_name, (None, None))
        if low is not None and not low <= value <= high:
            raise SetFieldError(path, f'{value} is out of the range of {type_name} '
                                f'[{low}, {high}]')
        return value
    raise SetFieldError(path, f"unsupported field type '{type_name}'")


def _field_value(current, slot_type, value, path: str):
    from rosidl_parser import definition as d
    if isinstance(slot_type, d.NamespacedType):
        sub = type(current)()
        set_message_fields(sub, value, _path=path)
        return sub
    if isinstance(slot_type, d.AbstractNestedType):
        if not isinstance(value, (list, tuple)):
            raise SetFieldError(path, f'expected a list, got {value!r}')
        if isinstance(slot_type, d.Array) and len(value) != slot_type.size:
            raise SetFieldError(path, f'expected {slot_type.size} values, got {len(value)}')
        if isinstance(slot_type, d.BoundedSequence) and len(value) > slot_type.maximum_size:
            raise SetFieldError(path, f'expected at most {slot_type.maximum_size} values, got '
                                f'{len(value)}')
        element_type = slot_type.value_type
        if isinstance(element_type, d.NamespacedType):
            module = importlib.import_module('.'.join(element_type.namespaces))
            element_class = getattr(module, element_type.name)
            items = []
            for index, item in enumerate(value):
                sub = element_class()
                set_message_fields(sub, item, _path=f'{path}[{index}]')
                items.append(sub)
            return items
        return [_field_value(None, element_type, item, f'{path}[{index}]')
                for index, item in enumerate(value)]
    if isinstance(slot_type, d.AbstractGenericString):
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = str(value)
        if not isinstance(value, str):
            raise SetFieldError(path, f'expected a string, got {value!r}')
        limit = getattr(slot_type, 'maximum_size', None)
        if isinstance(limit, int) and len(value) > limit:
            raise SetFieldError(path, f'expected at most {limit} characters, got {len(value)}')
        return value
    if isinstance(slot_type, d.BasicType):
        return _basic_value(value, slot_type.typename, path)
    raise SetFieldError(path, f'unsupported field type {type(slot_type).__name__}')


def set_message_fields(msg, values, *, _path: str = ''):
    """
    Set the fields of ``msg`` from ``values`` (a dict, nested dicts for messages).

    Raises
    ------
    SetFieldError
        Unknown field, or a value of the wrong type or out of range (the message names the
        field).

    """
    if not isinstance(values, dict):
        raise SetFieldError(_path or message_type_name(msg),
                            f'expected a mapping of field values, got {values!r}')
    fields = list(msg.get_fields_and_field_types())
    slot_types = dict(zip(fields, msg.SLOT_TYPES))
    for name, value in values.items():
        path = f'{_path}.{name}' if _path else str(name)
        if name not in slot_types:
            raise SetFieldError(path, f'{message_type_name(msg)} has no such field (fields: '
                                f"{', '.join(fields) if fields else 'none'})")
        new_value = _field_value(getattr(msg, name), slot_types[name], value, path)
        try:
            setattr(msg, name, new_value)
        except (AssertionError, TypeError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else 'value out of range'
            raise SetFieldError(path, f'{value!r} does not fit: {reason}') from None
