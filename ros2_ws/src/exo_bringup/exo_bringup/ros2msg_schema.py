"""
The ``ros2msg`` schema text of a ROS 2 message type, from its installed ``.msg`` files (no ROS).

A live viewer (Foxglove, Lichtblick) decodes a CDR message with the schema its server
advertises. For ROS 2 that schema is the ``ros2msg`` text of the MCAP convention (what rosbag2
writes into a bag): the type's own ``.msg`` file, then, for every message type it uses directly
or through others (each once, depth first, in field order), a separator line of 80 ``=``, a line
``MSG: <package>/<Name>`` and that type's ``.msg`` file::

    <sensor_msgs/msg/JointState.msg>
    ================================================================================
    MSG: std_msgs/Header
    <std_msgs/msg/Header.msg>
    ================================================================================
    MSG: builtin_interfaces/Time
    <builtin_interfaces/msg/Time.msg>

Two details make the text readable by every decoder this project checks (mcap_ros2's dynamic
decoder, rosbags and Lichtblick's ``@lichtblick/rosmsg``): the ``MSG:`` lines name a type
``package/Name`` (Lichtblick rejects ``MSG: std_msgs/msg/Header``), and a text that does not end
with a newline gets one before the next separator (a ``.msg`` file need not end with one; the
separator would otherwise be glued to its last field).

The files are found as ``<prefix>/share/<package>/msg/<Name>.msg`` under each prefix of
``AMENT_PREFIX_PATH`` (the PyPI wheels install theirs under the virtualenv's ``share/``, which
``env.sh`` adds to it) and ``sys.prefix``, the first match winning. The ``.msg`` texts go out as
they are in the files (comments included), as rosbag2 does.

Examples
--------
>>> text = schema_text('std_msgs/msg/String')
>>> 'MSG:' in text
False
>>> [line for line in schema_text('sensor_msgs/msg/JointState').splitlines()
...  if line.startswith('MSG:')]
['MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time']

"""

from __future__ import annotations

import functools
import os
from pathlib import Path
import sys
from typing import Iterable, List, Optional, Sequence, Tuple

__all__ = ['SEPARATOR', 'PRIMITIVE_TYPES', 'SchemaError', 'normalize_type', 'split_type',
           'message_dependencies', 'share_prefixes', 'find_msg_file', 'schema_text']

#: The line between two definitions (80 ``=``), as in rosbag2's and ROS 1's concatenations.
SEPARATOR = '=' * 80

#: The builtin field types of a ROS 2 ``.msg`` file (rosidl_adapter's PRIMITIVE_TYPES).
PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string', 'wstring',
    # ROS 1 names that rosidl still maps (time, duration) are not valid in ROS 2 files
))


class SchemaError(ValueError):
    """A type that cannot be resolved to installed ``.msg`` files (one-line message)."""


def split_type(name: str, package: Optional[str] = None) -> Tuple[str, str]:
    """
    Return ``(package, Name)`` of a message type name.

    Parameters
    ----------
    name : str
        ``pkg/msg/Name``, ``pkg/Name`` or (inside a ``.msg`` file of ``package``) ``Name``.
    package : str, optional
        The package a bare ``Name`` belongs to.

    Raises
    ------
    SchemaError
        For a name of another form, or a bare name without ``package``.

    """
    parts = name.split('/')
    if len(parts) == 3 and parts[1] == 'msg' and all(parts):
        return parts[0], parts[2]
    if len(parts) == 2 and all(parts):
        return parts[0], parts[1]
    if len(parts) == 1 and parts[0] and package:
        return package, parts[0]
    raise SchemaError(f'{name!r} is not a message type name (expected package/msg/Name)')


def normalize_type(name: str, package: Optional[str] = None) -> str:
    """Return ``pkg/msg/Name`` for any accepted spelling of a type (see :func:`split_type`)."""
    pkg, msg = split_type(name, package)
    return f'{pkg}/msg/{msg}'


