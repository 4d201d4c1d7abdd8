"""
Read rosbag2 MCAP bags (bag folders and bare ``.mcap`` files) through the ``mcap`` library.

Each file is opened with ``mcap``'s :class:`~mcap.reader.SeekingReader`: header and profile, the
summary (schemas, channels, statistics, chunk indexes), the ``rosbag2`` metadata record; files
without a summary or statistics are scanned once with its :class:`~mcap.stream_reader.
StreamReader`. Two checks the library does not make are kept: the footer must be there (else the
recording did not close: "try ``ros2 bag recover``") and the summary CRC must match.

The messages of a chunk are taken out of the chunk record by
:func:`exo_bag.records.chunk_messages` instead of the library's ``breakup_chunk`` /
``iter_messages``: on the 8 s experiment bag, which ``report`` and ``replay`` read whole,
``benchmarks/bench_bag.py`` measures the library's chunk decoding at 3x and its ``iter_messages``
at 6x the time per message of this reader (``benchmarks/README.md``). Decoding is
``rclpy.serialization``'s (:meth:`BagReader.decoded`).

Every error is a :class:`~exo_bag.errors.BagError` of one line naming the file.
"""

import heapq
import os
import struct
from typing import Dict, Iterable, Iterator, List, NamedTuple, Optional, Tuple
import zlib

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import SeekingReader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
import yaml

from exo_bag.errors import BagError
from exo_bag.interfaces import message_class
from exo_bag.metadata import bag_files, custom_data_of
from exo_bag.records import chunk_messages, FOOTER_LEN, MAGIC, OP_FOOTER, PROFILE, Truncated

__all__ = ['BagMessage', 'BagReader', 'TopicInfo', 'open_bag']

#: What the mcap library (and zstd/lz4 under it) raises for damaged or cut data.
_READ_ERRORS = (McapError, struct.error, ValueError, UnicodeDecodeError, EOFError, KeyError,
                Truncated)


class TopicInfo(NamedTuple):
    """One topic of a bag: name, full type, message count, offered QoS (YAML) and type hash."""

    name: str
    type: str  # noqa: A003 - public field name, as rosbag2's TopicMetadata.type
    count: int
    qos_yaml: str
    type_hash: str


class BagMessage(NamedTuple):
    """One recorded message: raw CDR ``data`` with receive (log) and source (publish) stamps."""

    topic: str
    type: str  # noqa: A003 - public field name (the message's full type)
    data: bytes
    log_time_ns: int
    publish_time_ns: int


class _FileSummary:
    """Schemas, channels, statistics, chunk indexes and rosbag2 metadata of one MCAP file."""

    def __init__(self):
        self.schemas: Dict[int, Tuple[str, str, bytes]] = {}
        self.channels: Dict[int, Tuple[str, int, Dict[str, str]]] = {}
        self.counts: Dict[int, int] = {}
        self.message_count = 0
        self.start = 0
        self.end = 0
        self.chunks: List[Tuple[int, int, int, int]] = []  # start, end, offset, length
        self.metadata: Dict[str, Dict[str, str]] = {}


def _truncated(path: str, what: str = ' (no summary/footer: the recording did not close)') -> \
        BagError:
    return BagError(f'{path}: truncated MCAP file{what}; try `ros2 bag recover {path} OUTPUT`')


