"""``ros2 bag info``'s text: rosbag2's ``format_bag_meta_data`` for an open bag."""

from exo_bag.metadata import SERIALIZATION_FORMAT, STORAGE_ID
from exo_bag.reader import BagReader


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
    """
    Format the bag summary as ``ros2 bag info`` prints it.

    As rosbag2's ``format_bag_meta_data`` does.
    """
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