def _field_type(line: str) -> Optional[str]:
    """Return the base type of a field or constant line of a ``.msg`` file (None: no field)."""
    tokens = line.strip().split(None, 1)
    if not tokens or tokens[0].startswith('#'):
        return None
    base = tokens[0].split('[', 1)[0]     # int32[], int32[3], int32[<=3]
    base = base.split('<=', 1)[0]         # string<=10
    return base


def message_dependencies(text: str, package: str) -> List[str]:
    """
    Return the message types (``pkg/msg/Name``) the fields of a ``.msg`` text use, in order.

    Parameters
    ----------
    text : str
        The ``.msg`` file's text.
    package : str
        Its package (for the fields that name a type of the same package by ``Name`` alone).

    Returns
    -------
    list of str
        Each type once, in the order of its first field; builtin types are left out.

    """
    out: List[str] = []
    for line in text.splitlines():
        base = _field_type(line)
        if base is None or base in PRIMITIVE_TYPES:
            continue
        name = normalize_type(base, package)
        if name not in out:
            out.append(name)
    return out


def share_prefixes(environ: Optional[dict] = None) -> Tuple[Path, ...]:
    """Return the install prefixes searched: ``AMENT_PREFIX_PATH``'s, then ``sys.prefix``."""
    env = os.environ if environ is None else environ
    prefixes = [Path(p) for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if Path(sys.prefix) not in prefixes:
        prefixes.append(Path(sys.prefix))
    return tuple(prefixes)


def find_msg_file(type_name: str, prefixes: Iterable[Path]) -> Path:
    """
    Return the ``share/<pkg>/msg/<Name>.msg`` file of ``type_name`` under the first prefix.

    Raises
    ------
    SchemaError
        When no prefix has it (the message names the type and the prefixes searched).

    """
    pkg, msg = split_type(type_name)
    searched = []
    for prefix in prefixes:
        path = Path(prefix) / 'share' / pkg / 'msg' / f'{msg}.msg'
        if path.is_file():
            return path
        searched.append(str(prefix))
    raise SchemaError(f'{pkg}/msg/{msg}: no share/{pkg}/msg/{msg}.msg under '
                      f'{", ".join(searched) or "(no prefix)"}')


def schema_text(type_name: str, prefixes: Optional[Sequence[Path]] = None) -> str:
    """
    Return the ``ros2msg`` schema text of ``type_name`` (see the module's description).

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Name`` (or ``pkg/Name``).
    prefixes : sequence of path, optional
        Install prefixes to search (default :func:`share_prefixes`).

    Returns
    -------
    str
        The concatenated definitions.

    Raises
    ------
    SchemaError
        When a ``.msg`` file of the type or of a type it uses is not installed, or cannot be
        read (one line naming the type).

    """
    prefixes = tuple(Path(p) for p in (share_prefixes() if prefixes is None else prefixes))
    return _schema_text(normalize_type(type_name), prefixes)


@functools.lru_cache(maxsize=256)
def _schema_text(type_name: str, prefixes: Tuple[Path, ...]) -> str:
    parts: List[str] = []
    seen = {type_name}

    def visit(name: str, text: str) -> None:
        pkg = split_type(name)[0]
        for dep in message_dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = _read(dep, prefixes, needed_by=name)
            dep_pkg, dep_msg = split_type(dep)
            parts.append(f'{SEPARATOR}\nMSG: {dep_pkg}/{dep_msg}\n{dep_text}')
            visit(dep, dep_text)

    root = _read(type_name, prefixes)
    parts.append(root)
    visit(type_name, root)
    return ''.join(p if p.endswith('\n') or i == len(parts) - 1 else p + '\n'
                   for i, p in enumerate(parts))


def _read(type_name: str, prefixes: Tuple[Path, ...], needed_by: Optional[str] = None) -> str:
    try:
        path = find_msg_file(type_name, prefixes)
        return path.read_text(encoding='utf-8')
    except SchemaError as exc:
        if needed_by:
            raise SchemaError(f'{exc} (used by {needed_by})') from None
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise SchemaError(f'{type_name}: cannot read its .msg file: {exc}') from None
