"""
Recovery of a bag whose recording did not close (crash, SIGKILL): every complete chunk.

The file is walked record by record (:mod:`exo_bag.records`) rather than through the ``mcap``
library: the library's readers stop at the first damaged or cut record without saying where it
starts, and recovery must keep everything before it and report the byte offset. The output is
written by :class:`~exo_bag.writer.BagWriter` with the original schemas, topics, QoS, stamps
and sequence numbers.
"""

import os
import struct
from typing import Dict, NamedTuple, Optional, Tuple

from exo_bag.errors import BagError
from exo_bag.metadata import bag_files
from exo_bag.records import (get_str, iter_records, MAGIC, note_definition, OP_CHANNEL, OP_CHUNK,
                             OP_DATA_END, OP_FOOTER, OP_HEADER, OP_MESSAGE, parse_chunk, PREFIX,
                             PROFILE, Truncated, U16, U64)
from exo_bag.writer import BagWriter

__all__ = ['RecoverStats', 'recover']


class RecoverStats(NamedTuple):
    """
    What :func:`recover` got out of a bag.

    ``complete`` is true when the source already had a clean end (nothing was lost);
    ``reason`` says where reading stopped; ``dropped_bytes`` is the unreadable tail.
    """

    messages: int
    topics: int
    chunks: int
    complete: bool
    dropped_bytes: int
    reason: str


def recover(src, dst, *, overwrite=False, compression='zstd') -> RecoverStats:
    """
    Copy every message of a possibly truncated bag (crash, SIGKILL) into a complete bag.

    Reads the data section record by record and keeps everything up to the last complete,
    undamaged chunk (or un-chunked message); then writes ``dst`` like :class:`BagWriter`
    (folder or ``.mcap`` path) with the original schemas, topics, QoS, stamps and sequences.

    Parameters
    ----------
    src : str or os.PathLike
        Bag folder or ``.mcap`` file to read.
    dst : str or os.PathLike
        Output bag (must not exist unless ``overwrite``).
    overwrite : bool
        Replace an existing ``dst``.
    compression : {'zstd', 'lz4', 'none'}
        Chunk compression of ``dst`` (as :class:`BagWriter`'s).

    Returns
    -------
    RecoverStats

    """
    src = os.fspath(src)
    display, files, _ = bag_files(src)
    stats = {'messages': 0, 'chunks': 0, 'dropped': 0}
    reasons = []
    complete = True
    for file_path in files:
        with open(file_path, 'rb') as stream:
            data = stream.read()
        if data[:8] != MAGIC:
            raise BagError(f'{file_path}: not an MCAP file (bad magic bytes)')
        try:
            records = iter_records(data, 8)
            opcode, body = next(records)
            profile, _ = get_str(body, 0)
        except (Truncated, StopIteration, struct.error, UnicodeDecodeError):
            raise BagError(f'{file_path}: nothing to recover (no complete header record)') \
                from None
        if opcode != OP_HEADER:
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
    schemas: Dict[int, tuple] = {}
    channels: Dict[int, tuple] = {}
    topics: Dict[int, str] = {}
    off = 8
    header_len = 9 + U64.unpack_from(data, 9)[0]
    off += header_len

    def topic_of(cid: int) -> Optional[str]:
        topic = topics.get(cid)
        if topic is None and cid in channels:
            name, sid, metadata = channels[cid]
            schema = schemas.get(sid)
            if schema is None:
                return None
            writer.add_topic(name, schema[0], qos_yaml=metadata.get('offered_qos_profiles'),
                             type_hash=metadata.get('topic_type_hash', ''),
                             schema=(schema[1], schema[2]))
            topic = topics[cid] = name
        return topic

    def note(opcode, body):
        note_definition(schemas, channels, opcode, body)
        if opcode == OP_CHANNEL:  # topics without messages are kept too
            topic_of(U16.unpack_from(body, 0)[0])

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
        opcode, length = PREFIX.unpack_from(view, off)
        end = off + 9 + length
        if end > size:
            return False, f'record at byte {off} is cut off (crash during write)', size - off
        body = view[off + 9:end]
        if opcode in (OP_DATA_END, OP_FOOTER):
            return True, 'complete', 0
        try:
            if opcode == OP_CHUNK:
                _, _, records = parse_chunk(body, validate_crc=True)
                inner = list(iter_records(records))  # whole chunk parsed before any write
                for inner_opcode, inner_body in inner:
                    if inner_opcode == OP_MESSAGE:
                        take(inner_body)
                    else:
                        note(inner_opcode, inner_body)
                stats['chunks'] += 1
            elif opcode == OP_MESSAGE:
                take(body)
            else:
                note(opcode, body)
        except (Truncated, struct.error, ValueError, UnicodeDecodeError) as err:
            return False, f'damaged record at byte {off} ({err or "truncated"})', size - off
        off = end
