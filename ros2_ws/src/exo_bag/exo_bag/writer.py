"""Read and write rosbag2-compatible MCAP bags (ROS 2 Jazzy's ``rosbag2_storage_mcap`` format).

One module serves every writer and reader of the project: the in-process experiment, the graph's
``recorder`` node and the ``ros2 bag`` verbs. The MCAP records are written by this module itself
(the ``mcap`` package's Python writer costs several microseconds per message, too slow for the
recorder's ~22 kHz of small messages); the files are read back and checked by the independent
``mcap``, ``mcap-ros2-support`` and ``rosbags`` readers in the tests.

What is written, matching rosbag2 Jazzy:

* Header profile ``ros2``; chunked data section (``zstd`` by default, ``lz4`` or none), one
  Message Index record per channel after each chunk; on close a ``rosbag2`` Metadata record
  (``serialized_metadata``), Data End, and a summary: Schema and Channel records repeated,
  Statistics, Chunk Indexes, Metadata Indexes, Summary Offsets; the footer carries the summary CRC.
* Schema: name = full type (``sensor_msgs/msg/JointState``), encoding ``ros2msg``, data = the
  type's ``.msg`` text followed, for each dependency not yet emitted (depth first, dependencies
  of one file in sorted order), by a line of 80 ``=``, a line ``MSG: pkg/Type`` spelled as the
  field type is written in the ``.msg`` file (``std_msgs/Header``) and that type's text; this is
  the algorithm of rosbag2_cpp's ``LocalMessageDefinitionSource`` (``.idl`` fallback included).
* Channel: message encoding ``cdr``; metadata ``offered_qos_profiles`` (rosbag2's YAML, metadata
  version 9: string enums, durations as ``{sec, nsec}``) and ``topic_type_hash`` (``RIHS01_...``).
* Message: log time = receive time, publish time = source timestamp, sequence = publication
  sequence number (32 bits).
* A bag is a folder ``DIR/`` holding ``DIR_0.mcap`` and, on clean close, ``metadata.yaml``
  (``rosbag2_bagfile_information`` version 9); a bare ``*.mcap`` path writes only that file.

Deliberate differences from rosbag2: ``wstring`` counts as a primitive when dependencies are
looked for (rosbag2 would look for a message named ``pkg/wstring`` and fall back to IDL), and
the chunk CRC is written (rosbag2 sets ``noChunkCRC``), so that :func:`recover` can tell a
damaged chunk from a good one.
"""

import glob
import heapq
import importlib
import importlib.util
import json
import os
import re
import struct
import sys
import zlib
from typing import Dict, Iterable, Iterator, List, NamedTuple, Optional, Tuple

import yaml

__all__ = [
    'BagError', 'BagMessage', 'BagReader', 'BagWriter', 'RecoverStats', 'TopicInfo',
    'check_output', 'format_info', 'message_class', 'message_definition', 'open_bag', 'qos_from_yaml',
    'qos_profiles_yaml',
    'recover', 'type_hash', 'type_name_of',
]

#: Writer identification stored in the MCAP header (free-form field of the MCAP spec).
LIBRARY = 'exo_control.bag 0.1 (rosbag2_storage_mcap compatible)'
#: MCAP header profile required by the ros2 profile of the MCAP spec.
PROFILE = 'ros2'
#: rosbag2 metadata version written (ROS 2 Jazzy).
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
STORAGE_ID = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
COMPRESSIONS = ('zstd', 'lz4', 'none')
#: zstd level for chunk compression (zstd's own default).
ZSTD_LEVEL = 3

MAGIC = b'\x89MCAP0\r\n'
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
_OP_CHUNK, _OP_MESSAGE_INDEX, _OP_CHUNK_INDEX = 0x06, 0x07, 0x08
_OP_STATISTICS, _OP_METADATA, _OP_METADATA_INDEX = 0x0B, 0x0C, 0x0D
_OP_SUMMARY_OFFSET, _OP_DATA_END = 0x0E, 0x0F

_PREFIX = struct.Struct('<BQ')
_MSG_HEADER = struct.Struct('<BQHIQQ')  # opcode, length, channel, sequence, log, publish
_MSG_HEADER_LEN = 22  # channel .. publish_time
_QQ = struct.Struct('<QQ')
_U16 = struct.Struct('<H')
_U32 = struct.Struct('<I')
_U64 = struct.Struct('<Q')
_FOOTER_LEN = 9 + 20
_U64_MAX = 2 ** 64 - 1

_DEFINITION_DELIMITER = '=' * 80 + '\n'
# rosbag2_cpp local_message_definition_source.cpp: field types of a .msg, includes of a .idl
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE_RE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_RE = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')


class BagError(Exception):
    """A bag cannot be written or read; the message is one line naming the path and the problem."""


class TopicInfo(NamedTuple):
    """One topic of a bag: name, full type, message count, offered QoS (YAML) and type hash."""

    name: str
    type: str
    count: int
    qos_yaml: str
    type_hash: str


class BagMessage(NamedTuple):
    """One recorded message: raw CDR ``data`` with receive (log) and source (publish) stamps."""

    topic: str
    type: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


class RecoverStats(NamedTuple):
    """What :func:`recover` got out of a bag.

    ``complete`` is true when the source already had a clean end (nothing was lost);
    ``reason`` says where reading stopped; ``dropped_bytes`` is the unreadable tail.
    """

    messages: int
    topics: int
    chunks: int
    complete: bool
    dropped_bytes: int
    reason: str


# --------------------------------------------------------------------------------------------
# Types, message definitions, type hashes
# --------------------------------------------------------------------------------------------

def _split_type(type_name: str) -> Tuple[str, str, str]:
    match = _TYPE_RE.match(type_name)
    if not match:
        raise BagError(f'{type_name!r}: not a ROS interface type name (pkg/msg/Type)')
    pkg, namespace, name = match.groups()
    return pkg, namespace or 'msg', name


def _full_type(type_name: str) -> str:
    pkg, namespace, name = _split_type(type_name)
    return f'{pkg}/{namespace}/{name}'


def type_name_of(msg_or_class) -> str:
    """Full type name (``pkg/msg/Type``) of a generated ROS message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    parts = cls.__module__.split('.')
    if len(parts) < 2:
        raise BagError(f'{cls!r}: not a generated ROS message class')
    return f'{parts[0]}/{parts[1]}/{cls.__name__}'


def message_class(type_name: str):
    """The generated Python class of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``)."""
    pkg, namespace, name = _split_type(type_name)
    try:
        module = importlib.import_module(f'{pkg}.{namespace}')
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise BagError(f'{type_name}: message type is not installed') from None


def _share_dir(pkg: str) -> Optional[str]:
    """``share/<pkg>`` of an installed ROS package (ament index first, then the Python prefix)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return get_package_share_directory(pkg)
    except Exception:  # PackageNotFoundError, or no ament index at all
        pass
    candidates = [os.path.join(sys.prefix, 'share', pkg)]
    try:
        spec = importlib.util.find_spec(pkg)
    except (ImportError, ValueError):
        spec = None
    if spec is not None and spec.submodule_search_locations:
        here = os.path.abspath(list(spec.submodule_search_locations)[0])
        for _ in range(5):  # <prefix>/lib/pythonX.Y/site-packages/<pkg>
            here = os.path.dirname(here)
            candidates.append(os.path.join(here, 'share', pkg))
    for candidate in candidates:
        if os.path.isdir(candidate):
            return candidate
    return None


def _interface_file(type_name: str, extension: str) -> Optional[str]:
    pkg, namespace, name = _split_type(type_name)
    share = _share_dir(pkg)
    if share is None:
        return None
    path = os.path.join(share, namespace, name + extension)
    return path if os.path.isfile(path) else None


def _definition_dependencies(text: str, extension: str, package: str) -> List[str]:
    deps = set()
    if extension == '.msg':
        for match in _MSG_FIELD_TYPE_RE.finditer(text):
            field_type = match.group(1)
            if field_type in _PRIMITIVE_TYPES:
                continue
            deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
    else:
        deps.update(match.group(1) for match in _IDL_INCLUDE_RE.finditer(text))
    return sorted(deps)


