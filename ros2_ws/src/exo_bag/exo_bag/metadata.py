"""
rosbag2's BagMetadata (``metadata.yaml``, the ``rosbag2`` MCAP metadata record) and bag folders.

The writer stores the same mapping twice, as rosbag2 Jazzy does: in the file's ``rosbag2``
Metadata record (``serialized_metadata``) and, for a bag folder, in ``metadata.yaml`` under
``rosbag2_bagfile_information`` (version 9, yaml-cpp layout). ``custom_data`` is rosbag2's
string-to-string map of user metadata (this project: ``scenario``, ``controller``).
:func:`bag_files` finds the files of a bag folder (``relative_file_paths``) or a bare ``.mcap``.
"""

import glob
import json
import os
import re
from typing import Dict, Iterable, List, Optional, Tuple

import yaml

from exo_bag.errors import BagError

#: rosbag2 metadata version written (ROS 2 Jazzy).
METADATA_VERSION = 9
ROS_DISTRO = 'jazzy'
STORAGE_ID = 'mcap'
SERIALIZATION_FORMAT = 'cdr'
#: Top-level key of ``metadata.yaml``.
YAML_ROOT = 'rosbag2_bagfile_information'


_PLAIN_SCALAR = re.compile(r'^[A-Za-z0-9_/.][A-Za-z0-9_/.\-]*$')
_YAML_SPECIAL = re.compile(r'^(?:~|null|true|false|yes|no|on|off|y|n|[-+]?[0-9][0-9_.eE+\-]*)$',
                           re.IGNORECASE)


def _scalar(value: str) -> str:
    if value and _PLAIN_SCALAR.match(value) and not _YAML_SPECIAL.match(value):
        return value
    return json.dumps(value)


def bag_metadata_lines(*, files, start_ns, end_ns, count, channels, qos_of,
                       custom_data=None) -> List[str]:
    """
    Lines of rosbag2's BagMetadata mapping (top level, no ``rosbag2_bagfile_information``).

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


def metadata_yaml_text(lines: List[str]) -> str:
    """``metadata.yaml`` for the lines of :func:`bag_metadata_lines`."""
    return '\n'.join([YAML_ROOT + ':'] + ['  ' + line for line in lines]) + '\n'


def custom_data_of(docs: Iterable[dict]) -> Dict[str, str]:
    """rosbag2 ``custom_data`` of the first BagMetadata mapping that has one (else empty)."""
    for doc in docs:
        data = doc.get('custom_data')
        if isinstance(data, dict):
            return {str(k): str(v) for k, v in data.items()}
    return {}


def bag_files(path: str) -> Tuple[str, List[str], Optional[dict]]:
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
                meta = (yaml.safe_load(stream) or {}).get(YAML_ROOT)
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