class _McapFile:
    """One MCAP file opened for reading (checked: magic, header, ros2 profile, footer)."""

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
        path, fh = self.path, self._fh
        self.size = os.fstat(fh.fileno()).st_size
        if fh.read(8) != MAGIC:
            raise BagError(f'{path}: not an MCAP file (bad magic bytes)')
        fh.seek(0)
        self._reader = SeekingReader(fh, validate_crcs=True)
        try:
            header = self._reader.get_header()
        except EndOfFile:
            raise _truncated(path, ' (no header)') from None
        except _READ_ERRORS:
            raise BagError(f'{path}: corrupt MCAP header record') from None
        self.profile, self.library = header.profile, header.library
        if self.profile != PROFILE:
            raise BagError(f'{path}: MCAP profile {self.profile!r} is not a ROS 2 bag (want ros2)')
        header_end = fh.tell()
        tail_len = FOOTER_LEN + 8
        if self.size < header_end + tail_len:
            raise _truncated(path)
        fh.seek(self.size - tail_len)
        tail = fh.read(tail_len)
        if tail[-8:] != MAGIC or tail[0] != OP_FOOTER:
            raise _truncated(path)
        summary_start, _, crc = struct.unpack_from('<QQI', tail, 9)
        self.summary = self._read_summary(summary_start, crc)

    def _read_summary(self, summary_start: int, crc: int) -> _FileSummary:
        path, fh = self.path, self._fh
        footer_pos = self.size - FOOTER_LEN - 8
        summary = _FileSummary()
        if summary_start == 0:
            self._scan_into(summary)
            return summary
        if not 8 <= summary_start <= footer_pos:
            raise BagError(f'{path}: corrupt MCAP footer (summary offset out of range)')
        if crc:  # the library does not check the summary CRC
            fh.seek(summary_start)
            blob = fh.read(footer_pos - summary_start)
            footer_head = fh.read(9 + 16)
            if zlib.crc32(footer_head, zlib.crc32(blob)) != crc:
                raise BagError(f'{path}: corrupt MCAP summary (CRC mismatch)')
        try:
            lib = self._reader.get_summary()
            for sid, schema in lib.schemas.items():
                summary.schemas[sid] = (schema.name, schema.encoding, bytes(schema.data))
            for cid, channel in lib.channels.items():
                summary.channels[cid] = (channel.topic, channel.schema_id, dict(channel.metadata))
            stats = lib.statistics
            for index in lib.chunk_indexes:
                summary.chunks.append((index.message_start_time, index.message_end_time,
                                       index.chunk_start_offset, index.chunk_length))
            for record in self._reader.iter_metadata():
                if record.name == 'rosbag2':
                    summary.metadata[record.name] = dict(record.metadata)
        except _READ_ERRORS:
            raise BagError(f'{path}: corrupt MCAP summary section') from None
        if stats is None or (stats.message_count and not summary.chunks):
            # un-chunked files (or no statistics): read the data section once
            self._scan_into(summary)
        else:
            summary.counts = dict(stats.channel_message_counts)
            summary.message_count = stats.message_count
            summary.start, summary.end = stats.message_start_time, stats.message_end_time
        return summary

    def _records(self):
        """Every record of the file, chunks expanded and checked (the library's StreamReader)."""
        self._fh.seek(0)
        return StreamReader(self._fh, validate_crcs=True).records

    def _scan_into(self, summary: _FileSummary) -> None:
        """Fill counts/times (and schemas/channels, rosbag2 metadata) by reading every record."""
        summary.message_count = 0
        summary.counts = {}
        start, end = None, 0
        try:
            for record in self._records():
                if isinstance(record, Message):
                    cid = record.channel_id
                    summary.counts[cid] = summary.counts.get(cid, 0) + 1
                    summary.message_count += 1
                    log_time = record.log_time
                    start = log_time if start is None or log_time < start else start
                    end = max(end, log_time)
                elif isinstance(record, Schema):
                    summary.schemas.setdefault(
                        record.id, (record.name, record.encoding, bytes(record.data)))
                elif isinstance(record, Channel):
                    summary.channels.setdefault(
                        record.id, (record.topic, record.schema_id, dict(record.metadata)))
                elif isinstance(record, Metadata) and record.name == 'rosbag2':
                    summary.metadata[record.name] = dict(record.metadata)
        except _READ_ERRORS:
            raise BagError(f'{self.path}: corrupt MCAP data section') from None
        summary.start = start or 0
        summary.end = end

    def read_chunk_messages(self, offset: int, length: int) -> List[tuple]:
        """(log_time, publish_time, channel id, data) of the messages of one chunk."""
        self._fh.seek(offset)
        record = self._fh.read(length)
        try:
            if len(record) < length:
                raise ValueError('chunk cut off')
            return chunk_messages(record)
        except (Truncated, struct.error, ValueError) as err:
            raise BagError(f'{self.path}: corrupt chunk at byte {offset} ({err or "truncated"})') \
                from None

    def read_unchunked_messages(self) -> List[tuple]:
        out = []
        try:
            for record in self._records():
                if isinstance(record, Message):
                    out.append((record.log_time, record.publish_time, record.channel_id,
                                bytes(record.data)))
        except _READ_ERRORS:
            raise BagError(f'{self.path}: corrupt MCAP data section') from None
        return out

    def close(self):
        self._fh.close()


class BagReader:
    """
    A rosbag2 MCAP bag opened for reading (a bag folder or a bare ``.mcap`` file).

    Use :func:`open_bag`. Attributes: ``path``, ``files``, ``size``, ``ros_distro``,
    ``custom_data`` (rosbag2's user metadata, e.g. ``{'scenario': 'rehab'}``); properties
    ``topics``, ``start_ns``, ``end_ns``, ``message_count``.
    """

    def __init__(self, path):
        path = os.fspath(path)
        self.path, file_paths, self._yaml = bag_files(path)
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
        """Return the BagMetadata mappings of the bag: metadata.yaml's, then each file's record."""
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
        return custom_data_of(self._bag_info())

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
        """
        Messages in log-time order (ties in file order).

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
                    index, self._files[index].read_chunk_messages(offset, length), wanted,
                    start_ns)
                continue
            per_chunk = []
            for _, _, index, offset, length in sorted(group, key=lambda c: (c[2], c[3])):
                per_chunk.append(self._sorted(
                    index, self._files[index].read_chunk_messages(offset, length),
                    wanted, start_ns))
            yield from heapq.merge(*per_chunk, key=lambda m: m.log_time_ns)

    def message_class(self, type_name: str):
        """Return the Python class of a recorded type (cached)."""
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
    """
    Open a bag folder or a bare ``.mcap`` file for reading.

    Raises
    ------
    BagError
        One line naming the file: missing, not MCAP, truncated (use :func:`recover`),
        not the ros2 profile, corrupt.

    """
    return BagReader(path)
