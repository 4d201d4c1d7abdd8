"""QoS profiles <-> rosbag2's ``offered_qos_profiles`` YAML (metadata version 9, reads 8 too)."""

from typing import List

import yaml

from exo_bag.errors import BagError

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
    """
    Return the ``offered_qos_profiles`` string rosbag2 Jazzy writes for a list of QoS profiles.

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


def qos_dicts(text) -> List[dict]:
    if text is None or (isinstance(text, str) and not text.strip()):
        return []
    data = yaml.safe_load(text) if isinstance(text, str) else text
    if data is None:
        return []
    if not isinstance(data, list) or not all(isinstance(item, dict) for item in data):
        raise ValueError('offered_qos_profiles is not a list of profiles')
    return data


def qos_from_yaml(text) -> list:
    """
    Parse rosbag2's ``offered_qos_profiles`` (version 9 strings or version 8 integers).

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
        items = qos_dicts(text)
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