def _complete_definition(type_name: str, extension: str) -> str:
    marker = 'MSG: ' if extension == '.msg' else 'IDL: '
    seen = set()
    texts: Dict[str, str] = {}

    def load(name: str) -> str:
        if name not in texts:
            path = _interface_file(name, extension)
            if path is None:
                raise FileNotFoundError(name)
            with open(path, encoding='utf-8') as stream:
                texts[name] = stream.read()
        return texts[name]

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'{type_name}: message definition nests too deep')
        text = load(name)
        result = text
        for dep in _definition_dependencies(text, extension, _split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += ('\n' + _DEFINITION_DELIMITER + marker + dep + '\n'
                           + append(dep, depth - 1))
        return result

    root = append(type_name, 50)
    if extension == '.idl':
        root = _DEFINITION_DELIMITER + marker + type_name + '\n' + root
    return root


def _definition_with_encoding(type_name: str) -> Tuple[str, str]:
    full = _full_type(type_name)
    try:
        return 'ros2msg', _complete_definition(full, '.msg')
    except FileNotFoundError:
        pass
    try:
        return 'ros2idl', _complete_definition(full, '.idl')
    except FileNotFoundError as err:
        raise BagError(f'{full}: no .msg or .idl definition installed (missing {err})') from None


def message_definition(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``type_name`` as rosbag2 Jazzy stores it.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Type`` (or ``pkg/Type``).

    Returns
    -------
    str
        The type's ``.msg`` text, then each dependency once (transitively, depth first), each
        preceded by a line of 80 ``=`` and a line ``MSG: pkg/Type``.

    Raises
    ------
    BagError
        If the type or one of its dependencies has no installed ``.msg`` file.
    """
    encoding, text = _definition_with_encoding(type_name)
    if encoding != 'ros2msg':
        raise BagError(f'{_full_type(type_name)}: no .msg definition installed (IDL only)')
    return text


def type_hash(type_name: str) -> Optional[str]:
    """The ``RIHS01_...`` type description hash of an installed type, or None if not found.

    Read from the type description (``share/<pkg>/msg/<Type>.json``) that rosidl generates
    along with the type support; it is the hash DDS discovery reports for that type.
    """
    path = _interface_file(_full_type(type_name), '.json')
    if path is None:
        return None
    try:
        with open(path, encoding='utf-8') as stream:
            hashes = json.load(stream).get('type_hashes', [])
    except (OSError, ValueError):
        return None
    full = _full_type(type_name)
    for entry in hashes:
        if entry.get('type_name') == full:
            return entry.get('hash_string') or None
    return None


_installed_type_hash = type_hash  # BagWriter.add_topic has a parameter of the same name


# --------------------------------------------------------------------------------------------
# Wire-exact CDR (rclpy's serialize_message leaves junk in padding and after the end;
# a recorder in another process receives exact CDR zero-padded to 4 bytes)
# --------------------------------------------------------------------------------------------

_PRIMITIVE_SIZES = {'boolean': 1, 'octet': 1, 'char': 1, 'int8': 1, 'uint8': 1, 'int16': 2,
                    'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4, 'int64': 8, 'uint64': 8,
                    'double': 8}
_PRIM, _STR, _PRIM_SEQ, _STR_SEQ, _NESTED, _NESTED_SEQ = range(6)


def _cdr_plan(cls, depth: int = 0) -> tuple:
    """Field-by-field layout of a generated message class for :func:`_cdr_normalized`."""
    from rosidl_parser import definition as d
    if depth > 32:
        raise ValueError('message nests too deep')
    plan = []
    for slot in cls.SLOT_TYPES:
        count, is_seq, element = 1, False, slot
        if isinstance(slot, d.Array):
            count, element = slot.size, slot.value_type
        elif isinstance(slot, d.AbstractSequence):
            is_seq, element = True, slot.value_type
        if isinstance(element, d.BasicType):
            size = _PRIMITIVE_SIZES.get(element.typename)
            if size is None:
                raise ValueError(f'unsupported primitive {element.typename}')
            plan.append((_PRIM_SEQ, size, 0) if is_seq else (_PRIM, size, count))
        elif isinstance(element, d.AbstractWString):
            raise ValueError('wstring')
        elif isinstance(element, d.AbstractString):
            plan.append((_STR_SEQ, 0, 0) if is_seq else (_STR, 0, count))
        elif isinstance(element, d.NamespacedType):
            sub = _cdr_plan(message_class('/'.join(element.namespaces + [element.name])),
                            depth + 1)
            plan.append((_NESTED_SEQ, sub, 0) if is_seq else (_NESTED, sub, count))
        else:
            raise ValueError(f'unsupported field type {element!r}')
    if not plan:  # empty structures carry one uint8 member
        plan.append((_PRIM, 1, 1))
    return tuple(plan)


def _cdr_walk(plan, buf, pos: int, u32, max_align: int, fix) -> int:
    """End offset of ``plan`` read from ``buf`` at ``pos``; zero the padding in ``fix``."""
    for kind, arg, count in plan:
        if kind == _PRIM:
            align = arg if arg < max_align else max_align
            pad = -pos % align
            if pad:
                fix[pos:pos + pad] = _ZEROS[:pad]
            pos += pad + arg * count
        elif kind == _STR:
            for _ in range(count):
                pad = -pos % 4
                if pad:
                    fix[pos:pos + pad] = _ZEROS[:pad]
                pos += pad
                pos += 4 + u32(buf, pos)[0]
        elif kind == _PRIM_SEQ or kind == _STR_SEQ or kind == _NESTED_SEQ:
            pad = -pos % 4
            if pad:
                fix[pos:pos + pad] = _ZEROS[:pad]
            pos += pad
            n = u32(buf, pos)[0]
            pos += 4
            if n > len(buf):
                raise ValueError('sequence length beyond the data')
            if kind == _PRIM_SEQ:
                if n:
                    align = arg if arg < max_align else max_align
                    pad = -pos % align
                    if pad:
                        fix[pos:pos + pad] = _ZEROS[:pad]
                    pos += pad + arg * n
            elif kind == _STR_SEQ:
                for _ in range(n):
                    pad = -pos % 4
                    if pad:
                        fix[pos:pos + pad] = _ZEROS[:pad]
                    pos += pad
                    pos += 4 + u32(buf, pos)[0]
            else:
                for _ in range(n):
                    pos = _cdr_walk(arg, buf, pos, u32, max_align, fix)
        else:  # _NESTED
            for _ in range(count):
                pos = _cdr_walk(arg, buf, pos, u32, max_align, fix)
        if pos > len(buf):
            raise ValueError('data too short')
    return pos


def _cdr_normalized(data: bytes, plan, compiled=None) -> bytes:
    """``data`` as a subscriber in another process receives it from Fast DDS.

    That is: cut to the exact CDR length, alignment padding zeroed, then zero-padded to a
    multiple of 4 bytes (the RTPS serialized payload; the encapsulation options stay 0).

    ``compiled`` is ``_compile_cdr(plan)``, used for CDR (the ROS 2 default encapsulation).
    """
    kind = data[1] if len(data) >= 4 and data[0] == 0 else -1
    if kind in (0, 1):        # CDR big/little endian
        max_align = 8
    elif kind in (6, 7):      # plain CDR2
        max_align = 4
        compiled = None
    else:
        raise ValueError('unknown CDR encapsulation')
    u32 = _U32_LE if kind % 2 else _U32_BE
    payload = bytearray(memoryview(data)[4:])
    if compiled is not None:
        end = compiled(payload, payload, u32)
    else:
        end = _cdr_walk(plan, payload, 0, u32, max_align, payload)
    del payload[end:]
    payload += _ZEROS[:-end % 4]  # DDS pads the serialized payload to 4 bytes with zeros
    return bytes(data[:4]) + payload


_U32_LE = struct.Struct('<I').unpack_from
_U32_BE = struct.Struct('>I').unpack_from


_ZEROS = bytes(8)


def _compile_cdr(plan):
    """A straight-line Python function doing what :func:`_cdr_walk` does, for CDR (align <= 8).

    The position is tracked at generation time as a residue modulo a power of two, so padding
    that is known in advance (most of a message's fields) costs nothing at run time.
    """
    lines = ['def walk(buf, fix, u32):', '    pos = 0']
    names = iter(range(1 << 30))
    unknown = (0, 1)

    def emit(depth, text):
        lines.append('    ' * depth + text)

    def align(depth, a, state):
        res, mod = state
        if a <= 1:
            return state
        if a <= mod:
            pad = -res % a
            if pad:
                emit(depth, f'fix[pos:pos + {pad}] = Z[:{pad}]')
                emit(depth, f'pos += {pad}')
            return ((res + pad) % mod, mod)
        emit(depth, f'p = -pos % {a}')
        emit(depth, 'if p:')
        emit(depth + 1, 'fix[pos:pos + p] = Z[:p]')
        emit(depth + 1, 'pos += p')
        return (0, a)

    def count_var(depth):
        n = f'n{next(names)}'
        emit(depth, f'{n} = u32(buf, pos)[0]')
        emit(depth, 'pos += 4')
        emit(depth, f'if {n} > len(buf):')
        emit(depth + 1, 'raise ValueError("sequence beyond the data")')
        return n

    def fields(sub, depth, state):
        for kind, arg, count in sub:
            if kind == _PRIM:
                state = align(depth, min(arg, 8), state)
                emit(depth, f'pos += {arg * count}')
                state = ((state[0] + arg * count) % state[1], state[1])
            elif kind == _STR:
                for _ in range(count):
                    align(depth, 4, state)
                    emit(depth, 'pos += 4 + u32(buf, pos)[0]')
                    state = unknown
            elif kind == _NESTED:
                for _ in range(count):
                    state = fields(arg, depth, state)
            else:
                state = align(depth, 4, state)
                n = count_var(depth)
                emit(depth, f'for _ in range({n}):' if kind != _PRIM_SEQ else f'if {n}:')
                if kind == _PRIM_SEQ:
                    align(depth + 1, min(arg, 8), ((state[0] + 4) % state[1], state[1]))
                    emit(depth + 1, f'pos += {arg} * {n}')
                elif kind == _STR_SEQ:
                    align(depth + 1, 4, unknown)
                    emit(depth + 1, 'pos += 4 + u32(buf, pos)[0]')
                else:
                    emit(depth + 1, 'pass')
                    fields(arg, depth + 1, unknown)
                state = unknown
        return state

    fields(plan, 1, (0, 8))
    emit(1, 'if pos > len(buf):')
    emit(2, 'raise ValueError("data too short")')
    emit(1, 'return pos')
    namespace = {'Z': _ZEROS}
    exec('\n'.join(lines), namespace)  # noqa: S102 - source generated from the message layout
    return namespace['walk']


# --------------------------------------------------------------------------------------------
# QoS profiles <-> rosbag2 YAML
# --------------------------------------------------------------------------------------------

_HISTORY = {0: 'system_default', 1: 'keep_last', 2: 'keep_all'}
_RELIABILITY = {0: 'system_default', 1: 'reliable', 2: 'best_effort', 4: 'best_available'}
_DURABILITY = {0: 'system_default', 1: 'transient_local', 2: 'volatile', 4: 'best_available'}
_LIVELINESS = {0: 'system_default', 1: 'automatic', 3: 'manual_by_topic', 5: 'best_available'}
_UNKNOWN = {'history': 3, 'reliability': 3, 'durability': 3, 'liveliness': 4}
_POLICY_NAMES = {'history': _HISTORY, 'reliability': _RELIABILITY,
                 'durability': _DURABILITY, 'liveliness': _LIVELINESS}
_DURATION_FIELDS = ('deadline', 'lifespan', 'liveliness_lease_duration')
_INFINITE_NS = 2 ** 63 - 1
# Foxy-era "infinite" durations rosbag2 maps to RMW_DURATION_INFINITE when reading
_FOXY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF), (9223372036, 854775807)}


def _policy_value(kind: str, value) -> str:
    return _POLICY_NAMES[kind].get(int(value), 'unknown')


def _qos_entries(profile) -> list:
    """rosbag2's ordered (key, value) pairs of one profile; durations as (sec, nsec)."""
    entries = [('history', _policy_value('history', profile.history)),
               ('depth', int(profile.depth)),
               ('reliability', _policy_value('reliability', profile.reliability)),
               ('durability', _policy_value('durability', profile.durability))]
    for field in ('deadline', 'lifespan'):
        entries.append((field, divmod(int(getattr(profile, field).nanoseconds), 1_000_000_000)))
    entries.append(('liveliness', _policy_value('liveliness', profile.liveliness)))
    entries.append(('liveliness_lease_duration',
                    divmod(int(profile.liveliness_lease_duration.nanoseconds), 1_000_000_000)))
    entries.append(('avoid_ros_namespace_conventions',
                    'true' if profile.avoid_ros_namespace_conventions else 'false'))
    return entries


def _qos_block(profiles, indent: int) -> List[str]:
    """Block-sequence lines (yaml-cpp layout) for ``profiles`` at ``indent`` spaces."""
    pad = ' ' * indent
    lines = []
    for profile in profiles:
        first = True
        for key, value in _qos_entries(profile):
            lead = pad + ('- ' if first else '  ')
            first = False
            if isinstance(value, tuple):
                lines.append(f'{lead}{key}:')
                lines.append(f'{pad}    sec: {value[0]}')
                lines.append(f'{pad}    nsec: {value[1]}')
            else:
                lines.append(f'{lead}{key}: {value}')
    return lines


def qos_profiles_yaml(profiles) -> str:
    """The ``offered_qos_profiles`` string rosbag2 Jazzy writes for a list of QoS profiles.

    Parameters
    ----------
    profiles : iterable of rclpy.qos.QoSProfile
        E.g. ``[info.qos_profile for info in node.get_publishers_info_by_topic(topic)]``.

    Returns
    -------
    str
        yaml-cpp's dump of the sequence (no trailing newline), ``[]`` when empty.
    """
    lines = _qos_block(list(profiles), 0)
    return '\n'.join(lines) if lines else '[]'


def _policy_from_yaml(kind: str, value):
    if isinstance(value, bool):
        raise ValueError(f'{kind}: {value!r}')
    if isinstance(value, int):  # metadata version <= 8 stored the enum values
        return value
    text = str(value).strip().lower()
    for number, name in _POLICY_NAMES[kind].items():
        if name == text:
            return number
    if text == 'unknown':
        return _UNKNOWN[kind]
    raise ValueError(f'{kind}: {value!r}')


def _duration_ns(value) -> int:
    if isinstance(value, dict):
        sec, nsec = int(value.get('sec', 0)), int(value.get('nsec', 0))
    else:
        raise ValueError(f'duration: {value!r}')
    if (sec, nsec) in _FOXY_INFINITE:
        return _INFINITE_NS
    return min(sec * 1_000_000_000 + nsec, _INFINITE_NS)


def _qos_dicts(text) -> List[dict]:
    if text is None or (isinstance(text, str) and not text.strip()):
        return []
    data = yaml.safe_load(text) if isinstance(text, str) else text
    if data is None:
        return []
    if not isinstance(data, list) or not all(isinstance(item, dict) for item in data):
        raise ValueError('offered_qos_profiles is not a list of profiles')
    return data


def qos_from_yaml(text) -> list:
    """Parse rosbag2's ``offered_qos_profiles`` (version 9 strings or version 8 integers).

    Parameters
    ----------
    text : str or list
        The YAML string (channel metadata) or the already-parsed list (metadata.yaml).

    Returns
    -------
    list of rclpy.qos.QoSProfile
        One profile per recorded publisher (empty for ``[]`` or ``''``).

    Raises
    ------
    BagError
        If the text is not a list of QoS profiles.
    """
    from rclpy.duration import Duration
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                           ReliabilityPolicy)
    try:
        items = _qos_dicts(text)
        profiles = []
        for item in items:
            kwargs = {
                'history': HistoryPolicy(_policy_from_yaml('history', item.get('history', 1))),
                'depth': int(item.get('depth', 0)),
                'reliability': ReliabilityPolicy(
                    _policy_from_yaml('reliability', item.get('reliability', 1))),
                'durability': DurabilityPolicy(
                    _policy_from_yaml('durability', item.get('durability', 2))),
                'liveliness': LivelinessPolicy(
                    _policy_from_yaml('liveliness', item.get('liveliness', 1))),
                'avoid_ros_namespace_conventions':
                    bool(item.get('avoid_ros_namespace_conventions', False)),
            }
            for field in _DURATION_FIELDS:
                if field in item:
                    kwargs[field] = Duration(nanoseconds=_duration_ns(item[field]))
            profiles.append(QoSProfile(**kwargs))
        return profiles
    except (ValueError, TypeError, yaml.YAMLError) as err:
        raise BagError(f'offered_qos_profiles: not rosbag2 QoS YAML ({err})') from None


# --------------------------------------------------------------------------------------------
# MCAP record encoding
# --------------------------------------------------------------------------------------------

def _str(value: str) -> bytes:
    data = value.encode('utf-8')
    return _U32.pack(len(data)) + data


def _str_map(mapping: Dict[str, str]) -> bytes:
    body = b''.join(_str(k) + _str(v) for k, v in mapping.items())
    return _U32.pack(len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return _PREFIX.pack(opcode, len(body)) + body


def _schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return _record(_OP_SCHEMA, _U16.pack(schema_id) + _str(name) + _str(encoding)
                   + _U32.pack(len(data)) + data)


def _channel_record(channel_id: int, schema_id: int, topic: str, encoding: str,
                    metadata: Dict[str, str]) -> bytes:
    return _record(_OP_CHANNEL, _U16.pack(channel_id) + _U16.pack(schema_id) + _str(topic)
                   + _str(encoding) + _str_map(metadata))


class _Channel:
    """Per-topic write state (slots: attribute access is the cheapest per-message lookup)."""

    __slots__ = ('id', 'topic', 'type', 'qos_yaml', 'type_hash', 'index', 'count')

    def __init__(self, channel_id, topic, type_name, qos_yaml, type_hash_):
        self.id = channel_id
        self.topic = topic
        self.type = type_name
        self.qos_yaml = qos_yaml
        self.type_hash = type_hash_
        self.index = bytearray()  # (log_time, offset) pairs of the open chunk
        self.count = 0


# --------------------------------------------------------------------------------------------
# metadata.yaml (yaml-cpp layout of rosbag2's BagMetadata)
# --------------------------------------------------------------------------------------------

_PLAIN_SCALAR = re.compile(r'^[A-Za-z0-9_/.][A-Za-z0-9_/.\-]*$')
_YAML_SPECIAL = re.compile(r'^(?:~|null|true|false|yes|no|on|off|y|n|[-+]?[0-9][0-9_.eE+\-]*)$',
                           re.IGNORECASE)


def _scalar(value: str) -> str:
    if value and _PLAIN_SCALAR.match(value) and not _YAML_SPECIAL.match(value):
        return value
    return json.dumps(value)


def _bag_metadata_lines(*, files, start_ns, end_ns, count, channels, qos_of,
                        custom_data=None) -> List[str]:
    """Lines of rosbag2's BagMetadata mapping (top level, no ``rosbag2_bagfile_information``).

    ``custom_data`` is rosbag2's string-to-string map of user metadata (e.g. the scenario).
    """
    duration = max(end_ns - start_ns, 0) if count else 0
    lines = [f'version: {METADATA_VERSION}',
             f'storage_identifier: {STORAGE_ID}',
             'duration:', f'  nanoseconds: {duration}',
             'starting_time:', f'  nanoseconds_since_epoch: {start_ns if count else 0}',
             f'message_count: {count}']
    if channels:
        lines.append('topics_with_message_count:')
        for ch in channels:
            lines += ['  - topic_metadata:',
                      f'      name: {_scalar(ch.topic)}',
                      f'      type: {_scalar(ch.type)}',
                      f'      serialization_format: {SERIALIZATION_FORMAT}']
            profiles = qos_of(ch)
            if profiles:
                lines.append('      offered_qos_profiles:')
                lines += _qos_block_from_dicts(profiles, 8)
            else:
                lines.append('      offered_qos_profiles: []')
            lines += [f'      type_description_hash: {_scalar(ch.type_hash or "")}',
                      f'    message_count: {ch.count}']
    else:
        lines.append('topics_with_message_count: []')
    lines += ['compression_format: ""', 'compression_mode: ""', 'relative_file_paths:']
    lines += [f'  - {_scalar(name)}' for name in files]
    lines.append('files:')
    for name in files:
        lines += [f'  - path: {_scalar(name)}',
                  '    starting_time:',
                  f'      nanoseconds_since_epoch: {start_ns if count else 0}',
                  '    duration:', f'      nanoseconds: {duration}',
                  f'    message_count: {count}']
    if custom_data:
        lines.append('custom_data:')
        lines += [f'  {_scalar(str(k))}: {_scalar(str(v))}' for k, v in custom_data.items()]
    else:
        lines.append('custom_data: ~')
    lines.append(f'ros_distro: {ROS_DISTRO}')
    return lines


def _qos_block_from_dicts(profiles: List[dict], indent: int) -> List[str]:
    """Re-indent parsed ``offered_qos_profiles`` entries (rosbag2 key order) as a block list."""
    pad = ' ' * indent
    lines = []
    order = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
             'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')
    for profile in profiles:
        keys = [k for k in order if k in profile] + [k for k in profile if k not in order]
        for i, key in enumerate(keys):
            lead = pad + ('- ' if i == 0 else '  ')
            value = profile[key]
            if isinstance(value, dict):
                lines.append(f'{lead}{key}:')
                lines += [f'{pad}    {k}: {_yaml_value(v)}' for k, v in value.items()]
            else:
                lines.append(f'{lead}{key}: {_yaml_value(value)}')
    return lines


def _yaml_value(value) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    return _scalar(str(value))


# --------------------------------------------------------------------------------------------
# Writer
# --------------------------------------------------------------------------------------------

def _bag_paths(path) -> Tuple[str, str, str, bool]:
    """(folder, file path, file name relative to folder, bare) for an output path."""
    path = os.fspath(path)
    if not path:
        raise BagError('bag path is empty')
    if path.endswith('.mcap'):
        full = os.path.abspath(path)
        return os.path.dirname(full), full, os.path.basename(full), True
    folder = os.path.abspath(path.rstrip('/') or '/')
    name = os.path.basename(folder)
    rel = f'{name}_0.mcap'
    return folder, os.path.join(folder, rel), rel, False


def check_output(path, *, overwrite=False) -> None:
    """Raise :class:`BagError` if :class:`BagWriter` would refuse ``path`` (no side effects).

    A bag folder counts as existing when it holds anything; a bare ``.mcap`` when the file
    exists.
    """
    folder, file_path, _, bare = _bag_paths(path)
    shown = os.fspath(path)
    if bare:
        if os.path.isdir(file_path):
            raise BagError(f'{shown}: is a folder, not an .mcap file')
        if os.path.exists(file_path) and not overwrite:
            raise BagError(f'{shown}: output already exists (use overwrite)')
        return
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise BagError(f'{shown}: exists and is not a folder')
    if os.path.isdir(folder) and os.listdir(folder) and not overwrite:
        raise BagError(f'{shown}: output already exists (use overwrite)')


class BagWriter:
    """Write a rosbag2-compatible MCAP bag.

    Parameters
    ----------
    path : str or os.PathLike
        A bag folder ``DIR`` (writes ``DIR/DIR_0.mcap`` and, on close, ``DIR/metadata.yaml``)
        or a bare ``*.mcap`` file.
    compression : {'zstd', 'lz4', 'none'}
        Chunk compression (``None`` or ``''`` mean ``'none'``).
    chunk_size : int
        Uncompressed chunk size in bytes at which a chunk is compressed and written. Everything
        up to the last written chunk survives a crash (see :func:`recover`).
    overwrite : bool
        Replace an existing output; otherwise an existing output raises :class:`BagError`.
    write_metadata_yaml : bool or None
        Write ``metadata.yaml`` on close; None means: for a folder yes, for a bare file no.
    """

    def __init__(self, path, *, compression='zstd', chunk_size=1024 * 1024, overwrite=False,
                 write_metadata_yaml=None):
        folder, file_path, rel, bare = _bag_paths(path)
        self.path = os.fspath(path)
        self._folder, self._file_path, self._rel, self._bare = folder, file_path, rel, bare
        self._write_yaml = (not bare) if write_metadata_yaml is None else bool(write_metadata_yaml)
        self._yaml_path = os.path.join(folder, 'metadata.yaml')
        compression = (compression or 'none').lower()
        if compression not in COMPRESSIONS:
            raise BagError(f'{compression!r}: unknown compression (choose zstd, lz4 or none)')
        if int(chunk_size) <= 0:
            raise BagError(f'chunk_size {chunk_size!r}: must be positive')
        self.compression = compression
        self._chunk_size = int(chunk_size)
        self._compress, self._compression_name = self._compressor(compression)
        self._prepare_output(overwrite)
        try:
            self._fh = open(self._file_path, 'wb' if overwrite else 'xb', buffering=0)
        except FileExistsError:
            raise BagError(f'{self.path}: output already exists (use overwrite)') from None
        except OSError as err:
            raise BagError(f'{self._file_path}: cannot create ({err.strerror})') from None
        self._closed = False
        self._pos = 0
        self._custom: Dict[str, str] = {}
        self._schemas: Dict[str, int] = {}
        self._schema_records: List[bytes] = []
        self._channels: Dict[str, _Channel] = {}
        self._channel_list: List[_Channel] = []
        self._channel_records: List[bytes] = []
        self._chunk_indexes: List[bytes] = []
        self._metadata_indexes: List[bytes] = []
        self._buf = bytearray()
        self._chunk_messages = 0
        self._chunk_start = None
        self._chunk_end = 0
        self._chunk_sorted = True
        self._chunk_count = 0
        self._start = None
        self._end = 0
        self._cdr_plans: Dict[type, Optional[tuple]] = {}  # class -> (layout, compiled)
        self._out(MAGIC + _record(_OP_HEADER, _str(PROFILE) + _str(LIBRARY)))

    # -- set-up ----------------------------------------------------------------------------

    @staticmethod
    def _compressor(compression):
        if compression == 'zstd':
            import zstandard
            return zstandard.ZstdCompressor(level=ZSTD_LEVEL).compress, b'zstd'
        if compression == 'lz4':
            import lz4.frame
            return lz4.frame.compress, b'lz4'
        return None, b''

    def _prepare_output(self, overwrite):
        shown = self.path
        check_output(self.path, overwrite=overwrite)
        if self._bare:
            if self._write_yaml and os.path.exists(self._yaml_path) and not overwrite:
                raise BagError(f'{self._yaml_path}: output already exists (use overwrite)')
            try:
                os.makedirs(self._folder, exist_ok=True)
            except OSError as err:
                raise BagError(f'{shown}: cannot create folder ({err.strerror})') from None
            return
        if os.path.isdir(self._folder) and os.listdir(self._folder):
            # only what a bag consists of is removed, never other files or sub-folders
            for name in os.listdir(self._folder):
                full = os.path.join(self._folder, name)
                if os.path.isfile(full) and (name.endswith('.mcap') or name == 'metadata.yaml'):
                    os.remove(full)
        try:
            os.makedirs(self._folder, exist_ok=True)
        except OSError as err:
            raise BagError(f'{shown}: cannot create folder ({err.strerror})') from None

    def _out(self, data) -> None:
        self._fh.write(data)
        self._pos += len(data)

    # -- topics ----------------------------------------------------------------------------

    def add_topic(self, name, type_name, *, qos_yaml=None, type_hash=None, schema=None) -> int:
        """Register a topic (idempotent per name); returns its MCAP channel id.

        Parameters
        ----------
        name : str
            Topic name.
        type_name : str
            ``pkg/msg/Type``.
        qos_yaml : str, optional
            ``offered_qos_profiles`` (see :func:`qos_profiles_yaml`); default ``[]``.
        type_hash : str, optional
            ``RIHS01_...``; default: the installed type's hash (omitted if not found).
        schema : tuple of (str, bytes), optional
            (encoding, definition) to store instead of the installed definition
            (used by :func:`recover` to keep the original schema).
        """
        self._check_open()
        existing = self._channels.get(name)
        full = _full_type(type_name)
        if existing is not None:
            if existing.type != full:
                raise BagError(f'{name}: already added with type {existing.type}, not {full}')
            return existing.id
        schema_id = self._schemas.get(full)
        if schema_id is None:
            if schema is None:
                encoding, text = _definition_with_encoding(full)
                data = text.encode('utf-8')
            else:
                encoding, data = schema[0], bytes(schema[1])
            schema_id = len(self._schemas) + 1
            record = _schema_record(schema_id, full, encoding, data)
            self._schemas[full] = schema_id
            self._schema_records.append(record)
            self._out(record)
        if type_hash is None:
            type_hash = _installed_type_hash(full)
        qos_text = '[]' if qos_yaml is None else str(qos_yaml)
        metadata = {'offered_qos_profiles': qos_text}
        if type_hash:
            metadata['topic_type_hash'] = str(type_hash)
        channel = _Channel(len(self._channel_list) + 1, name, full, qos_text, type_hash or '')
        if channel.id > 0xFFFF:
            raise BagError(f'{name}: too many topics for one MCAP file')
        record = _channel_record(channel.id, schema_id, name, SERIALIZATION_FORMAT, metadata)
        self._channel_records.append(record)
        self._out(record)
        self._channels[name] = channel
        self._channel_list.append(channel)
        return channel.id

    # -- messages --------------------------------------------------------------------------

    def write(self, topic, data, log_time_ns, publish_time_ns=None, sequence=0) -> None:
        """Append one serialized (CDR) message to ``topic``, written unchanged.

        Parameters
        ----------
        topic : str
            A topic registered with :meth:`add_topic`.
        data : bytes
            Serialized message.
        log_time_ns : int
            Receive time, nanoseconds.
        publish_time_ns : int, optional
            Source timestamp, nanoseconds (default: ``log_time_ns``).
        sequence : int
            Publication sequence number (stored modulo 2**32).
        """
        try:
            ch = self._channels[topic]
        except KeyError:
            self._check_open()
            raise BagError(f'{topic}: topic not added to {self.path}') from None
        if publish_time_ns is None:
            publish_time_ns = log_time_ns
        buf = self._buf
        ch.index += _QQ.pack(log_time_ns, len(buf))
        buf += _MSG_HEADER.pack(_OP_MESSAGE, _MSG_HEADER_LEN + len(data), ch.id,
                                sequence & 0xFFFFFFFF, log_time_ns, publish_time_ns)
        buf += data
        ch.count += 1
        self._chunk_messages += 1
        if self._chunk_start is None:
            self._chunk_start = log_time_ns
            self._chunk_end = log_time_ns
        elif log_time_ns >= self._chunk_end:
            self._chunk_end = log_time_ns
        else:
            self._chunk_sorted = False
            if log_time_ns < self._chunk_start:
                self._chunk_start = log_time_ns
        if len(buf) >= self._chunk_size:
            self._finish_chunk()

    def write_message(self, topic, msg, log_time_ns, publish_time_ns=None) -> None:
        """Serialize a ROS message (no ``rclpy.init`` needed) and write it to ``topic``.

        The topic is added with the message's type if it was not added before.
        """
        from rclpy.serialization import serialize_message
        if topic not in self._channels:
            self.add_topic(topic, type_name_of(msg))
        self.write(topic, self._exact(msg, serialize_message(msg)), log_time_ns, publish_time_ns)

    def _exact(self, msg, data: bytes) -> bytes:
        """``data`` as DDS sends it: rclpy's serializer leaves junk in padding and at the end."""
        cls = type(msg)
        try:
            plan = self._cdr_plans[cls]
        except KeyError:
            try:
                layout = _cdr_plan(cls)
                plan = (layout, _compile_cdr(layout))
            except (ValueError, AttributeError, BagError):
                plan = None
            self._cdr_plans[cls] = plan
        if plan is None:
            return data
        try:
            return _cdr_normalized(data, plan[0], plan[1])
        except (ValueError, struct.error):
            return data

    @property
    def message_counts(self) -> Dict[str, int]:
        """Messages written so far, per topic."""
        return {ch.topic: ch.count for ch in self._channel_list}

    def flush(self) -> None:
        """Write the open chunk now (bounds what a crash can lose when messages are slow)."""
        self._check_open()
        self._finish_chunk()

    def _finish_chunk(self) -> None:
        if not self._chunk_messages:
            return
        buf = self._buf
        uncompressed_size = len(buf)
        crc = zlib.crc32(buf)
        data = self._compress(buf) if self._compress is not None else bytes(buf)
        name = self._compression_name
        head = (struct.pack('<QQQI', self._chunk_start, self._chunk_end, uncompressed_size, crc)
                + _U32.pack(len(name)) + name + _U64.pack(len(data)))
        chunk_record_head = _PREFIX.pack(_OP_CHUNK, len(head) + len(data)) + head
        chunk_offset = self._pos
        chunk_length = len(chunk_record_head) + len(data)
        index_offset = chunk_offset + chunk_length
        parts = []
        offsets = []
        index_len = 0
        for ch in self._channel_list:
            if not ch.index:
                continue
            pairs = ch.index
            if not self._chunk_sorted:
                pairs = b''.join(_QQ.pack(t, o) for t, o in sorted(_QQ.iter_unpack(pairs)))
            record = (_PREFIX.pack(_OP_MESSAGE_INDEX, 6 + len(pairs)) + _U16.pack(ch.id)
                      + _U32.pack(len(pairs)) + pairs)
            offsets.append(_U16.pack(ch.id) + _U64.pack(index_offset + index_len))
            index_len += len(record)
            parts.append(record)
            ch.index = bytearray()
        self._out(chunk_record_head)
        self._out(data)
        self._out(b''.join(parts))
        offsets_blob = b''.join(offsets)
        body = (struct.pack('<QQQQ', self._chunk_start, self._chunk_end, chunk_offset, chunk_length)
                + _U32.pack(len(offsets_blob)) + offsets_blob + _U64.pack(index_len)
                + _U32.pack(len(name)) + name + _U64.pack(len(data)) + _U64.pack(uncompressed_size))
        self._chunk_indexes.append(_record(_OP_CHUNK_INDEX, body))
        self._chunk_count += 1
        if self._start is None or self._chunk_start < self._start:
            self._start = self._chunk_start
        if self._chunk_end > self._end:
            self._end = self._chunk_end
        self._buf = bytearray()
        self._chunk_messages = 0
        self._chunk_start = None
        self._chunk_end = 0
        self._chunk_sorted = True

    # -- closing ---------------------------------------------------------------------------

    def _check_open(self):
        if self._closed:
            raise BagError(f'{self.path}: bag writer is closed')

    @property
    def closed(self) -> bool:
        return self._closed

    def set_custom_data(self, key: str, value: str) -> None:
        """Store ``key: value`` in the bag's rosbag2 ``custom_data`` (written on close)."""
        self._check_open()
        if not isinstance(key, str) or not key or not isinstance(value, str):
            raise BagError(f'custom data: key and value must be strings, got {key!r}: {value!r}')
        self._custom[key] = value

    def _metadata_lines(self):
        count = sum(ch.count for ch in self._channel_list)
        start = self._start if self._start is not None else 0

        def qos_of(ch):
            try:
                return _qos_dicts(ch.qos_yaml)
            except (ValueError, yaml.YAMLError):
                return []

        return _bag_metadata_lines(files=[self._rel], start_ns=start, end_ns=self._end,
                                   count=count, channels=self._channel_list, qos_of=qos_of,
                                   custom_data=self._custom)

    def close(self) -> None:
        """Write the last chunk, the summary and footer, then ``metadata.yaml``; idempotent."""
        if self._closed:
            return
        try:
            self._finish_chunk()
            lines = self._metadata_lines()
            serialized = '\n'.join(lines)
            meta_offset = self._pos
            meta_record = _record(_OP_METADATA, _str('rosbag2')
                                  + _str_map({'serialized_metadata': serialized}))
            self._out(meta_record)
            self._metadata_indexes.append(_record(
                _OP_METADATA_INDEX, _QQ.pack(meta_offset, len(meta_record)) + _str('rosbag2')))
            self._out(_record(_OP_DATA_END, _U32.pack(0)))
            self._write_summary()
        finally:
            self._closed = True
            self._fh.close()
        if self._write_yaml:
            text = '\n'.join(['rosbag2_bagfile_information:'] + ['  ' + line for line in lines])
            tmp = self._yaml_path + '.tmp'
            with open(tmp, 'w', encoding='utf-8') as stream:
                stream.write(text + '\n')
            os.replace(tmp, self._yaml_path)

    def _write_summary(self) -> None:
        summary_start = self._pos
        groups = []
        blob = bytearray()
        start = self._start if self._start is not None else 0
        counts = b''.join(_U16.pack(ch.id) + _U64.pack(ch.count) for ch in self._channel_list)
        stats = _record(_OP_STATISTICS, struct.pack(
            '<QHIIIIQQ', sum(ch.count for ch in self._channel_list), len(self._schemas),
            len(self._channel_list), 0, len(self._metadata_indexes), self._chunk_count,
            start, self._end) + _U32.pack(len(counts)) + counts)
        for opcode, records in ((_OP_SCHEMA, self._schema_records),
                                (_OP_CHANNEL, self._channel_records),
                                (_OP_STATISTICS, [stats]),
                                (_OP_CHUNK_INDEX, self._chunk_indexes),
                                (_OP_METADATA_INDEX, self._metadata_indexes)):
            if not records:
                continue
            group_start = summary_start + len(blob)
            for record in records:
                blob += record
            groups.append((opcode, group_start, summary_start + len(blob) - group_start))
        offset_start = summary_start + len(blob)
        for opcode, group_start, group_len in groups:
            blob += _record(_OP_SUMMARY_OFFSET, struct.pack('<BQQ', opcode, group_start, group_len))
        footer_head = _PREFIX.pack(_OP_FOOTER, 20) + _QQ.pack(summary_start, offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(blob))
        self._out(bytes(blob) + footer_head + _U32.pack(crc) + MAGIC)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------

class _Truncated(Exception):
    """Internal: the data ends inside a record."""


def _get_str(buf, off: int) -> Tuple[str, int]:
    (length,) = _U32.unpack_from(buf, off)
    off += 4
    end = off + length
    if end > len(buf):
        raise _Truncated()
    return bytes(buf[off:end]).decode('utf-8'), end


def _get_bytes32(buf, off: int) -> Tuple[bytes, int]:
    (length,) = _U32.unpack_from(buf, off)
    off += 4
    end = off + length
    if end > len(buf):
        raise _Truncated()
    return bytes(buf[off:end]), end


def _get_str_map(buf, off: int) -> Tuple[Dict[str, str], int]:
    (length,) = _U32.unpack_from(buf, off)
    off += 4
    end = off + length
    result = {}
    while off < end:
        key, off = _get_str(buf, off)
        value, off = _get_str(buf, off)
        result[key] = value
    return result, end


def _parse_schema(body) -> Tuple[int, str, str, bytes]:
    (schema_id,) = _U16.unpack_from(body, 0)
    name, off = _get_str(body, 2)
    encoding, off = _get_str(body, off)
    data, _ = _get_bytes32(body, off)
    return schema_id, name, encoding, data


def _parse_channel(body) -> Tuple[int, int, str, str, Dict[str, str]]:
    channel_id, schema_id = struct.unpack_from('<HH', body, 0)
    topic, off = _get_str(body, 4)
    encoding, off = _get_str(body, off)
    metadata, _ = _get_str_map(body, off)
    return channel_id, schema_id, topic, encoding, metadata


def _decompress(compression: str, data, size: int) -> bytes:
    """Chunk records; ValueError for an unknown compression or damaged data."""
    if compression == '':
        return bytes(data)
    try:
        if compression == 'zstd':
            import zstandard
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        if compression == 'lz4':
            import lz4.frame
            return lz4.frame.decompress(data)
    except Exception as err:  # zstandard.ZstdError, lz4's RuntimeError
        raise ValueError(f'{compression} data damaged ({err})') from None
    raise ValueError(f'unsupported chunk compression {compression!r}')


def _parse_chunk(body, validate_crc: bool = True) -> Tuple[int, int, bytes]:
    """(start, end, uncompressed records) of a Chunk record body."""
    start, end, size, crc = struct.unpack_from('<QQQI', body, 0)
    compression, off = _get_str(body, 28)
    (length,) = _U64.unpack_from(body, off)
    off += 8
    if off + length > len(body):
        raise _Truncated()
    records = _decompress(compression, memoryview(body)[off:off + length], size)
    if len(records) != size:
        raise ValueError('chunk size mismatch')
    if validate_crc and crc and zlib.crc32(records) != crc:
        raise ValueError('chunk CRC mismatch')
    return start, end, records


def _iter_records(buf, off: int = 0, end: Optional[int] = None):
    """(opcode, body memoryview) of the records in ``buf[off:end]``; _Truncated at a cut."""
    view = memoryview(buf)
    end = len(buf) if end is None else end
    unpack = _PREFIX.unpack_from
    while off < end:
        if off + 9 > end:
            raise _Truncated()
        opcode, length = unpack(view, off)
        body_start = off + 9
        off = body_start + length
        if off > end:
            raise _Truncated()
        yield opcode, view[body_start:off]


class _FileSummary:
    """Schemas, channels, statistics and chunk indexes of one complete MCAP file."""

    def __init__(self):
        self.schemas: Dict[int, Tuple[str, str, bytes]] = {}
        self.channels: Dict[int, Tuple[str, int, Dict[str, str]]] = {}
        self.counts: Dict[int, int] = {}
        self.message_count = 0
        self.start = 0
        self.end = 0
        self.chunks: List[Tuple[int, int, int, int]] = []  # start, end, offset, length
        self.metadata: Dict[str, Dict[str, str]] = {}
        self.has_statistics = False


class _McapFile:
    """One MCAP file opened for reading (checked: magic, footer, ros2 profile)."""

    def __init__(self, path: str):
        self.path = path
        try:
            self._fh = open(path, 'rb')
        except FileNotFoundError:
            raise BagError(f'{path}: no such file') from None
        except IsADirectoryError:
            raise BagError(f'{path}: is a folder, not an .mcap file') from None
        except OSError as err:
            raise BagError(f'{path}: cannot open ({err.strerror})') from None
        try:
            self._open()
        except BaseException:
            self._fh.close()
            raise

    def _open(self):
        path = self.path
        self.size = os.fstat(self._fh.fileno()).st_size
        head = self._fh.read(8 + 9)
        if len(head) < 8 or head[:8] != MAGIC:
            raise BagError(f'{path}: not an MCAP file (bad magic bytes)')
        if len(head) < 17 or head[8] != _OP_HEADER:
            raise BagError(f'{path}: truncated MCAP file (no header); '
                           f'try `ros2 bag recover {path} OUTPUT`')
        (length,) = _U64.unpack_from(head, 9)
        body = self._fh.read(length)
        if len(body) < length:
            raise BagError(f'{path}: truncated MCAP file; try `ros2 bag recover {path} OUTPUT`')
        try:
            self.profile, off = _get_str(body, 0)
            self.library, _ = _get_str(body, off)
        except (_Truncated, struct.error, UnicodeDecodeError):
            raise BagError(f'{path}: corrupt MCAP header record') from None
        if self.profile != PROFILE:
            raise BagError(f'{path}: MCAP profile {self.profile!r} is not a ROS 2 bag (want ros2)')
        tail_len = _FOOTER_LEN + 8
        if self.size < 8 + 9 + length + tail_len:
            raise BagError(f'{path}: truncated MCAP file (no summary/footer: the recording did '
                           f'not close); try `ros2 bag recover {path} OUTPUT`')
        self._fh.seek(self.size - tail_len)
        tail = self._fh.read(tail_len)
        if tail[-8:] != MAGIC or tail[0] != _OP_FOOTER:
            raise BagError(f'{path}: truncated MCAP file (no summary/footer: the recording did '
                           f'not close); try `ros2 bag recover {path} OUTPUT`')
        summary_start, offset_start, crc = struct.unpack_from('<QQI', tail, 9)
        self.summary = self._read_summary(summary_start, crc)

    def _read_summary(self, summary_start: int, crc: int) -> _FileSummary:
        path = self.path
        footer_pos = self.size - _FOOTER_LEN - 8
        summary = _FileSummary()
        if summary_start == 0:
            self._scan_into(summary)
            return summary
        if not 8 <= summary_start <= footer_pos:
            raise BagError(f'{path}: corrupt MCAP footer (summary offset out of range)')
        self._fh.seek(summary_start)
        blob = self._fh.read(footer_pos - summary_start)
        if crc:
            self._fh.seek(footer_pos)
            footer_head = self._fh.read(9 + 16)
            if zlib.crc32(footer_head, zlib.crc32(blob)) != crc:
                raise BagError(f'{path}: corrupt MCAP summary (CRC mismatch)')
        try:
            for opcode, body in _iter_records(blob):
                if opcode == _OP_SCHEMA:
                    sid, name, encoding, data = _parse_schema(body)
                    summary.schemas[sid] = (name, encoding, data)
                elif opcode == _OP_CHANNEL:
                    cid, sid, topic, encoding, metadata = _parse_channel(body)
                    summary.channels[cid] = (topic, sid, metadata)
                elif opcode == _OP_STATISTICS:
                    (summary.message_count, _, _, _, _, _, summary.start,
                     summary.end) = struct.unpack_from('<QHIIIIQQ', body, 0)
                    (length,) = _U32.unpack_from(body, 42)
                    for cid, count in struct.iter_unpack('<HQ', bytes(body[46:46 + length])):
                        summary.counts[cid] = count
                    summary.has_statistics = True
                elif opcode == _OP_CHUNK_INDEX:
                    start, end, offset, length = struct.unpack_from('<QQQQ', body, 0)
                    summary.chunks.append((start, end, offset, length))
                elif opcode == _OP_METADATA_INDEX:
                    offset, length = _QQ.unpack_from(body, 0)
                    name, _ = _get_str(body, 16)
                    if name == 'rosbag2':
                        summary.metadata[name] = self._read_metadata(offset, length)
        except (_Truncated, struct.error, UnicodeDecodeError, ValueError):
            raise BagError(f'{path}: corrupt MCAP summary section') from None
        if not summary.has_statistics or (summary.message_count and not summary.chunks):
            # un-chunked files (or no statistics): read the data section once
            summary.counts.clear()
            self._scan_into(summary)
        return summary

    def _read_metadata(self, offset: int, length: int) -> Dict[str, str]:
        self._fh.seek(offset)
        record = self._fh.read(length)
        if len(record) < 9 or record[0] != _OP_METADATA:
            raise ValueError('bad metadata index')
        _, off = _get_str(record, 9)
        mapping, _ = _get_str_map(record, off)
        return mapping

    def _data_section(self) -> bytes:
        self._fh.seek(0)
        return self._fh.read()

    def _scan_into(self, summary: _FileSummary) -> None:
        """Fill counts/times (and schemas/channels) by reading every record."""
        data = self._data_section()
        summary.message_count = 0
        start, end = None, 0
        try:
            for opcode, body, _pos in _walk_messages(data, 8, summary):
                if opcode == _OP_MESSAGE:
                    cid, _, log_time, _ = struct.unpack_from('<HIQQ', body, 0)
                    summary.counts[cid] = summary.counts.get(cid, 0) + 1
                    summary.message_count += 1
                    start = log_time if start is None or log_time < start else start
                    end = max(end, log_time)
                elif opcode == _OP_METADATA:
                    name, off = _get_str(body, 0)
                    if name == 'rosbag2':
                        summary.metadata[name], _ = _get_str_map(body, off)
        except (_Truncated, struct.error, ValueError, UnicodeDecodeError):
            raise BagError(f'{self.path}: corrupt MCAP data section') from None
        summary.start = start or 0
        summary.end = end
        summary.has_statistics = True

    def read_chunk_messages(self, offset: int, length: int) -> List[tuple]:
        """(log_time, publish_time, channel id, data) of the messages of one chunk."""
        self._fh.seek(offset)
        record = self._fh.read(length)
        try:
            if len(record) < length or record[0] != _OP_CHUNK:
                raise ValueError('chunk index points at no chunk')
            _, _, records = _parse_chunk(memoryview(record)[9:])
            out = []
            for opcode, body in _iter_records(records):
                if opcode == _OP_MESSAGE:
                    cid, _, log_time, publish_time = struct.unpack_from('<HIQQ', body, 0)
                    out.append((log_time, publish_time, cid, bytes(body[22:])))
            return out
        except (_Truncated, struct.error, ValueError) as err:
            raise BagError(f'{self.path}: corrupt chunk at byte {offset} ({err or "truncated"})') \
                from None

    def read_unchunked_messages(self) -> List[tuple]:
        data = self._data_section()
        out = []
        try:
            for opcode, body, _pos in _walk_messages(data, 8, None):
                if opcode == _OP_MESSAGE:
                    cid, _, log_time, publish_time = struct.unpack_from('<HIQQ', body, 0)
                    out.append((log_time, publish_time, cid, bytes(body[22:])))
        except (_Truncated, struct.error, ValueError):
            raise BagError(f'{self.path}: corrupt MCAP data section') from None
        return out

    def close(self):
        self._fh.close()


def _walk_messages(data, off: int, summary: Optional[_FileSummary]):
    """Yield (opcode, body, end offset) of data-section records, chunks expanded.

    Schemas/channels found are put into ``summary`` (if given). Stops at Data End or the footer;
    a damaged record raises (_Truncated, struct.error or ValueError).
    """
    for opcode, body in _iter_records(data, off):
        off += 9 + len(body)
        if opcode == _OP_DATA_END or opcode == _OP_FOOTER:
            yield opcode, body, off
            return
        if opcode == _OP_CHUNK:
            _, _, records = _parse_chunk(body, validate_crc=True)
            inner = list(_iter_records(records))
            for inner_opcode, inner_body in inner:
                if summary is not None:
                    _note_definition(summary, inner_opcode, inner_body)
                yield inner_opcode, inner_body, off
            continue
        if summary is not None:
            _note_definition(summary, opcode, body)
        yield opcode, body, off


def _note_definition(summary: _FileSummary, opcode: int, body) -> None:
    if opcode == _OP_SCHEMA:
        sid, name, encoding, data = _parse_schema(body)
        summary.schemas.setdefault(sid, (name, encoding, data))
    elif opcode == _OP_CHANNEL:
        cid, sid, topic, _, metadata = _parse_channel(body)
        summary.channels.setdefault(cid, (topic, sid, metadata))


def _bag_files(path: str) -> Tuple[str, List[str], Optional[dict]]:
    """(display path, mcap files, metadata.yaml mapping or None) of a bag folder or file."""
    if not os.path.exists(path):
        raise BagError(f'{path}: no such file or folder')
    if not os.path.isdir(path):
        return path, [path], None
    yaml_path = os.path.join(path, 'metadata.yaml')
    meta = None
    if os.path.isfile(yaml_path):
        try:
            with open(yaml_path, encoding='utf-8') as stream:
                meta = (yaml.safe_load(stream) or {}).get('rosbag2_bagfile_information')
        except (OSError, yaml.YAMLError, AttributeError) as err:
            raise BagError(f'{yaml_path}: not a rosbag2 metadata file ({err})') from None
        if not isinstance(meta, dict):
            raise BagError(f'{yaml_path}: not a rosbag2 metadata file')
        storage = meta.get('storage_identifier', STORAGE_ID)
        if storage != STORAGE_ID:
            raise BagError(f'{path}: storage {storage!r} is not supported (only mcap)')
        names = meta.get('relative_file_paths') or []
        files = [os.path.join(path, os.path.basename(str(name))) for name in names]
        for file_path in files:
            if not os.path.isfile(file_path):
                raise BagError(f'{file_path}: listed in metadata.yaml but missing')
        if files:
            return path, files, meta
    files = sorted(glob.glob(os.path.join(glob.escape(path), '*.mcap')))
    if not files:
        raise BagError(f'{path}: no .mcap file in this folder (not a bag)')
    return path, files, meta


class BagReader:
    """A rosbag2 MCAP bag opened for reading (a bag folder or a bare ``.mcap`` file).

    Use :func:`open_bag`. Attributes: ``path``, ``files``, ``size``, ``ros_distro``,
    ``custom_data`` (rosbag2's user metadata, e.g. ``{'scenario': 'rehab'}``); properties
    ``topics``, ``start_ns``, ``end_ns``, ``message_count``.
    """

    def __init__(self, path):
        path = os.fspath(path)
        self.path, file_paths, self._yaml = _bag_files(path)
        self._files: List[_McapFile] = []
        try:
            for file_path in file_paths:
                self._files.append(_McapFile(file_path))
        except BaseException:
            self.close()
            raise
        self.files = [os.path.basename(f) for f in file_paths]
        self.size = sum(f.size for f in self._files)
        self._topics: Dict[str, TopicInfo] = {}
        self._channel_maps: List[Dict[int, Tuple[str, str]]] = []
        for f in self._files:
            cmap = {}
            for cid, (topic, sid, metadata) in f.summary.channels.items():
                schema = f.summary.schemas.get(sid)
                type_name = schema[0] if schema else ''
                cmap[cid] = (topic, type_name)
                count = f.summary.counts.get(cid, 0)
                old = self._topics.get(topic)
                self._topics[topic] = TopicInfo(
                    topic, type_name, count + (old.count if old else 0),
                    metadata.get('offered_qos_profiles', ''), metadata.get('topic_type_hash', ''))
            self._channel_maps.append(cmap)
        counted = [f.summary for f in self._files if f.summary.message_count]
        self._start = min((s.start for s in counted), default=0)
        self._end = max((s.end for s in counted), default=0)
        self._count = sum(s.message_count for s in self._files_summaries())
        self.ros_distro = self._distro()
        self.custom_data = self._custom_data()
        self._classes: Dict[str, type] = {}

    def _files_summaries(self):
        return [f.summary for f in self._files]

    def _bag_info(self) -> List[dict]:
        """The BagMetadata mappings of the bag: metadata.yaml's, then each file's record."""
        out = [self._yaml] if self._yaml else []
        for f in self._files:
            text = f.summary.metadata.get('rosbag2', {}).get('serialized_metadata')
            if text:
                try:
                    doc = yaml.safe_load(text)
                except yaml.YAMLError:
                    doc = None
                if isinstance(doc, dict):
                    out.append(doc)
        return out

    def _custom_data(self) -> Dict[str, str]:
        """rosbag2 ``custom_data`` (string map; empty when the bag has none)."""
        for doc in self._bag_info():
            data = doc.get('custom_data')
            if isinstance(data, dict):
                return {str(k): str(v) for k, v in data.items()}
        return {}

    def _distro(self) -> str:
        if self._yaml and self._yaml.get('ros_distro'):
            return str(self._yaml['ros_distro'])
        for f in self._files:
            record = f.summary.metadata.get('rosbag2', {})
            if 'ROS_DISTRO' in record:
                return record['ROS_DISTRO']
            text = record.get('serialized_metadata')
            if text:
                try:
                    distro = (yaml.safe_load(text) or {}).get('ros_distro')
                except (yaml.YAMLError, AttributeError):
                    distro = None
                if distro:
                    return str(distro)
        return ''

    @property
    def topics(self) -> Dict[str, TopicInfo]:
        """Topics of the bag by name."""
        return dict(self._topics)

    @property
    def start_ns(self) -> int:
        """Earliest log time (0 for an empty bag)."""
        return self._start

    @property
    def end_ns(self) -> int:
        """Latest log time (0 for an empty bag)."""
        return self._end

    @property
    def message_count(self) -> int:
        return self._count

    def messages(self, topics: Optional[Iterable[str]] = None,
                 start_ns: Optional[int] = None) -> Iterator[BagMessage]:
        """Messages in log-time order (ties in file order).

        Parameters
        ----------
        topics : iterable of str, optional
            Only these topics (default all).
        start_ns : int, optional
            Only messages with ``log_time_ns >= start_ns``.
        """
        wanted = None if topics is None else set(topics)
        chunks = []  # (start, end, file index, offset, length)
        unchunked = []
        for index, f in enumerate(self._files):
            if f.summary.chunks:
                for start, end, offset, length in f.summary.chunks:
                    if start_ns is not None and end < start_ns:
                        continue
                    chunks.append((start, end, index, offset, length))
            elif f.summary.message_count:
                unchunked.append(index)
        chunks.sort()
        streams = []
        if chunks:
            streams.append(self._chunk_stream(chunks, wanted, start_ns))
        for index in unchunked:
            streams.append(self._sorted(index, self._files[index].read_unchunked_messages(),
                                        wanted, start_ns))
        if len(streams) == 1:
            yield from streams[0]
        elif streams:
            for item in heapq.merge(*streams, key=lambda m: m.log_time_ns):
                yield item

    def _sorted(self, file_index, items, wanted, start_ns):
        cmap = self._channel_maps[file_index]
        items.sort(key=lambda item: item[0])  # stable: ties keep file order
        for log_time, publish_time, cid, data in items:
            if start_ns is not None and log_time < start_ns:
                continue
            topic, type_name = cmap.get(cid, ('', ''))
            if wanted is not None and topic not in wanted:
                continue
            yield BagMessage(topic, type_name, data, log_time, publish_time)

    def _chunk_stream(self, chunks, wanted, start_ns):
        """Chunks whose time ranges overlap are merged together; others stream one by one."""
        i = 0
        while i < len(chunks):
            group_end = chunks[i][1]
            j = i + 1
            while j < len(chunks) and chunks[j][0] <= group_end:
                group_end = max(group_end, chunks[j][1])
                j += 1
            group = chunks[i:j]
            i = j
            if len(group) == 1:
                _, _, index, offset, length = group[0]
                yield from self._sorted(
                    index, self._files[index].read_chunk_messages(offset, length), wanted, start_ns)
                continue
            per_chunk = []
            for _, _, index, offset, length in sorted(group, key=lambda c: (c[2], c[3])):
                per_chunk.append(self._sorted(
                    index, self._files[index].read_chunk_messages(offset, length),
                    wanted, start_ns))
            yield from heapq.merge(*per_chunk, key=lambda m: m.log_time_ns)

    def message_class(self, type_name: str):
        """The Python class of a recorded type (cached)."""
        cls = self._classes.get(type_name)
        if cls is None:
            cls = self._classes[type_name] = message_class(type_name)
        return cls

    def decoded(self, topics: Optional[Iterable[str]] = None, start_ns: Optional[int] = None):
        """(BagMessage, deserialized rclpy message) pairs in log-time order."""
        from rclpy.serialization import deserialize_message
        for message in self.messages(topics, start_ns):
            yield message, deserialize_message(message.data, self.message_class(message.type))

    def close(self) -> None:
        for f in self._files:
            f.close()
        self._files = []

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False


def open_bag(path) -> BagReader:
    """Open a bag folder or a bare ``.mcap`` file for reading.

    Raises
    ------
    BagError
        One line naming the file: missing, not MCAP, truncated (use :func:`recover`),
        not the ros2 profile, corrupt.
    """
    return BagReader(path)


def _format_size(size: int) -> str:
    value, units, index = float(size), ('B', 'KiB', 'MiB', 'GiB', 'TiB'), 0
    while value >= 1024 and index < 4:
        value /= 1024
        index += 1
    return f'{value:.0f} {units[index]}' if index == 0 else f'{value:.1f} {units[index]}'


def _format_stamp(ns: int) -> str:
    import time as _time
    sec, ms = divmod(int(ns) // 1_000_000, 1000)
    local = _time.localtime(sec)
    day = (_time.strftime('%b', local) + f' {local.tm_mday:2d} '
           + _time.strftime('%Y %H:%M:%S', local))
    return f'{day}.{ms:03d} ({sec}.{ms:03d})'


def format_info(reader: BagReader) -> str:
    """The bag summary as ``ros2 bag info`` prints it (rosbag2's ``format_bag_meta_data``)."""
    pad = ' ' * 19
    files = reader.files or ['']
    duration_ms = (reader.end_ns - reader.start_ns) // 1_000_000 if reader.message_count else 0
    lines = ['', 'Files:             ' + files[0]] + [pad + name for name in files[1:]]
    lines += [f'Bag size:          {_format_size(reader.size)}',
              f'Storage id:        {STORAGE_ID}',
              f'ROS Distro:        {reader.ros_distro or "unknown"}',
              f'Duration:          {duration_ms // 1000}.{duration_ms % 1000:03d}s',
              f'Start:             {_format_stamp(reader.start_ns)}',
              f'End:               {_format_stamp(reader.end_ns)}',
              f'Messages:          {reader.message_count}']
    if reader.custom_data:  # rosbag2's custom_data (this project: scenario, controller)
        lines.append('Custom data:       ' + ', '.join(f'{k}={v}' for k, v in
                                                       reader.custom_data.items()))
    topics = list(reader.topics.values())
    if not topics:
        lines.append('Topic information: ')
    for i, topic in enumerate(topics):
        lead = 'Topic information: ' if i == 0 else pad
        lines.append(f'{lead}Topic: {topic.name} | Type: {topic.type} | Count: {topic.count} | '
                     f'Serialization Format: {SERIALIZATION_FORMAT}')
    return '\n'.join(lines)


# --------------------------------------------------------------------------------------------
# Recovery
# --------------------------------------------------------------------------------------------

def recover(src, dst, *, overwrite=False, compression='zstd') -> RecoverStats:
    """Copy every message of a possibly truncated bag (crash, SIGKILL) into a complete bag.

    Reads the data section record by record and keeps everything up to the last complete,
    undamaged chunk (or un-chunked message); then writes ``dst`` like :class:`BagWriter`
    (folder or ``.mcap`` path) with the original schemas, topics, QoS, stamps and sequences.

    Parameters
    ----------
    src : str or os.PathLike
        Bag folder or ``.mcap`` file to read.
    dst : str or os.PathLike
        Output bag (must not exist unless ``overwrite``).

    Returns
    -------
    RecoverStats
    """
    src = os.fspath(src)
    display, files, _ = _bag_files(src)
    stats = {'messages': 0, 'chunks': 0, 'dropped': 0}
    reasons = []
    complete = True
    for file_path in files:
        with open(file_path, 'rb') as stream:
            data = stream.read()
        if data[:8] != MAGIC:
            raise BagError(f'{file_path}: not an MCAP file (bad magic bytes)')
        try:
            records = _iter_records(data, 8)
            opcode, body = next(records)
            profile, _ = _get_str(body, 0)
        except (_Truncated, StopIteration, struct.error, UnicodeDecodeError):
            raise BagError(f'{file_path}: nothing to recover (no complete header record)') \
                from None
        if opcode != _OP_HEADER:
            raise BagError(f'{file_path}: not an MCAP file (no header record)')
        if profile != PROFILE:
            raise BagError(f'{file_path}: MCAP profile {profile!r} is not a ROS 2 bag (want ros2)')
    writer = BagWriter(dst, compression=compression, overwrite=overwrite)
    try:
        for file_path in files:
            with open(file_path, 'rb') as stream:
                data = stream.read()
            ok, reason, dropped = _recover_file(data, writer, stats)
            complete = complete and ok
            stats['dropped'] += dropped
            reasons.append(f'{os.path.basename(file_path)}: {reason}')
    finally:
        writer.close()
    return RecoverStats(stats['messages'], len(writer.message_counts), stats['chunks'],
                        complete, stats['dropped'], '; '.join(reasons))


def _recover_file(data: bytes, writer: BagWriter, stats: dict) -> Tuple[bool, str, int]:
    """Copy the readable part of one file; (reached a clean end, reason, dropped bytes)."""
    summary = _FileSummary()
    topics: Dict[int, str] = {}
    off = 8
    header_len = 9 + _U64.unpack_from(data, 9)[0]
    off += header_len

    def topic_of(cid: int) -> Optional[str]:
        topic = topics.get(cid)
        if topic is None and cid in summary.channels:
            name, sid, metadata = summary.channels[cid]
            schema = summary.schemas.get(sid)
            if schema is None:
                return None
            writer.add_topic(name, schema[0], qos_yaml=metadata.get('offered_qos_profiles'),
                             type_hash=metadata.get('topic_type_hash', ''),
                             schema=(schema[1], schema[2]))
            topic = topics[cid] = name
        return topic

    def note(opcode, body):
        _note_definition(summary, opcode, body)
        if opcode == _OP_CHANNEL:  # topics without messages are kept too
            topic_of(_U16.unpack_from(body, 0)[0])

    def take(body):
        cid, sequence, log_time, publish_time = struct.unpack_from('<HIQQ', body, 0)
        topic = topic_of(cid)
        if topic is not None:
            writer.write(topic, bytes(body[22:]), log_time, publish_time, sequence)
            stats['messages'] += 1

    view = memoryview(data)
    size = len(data)
    while True:
        if off + 9 > size:
            return False, f'truncated after byte {off}', size - off
        opcode, length = _PREFIX.unpack_from(view, off)
        end = off + 9 + length
        if end > size:
            return False, f'record at byte {off} is cut off (crash during write)', size - off
        body = view[off + 9:end]
        if opcode in (_OP_DATA_END, _OP_FOOTER):
            return True, 'complete', 0
        try:
            if opcode == _OP_CHUNK:
                _, _, records = _parse_chunk(body, validate_crc=True)
                inner = list(_iter_records(records))  # whole chunk parsed before any write
                for inner_opcode, inner_body in inner:
                    if inner_opcode == _OP_MESSAGE:
                        take(inner_body)
                    else:
                        note(inner_opcode, inner_body)
                stats['chunks'] += 1
            elif opcode == _OP_MESSAGE:
                take(body)
            else:
                note(opcode, body)
        except (_Truncated, struct.error, ValueError, UnicodeDecodeError) as err:
            return False, f'damaged record at byte {off} ({err or "truncated"})', size - off
        off = end
