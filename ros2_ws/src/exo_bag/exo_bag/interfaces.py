"""
ROS interface types as rosbag2 stores them: names, classes, ``ros2msg`` definitions, hashes.

What the writer puts into Schema records and channel metadata (the algorithm of rosbag2_cpp's
``LocalMessageDefinitionSource``, ``.idl`` fallback included); the reader and the player use
:func:`message_class` to get the generated class of a recorded type.
"""

import importlib
import importlib.util
import json
import os
import re
import sys
from typing import Dict, List, Optional, Tuple

from exo_bag.errors import BagError


_DEFINITION_DELIMITER = '=' * 80 + '\n'
# rosbag2_cpp local_message_definition_source.cpp: field types of a .msg, includes of a .idl
_MSG_FIELD_TYPE_RE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_IDL_INCLUDE_RE = re.compile(r'(?:^|\n)#include\s+(?:"|<)([a-zA-Z0-9_/]+)\.idl(?:"|>)')
_PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'))
_ROS_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE_RE = re.compile(rf'^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$')


def split_type(type_name: str) -> Tuple[str, str, str]:
    match = _TYPE_RE.match(type_name)
    if not match:
        raise BagError(f'{type_name!r}: not a ROS interface type name (pkg/msg/Type)')
    pkg, namespace, name = match.groups()
    return pkg, namespace or 'msg', name


def full_type(type_name: str) -> str:
    pkg, namespace, name = split_type(type_name)
    return f'{pkg}/{namespace}/{name}'


def type_name_of(msg_or_class) -> str:
    """Full type name (``pkg/msg/Type``) of a generated ROS message instance or class."""
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    parts = cls.__module__.split('.')
    if len(parts) < 2:
        raise BagError(f'{cls!r}: not a generated ROS message class')
    return f'{parts[0]}/{parts[1]}/{cls.__name__}'


def message_class(type_name: str):
    """Return the generated Python class of ``type_name`` (``pkg/msg/Type`` or ``pkg/Type``)."""
    pkg, namespace, name = split_type(type_name)
    try:
        module = importlib.import_module(f'{pkg}.{namespace}')
        return getattr(module, name)
    except (ImportError, AttributeError):
        raise BagError(f'{type_name}: message type is not installed') from None


def share_dir(pkg: str) -> Optional[str]:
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
    pkg, namespace, name = split_type(type_name)
    share = share_dir(pkg)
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
        for dep in _definition_dependencies(text, extension, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += ('\n' + _DEFINITION_DELIMITER + marker + dep + '\n'
                           + append(dep, depth - 1))
        return result

    root = append(type_name, 50)
    if extension == '.idl':
        root = _DEFINITION_DELIMITER + marker + type_name + '\n' + root
    return root


def definition_with_encoding(type_name: str) -> Tuple[str, str]:
    full = full_type(type_name)
    try:
        return 'ros2msg', _complete_definition(full, '.msg')
    except FileNotFoundError:
        pass
    try:
        return 'ros2idl', _complete_definition(full, '.idl')
    except FileNotFoundError as err:
        raise BagError(f'{full}: no .msg or .idl definition installed (missing {err})') from None


def message_definition(type_name: str) -> str:
    """
    Return the complete ``ros2msg`` definition of ``type_name`` as rosbag2 Jazzy stores it.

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
    encoding, text = definition_with_encoding(type_name)
    if encoding != 'ros2msg':
        raise BagError(f'{full_type(type_name)}: no .msg definition installed (IDL only)')
    return text


def type_hash(type_name: str) -> Optional[str]:
    """
    Return the ``RIHS01_...`` type description hash of an installed type, or None if not found.

    Read from the type description (``share/<pkg>/msg/<Type>.json``) that rosidl generates
    along with the type support; it is the hash DDS discovery reports for that type.
    """
    path = _interface_file(full_type(type_name), '.json')
    if path is None:
        return None
    try:
        with open(path, encoding='utf-8') as stream:
            hashes = json.load(stream).get('type_hashes', [])
    except (OSError, ValueError):
        return None
    full = full_type(type_name)
    for entry in hashes:
        if entry.get('type_name') == full:
            return entry.get('hash_string') or None
    return None


installed_type_hash = type_hash  # BagWriter.add_topic has a parameter of the same name
