"""
Write rosbag2-compatible MCAP bags (ROS 2 Jazzy's ``rosbag2_storage_mcap`` format).

:class:`BagWriter` serves every writer of the project: the in-process experiment and the graph's
``recorder``. The MCAP records are written by this module itself (the ``mcap`` package's Python
``Writer`` costs about 3x as much per message, see ``benchmarks/bench_bag.py``: too slow for the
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

Write errors (disk full, I/O error): every record group (header; a topic's schema and channel;
a chunk with its message indexes) is written completely or not at all as far as the file is
concerned: a failed write raises :class:`~exo_bag.errors.BagWriteError` and cuts the file back
to the end of the last complete group (which also frees the space the partial group took).
From then on the writer accepts no more data; :meth:`BagWriter.close` writes the summary and
``metadata.yaml`` for what was written if there is room (``ros2 bag info`` reads the bag), and
otherwise leaves a file that ends at the last complete chunk (``ros2 bag recover`` gets every
message of it). :attr:`BagWriter.summary_written` says which.

Deliberate differences from rosbag2: ``wstring`` counts as a primitive when dependencies are
looked for (rosbag2 would look for a message named ``pkg/wstring`` and fall back to IDL), and
the chunk CRC is written (rosbag2 sets ``noChunkCRC``), so that :func:`exo_bag.recover.recover`
can tell a damaged chunk from a good one.
"""

import errno
import os
import struct
from typing import Dict, List, Optional, Tuple
import zlib

import yaml

from exo_bag.cdr import cdr_plan, compile_walker, normalized
from exo_bag.errors import BagError, BagWriteError, describe_os_error
from exo_bag.interfaces import definition_with_encoding, full_type, type_name_of
from exo_bag.interfaces import type_hash as installed_type_hash
from exo_bag.metadata import bag_metadata_lines, metadata_yaml_text, SERIALIZATION_FORMAT
from exo_bag.qos_yaml import qos_dicts
from exo_bag.records import (channel_record, COMPRESSIONS, encode_str, encode_str_map, LIBRARY,
                             MAGIC, mcap_record, MSG_HEADER, MSG_HEADER_LEN, OP_CHANNEL, OP_CHUNK,
                             OP_CHUNK_INDEX, OP_DATA_END, OP_FOOTER, OP_HEADER, OP_MESSAGE,
                             OP_MESSAGE_INDEX, OP_METADATA, OP_METADATA_INDEX, OP_SCHEMA,
                             OP_STATISTICS, OP_SUMMARY_OFFSET, PREFIX, PROFILE, QQ, schema_record,
                             U16, U32, U64, ZSTD_LEVEL)

__all__ = ['BagWriter', 'BagWriteError', 'check_output']


class _Channel:
    """Per-topic write state (slots: attribute access is the cheapest per-message lookup)."""

    __slots__ = ('id', 'topic', 'type', 'qos_yaml', 'type_hash', 'index', 'count', 'committed')

    def __init__(self, channel_id, topic, type_name, qos_yaml, type_hash_):
        self.id = channel_id
        self.topic = topic
        self.type = type_name
        self.qos_yaml = qos_yaml
        self.type_hash = type_hash_
        self.index = bytearray()  # (log_time, offset) pairs of the open chunk
        self.count = 0  # messages accepted (written chunks + the open chunk)
        self.committed = 0  # messages in chunks written to the file


def bag_paths(path) -> Tuple[str, str, str, bool]:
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
    """
    Raise :class:`BagError` if :class:`BagWriter` would refuse ``path`` (no side effects).

    A bag folder counts as existing when it holds anything; a bare ``.mcap`` when the file
    exists. A folder that would have to be created below a file, or in (or as) a folder this
    process may not write, is refused too; the message names the path and the reason.
    """
    folder, file_path, _, bare = bag_paths(path)
    shown = os.fspath(path)
    if bare:
        if os.path.isdir(file_path):
            raise BagError(f'{shown}: is a folder, not an .mcap file')
        if os.path.exists(file_path):
            if not overwrite:
                raise BagError(f'{shown}: output already exists (use overwrite)')
            if not os.access(file_path, os.W_OK):
                raise BagError(f'{shown}: cannot overwrite (not writable)')
        _check_creatable(shown, folder)
        return
    if os.path.exists(folder) and not os.path.isdir(folder):
        raise BagError(f'{shown}: exists and is not a folder')
    if os.path.isdir(folder) and os.listdir(folder) and not overwrite:
        raise BagError(f'{shown}: output already exists (use overwrite)')
    _check_creatable(shown, folder)


def _check_creatable(shown: str, folder: str) -> None:
    """Refuse a ``folder`` that cannot be written or created (nearest existing ancestor)."""
    if os.path.isdir(folder):
        if not os.access(folder, os.W_OK | os.X_OK):
            raise BagError(f'{shown}: cannot write in {folder} ({_unwritable_reason(folder)})')
        return
    ancestor = os.path.dirname(folder)
    while ancestor and not os.path.lexists(ancestor) and ancestor != os.path.dirname(ancestor):
        ancestor = os.path.dirname(ancestor)
    if not os.path.isdir(ancestor):
        raise BagError(f'{shown}: cannot create folder ({ancestor} is not a folder)')
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise BagError(f'{shown}: cannot create folder in {ancestor} '
                       f'({_unwritable_reason(ancestor)})')


def _unwritable_reason(folder: str) -> str:
    """Say why this process may not write ``folder``: read-only file system or permissions."""
    try:
        if os.statvfs(folder).f_flag & os.ST_RDONLY:
            return 'read-only file system'
    except OSError:
        pass
    return 'permission denied'


class BagWriter:
    """
    Write a rosbag2-compatible MCAP bag.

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

    Raises
    ------
    BagError
        The output is refused (exists, cannot be created).
    BagWriteError
        From the constructor and from :meth:`add_topic`, :meth:`write`, :meth:`flush` or
        :meth:`close`: writing the file failed (see the module docstring for what is kept).

    """

    def __init__(self, path, *, compression='zstd', chunk_size=1024 * 1024, overwrite=False,
                 write_metadata_yaml=None):
        folder, file_path, rel, bare = bag_paths(path)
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
        self._good = 0  # end of the last complete record group in the file
        self._error: Optional[BagWriteError] = None
        self._error_reported = False
        self.summary_written = False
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
        try:
            self._emit(MAGIC + mcap_record(OP_HEADER, encode_str(PROFILE) + encode_str(LIBRARY)))
        except BagWriteError:
            self._closed = True
            self._fh.close()
            try:  # an empty or cut header is no bag: leave no file behind
                os.remove(self._file_path)
            except OSError:
                pass
            raise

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
        """Write ``data`` completely (an unbuffered file may take part of it); OSError."""
        view = memoryview(data)
        write = self._fh.write
        while view:
            n = write(view)
            if not n:
                raise OSError(errno.EIO, 'write accepted no bytes')
            self._pos += n
            view = view[n:]

    def _emit(self, *parts, salvage=False) -> None:
        """
        Write one record group (all of it or, as far as the file is concerned, nothing).

        On an OSError the file is cut back to the end of the last complete group; the first
        error is kept and raised as :class:`BagWriteError` (``salvage``: the OSError itself,
        the writer is already failed).
        """
        if self._error is not None and not salvage:
            self._error_reported = True
            raise self._error
        try:
            for part in parts:
                self._out(part)
        except OSError as err:
            self._rewind()
            if salvage:
                raise
            self._error = BagWriteError(
                f'{self._file_path}: write failed: {describe_os_error(err)}', err.errno)
            self._discard_open_chunk()
            self._error_reported = True
            raise self._error from None
        self._good = self._pos

    def _rewind(self) -> None:
        """Cut the file back to the last complete record group (best effort)."""
        try:
            self._fh.truncate(self._good)
            self._fh.seek(self._good)
            self._pos = self._good
        except (OSError, ValueError):
            pass

    def _discard_open_chunk(self) -> None:
        """Forget the messages not yet written (after a write error)."""
        self._buf = bytearray()
        self._chunk_messages = 0
        self._chunk_start = None
        self._chunk_end = 0
        self._chunk_sorted = True
        for ch in self._channel_list:
            ch.index = bytearray()
            ch.count = ch.committed

    @property
    def error(self) -> Optional[BagWriteError]:
        """Return the first write error; None while every write succeeded."""
        return self._error

    # -- topics ----------------------------------------------------------------------------

    def add_topic(self, name, type_name, *, qos_yaml=None, type_hash=None, schema=None) -> int:
        """
        Register a topic (idempotent per name); returns its MCAP channel id.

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
        full = full_type(type_name)
        if existing is not None:
            if existing.type != full:
                raise BagError(f'{name}: already added with type {existing.type}, not {full}')
            return existing.id
        if self._error is not None:
            self._error_reported = True
            raise self._error
        schema_id = self._schemas.get(full)
        new_schema = None
        if schema_id is None:
            if schema is None:
                encoding, text = definition_with_encoding(full)
                data = text.encode('utf-8')
            else:
                encoding, data = schema[0], bytes(schema[1])
            schema_id = len(self._schemas) + 1
            new_schema = schema_record(schema_id, full, encoding, data)
        if type_hash is None:
            type_hash = installed_type_hash(full)
        qos_text = '[]' if qos_yaml is None else str(qos_yaml)
        metadata = {'offered_qos_profiles': qos_text}
        if type_hash:
            metadata['topic_type_hash'] = str(type_hash)
        channel = _Channel(len(self._channel_list) + 1, name, full, qos_text, type_hash or '')
        if channel.id > 0xFFFF:
            raise BagError(f'{name}: too many topics for one MCAP file')
        record = channel_record(channel.id, schema_id, name, SERIALIZATION_FORMAT, metadata)
        self._emit(*([new_schema] if new_schema else []), record)
        if new_schema:
            self._schemas[full] = schema_id
            self._schema_records.append(new_schema)
        self._channel_records.append(record)
        self._channels[name] = channel
        self._channel_list.append(channel)
        return channel.id

    # -- messages --------------------------------------------------------------------------

    def write(self, topic, data, log_time_ns, publish_time_ns=None, sequence=0) -> None:
        """
        Append one serialized (CDR) message to ``topic``, written unchanged.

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
        ch.index += QQ.pack(log_time_ns, len(buf))
        buf += MSG_HEADER.pack(OP_MESSAGE, MSG_HEADER_LEN + len(data), ch.id,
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
        """
        Serialize a ROS message (no ``rclpy.init`` needed) and write it to ``topic``.

        The topic is added with the message's type if it was not added before.
        """
        from rclpy.serialization import serialize_message
        if topic not in self._channels:
            self.add_topic(topic, type_name_of(msg))
        self.write(topic, self._exact(msg, serialize_message(msg)), log_time_ns, publish_time_ns)

    def _exact(self, msg, data: bytes) -> bytes:
        """
        Return ``data`` as DDS sends it.

        rclpy's serializer leaves junk in padding and at the end.
        """
        cls = type(msg)
        try:
            plan = self._cdr_plans[cls]
        except KeyError:
            try:
                layout = cdr_plan(cls)
                plan = (layout, compile_walker(layout))
            except (ValueError, AttributeError, BagError):
                plan = None
            self._cdr_plans[cls] = plan
        if plan is None:
            return data
        try:
            return normalized(data, plan[0], plan[1])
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
        self._check_open()
        if self._error is not None:
            self._discard_open_chunk()
            self._error_reported = True
            raise self._error
        if not self._chunk_messages:
            return
        buf = self._buf
        uncompressed_size = len(buf)
        crc = zlib.crc32(buf)
        data = self._compress(buf) if self._compress is not None else bytes(buf)
        name = self._compression_name
        head = (struct.pack('<QQQI', self._chunk_start, self._chunk_end, uncompressed_size, crc)
                + U32.pack(len(name)) + name + U64.pack(len(data)))
        chunk_record_head = PREFIX.pack(OP_CHUNK, len(head) + len(data)) + head
        chunk_offset = self._pos
        chunk_length = len(chunk_record_head) + len(data)
        index_offset = chunk_offset + chunk_length
        parts = []
        offsets = []
        counts = []
        index_len = 0
        for ch in self._channel_list:
            if not ch.index:
                continue
            pairs = ch.index
            counts.append((ch, len(pairs) // QQ.size))
            if not self._chunk_sorted:
                pairs = b''.join(QQ.pack(t, o) for t, o in sorted(QQ.iter_unpack(pairs)))
            record = (PREFIX.pack(OP_MESSAGE_INDEX, 6 + len(pairs)) + U16.pack(ch.id)
                      + U32.pack(len(pairs)) + pairs)
            offsets.append(U16.pack(ch.id) + U64.pack(index_offset + index_len))
            index_len += len(record)
            parts.append(record)
            ch.index = bytearray()
        self._emit(chunk_record_head, data, b''.join(parts))
        for ch, n in counts:
            ch.committed += n
        offsets_blob = b''.join(offsets)
        body = (struct.pack('<QQQQ', self._chunk_start, self._chunk_end, chunk_offset,
                            chunk_length)
                + U32.pack(len(offsets_blob)) + offsets_blob + U64.pack(index_len)
                + U32.pack(len(name)) + name + U64.pack(len(data)) + U64.pack(uncompressed_size))
        self._chunk_indexes.append(mcap_record(OP_CHUNK_INDEX, body))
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
                return qos_dicts(ch.qos_yaml)
            except (ValueError, yaml.YAMLError):
                return []

        return bag_metadata_lines(files=[self._rel], start_ns=start, end_ns=self._end,
                                  count=count, channels=self._channel_list, qos_of=qos_of,
                                  custom_data=self._custom)

    def close(self) -> None:
        """
        Write the last chunk, the summary and footer, then ``metadata.yaml``; idempotent.

        After a write error (here or earlier) the summary and ``metadata.yaml`` describe what
        the file holds, if there is room for them (:attr:`summary_written`); else the file ends
        at its last complete chunk. Raises :class:`BagWriteError` if the first write error
        happens here (an error already raised by an earlier call is not raised again).
        """
        if self._closed:
            return
        lines = None
        try:
            if self._error is None:
                try:
                    self._finish_chunk()
                    lines = self._write_tail(salvage=False)
                except BagWriteError:
                    self._error_reported = False  # first raised here: close raises it
            if self._error is not None:
                lines = None
                for with_metadata in (True, False):  # the rewind freed the failed group's space
                    try:
                        lines = self._write_tail(salvage=True, with_metadata=with_metadata)
                        break
                    except OSError:
                        continue
        finally:
            self._closed = True
            try:
                self._fh.close()
            except OSError:
                pass
        self.summary_written = lines is not None
        if lines is not None and self._write_yaml:
            tmp = self._yaml_path + '.tmp'
            try:
                with open(tmp, 'w', encoding='utf-8') as stream:
                    stream.write(metadata_yaml_text(lines))
                os.replace(tmp, self._yaml_path)
            except OSError as err:
                try:
                    os.remove(tmp)
                except OSError:
                    pass
                if self._error is None:  # the .mcap is complete; readers do not need the yaml
                    self._error = BagWriteError(
                        f'{self._yaml_path}: write failed: {describe_os_error(err)}',
                        err.errno)
        if self._error is not None and not self._error_reported:
            self._error_reported = True
            raise self._error

    def _write_tail(self, *, salvage: bool, with_metadata: bool = True):
        """
        Write the rosbag2 metadata record, Data End, summary and footer; return their lines.

        Without ``with_metadata`` (the smallest tail, when the disk is full) the rosbag2
        metadata record is left out: readers then take ``metadata.yaml``, or the summary alone.
        """
        lines = self._metadata_lines()
        serialized = '\n'.join(lines)
        meta_offset = self._pos
        meta_record = meta_index = b''
        if with_metadata:
            meta_record = mcap_record(OP_METADATA, encode_str('rosbag2')
                                      + encode_str_map({'serialized_metadata': serialized}))
            meta_index = mcap_record(OP_METADATA_INDEX, QQ.pack(meta_offset, len(meta_record))
                                     + encode_str('rosbag2'))
        data_end = mcap_record(OP_DATA_END, U32.pack(0))
        indexes = self._metadata_indexes + ([meta_index] if meta_index else [])
        summary = self._summary(meta_offset + len(meta_record) + len(data_end), indexes)
        self._emit(meta_record, data_end, summary, salvage=salvage)
        self._metadata_indexes = indexes
        return lines

    def _summary(self, summary_start: int, metadata_indexes: List[bytes]) -> bytes:
        """Return the summary section, footer and closing magic for ``summary_start``."""
        groups = []
        blob = bytearray()
        start = self._start if self._start is not None else 0
        counts = b''.join(U16.pack(ch.id) + U64.pack(ch.count) for ch in self._channel_list)
        stats = mcap_record(OP_STATISTICS, struct.pack(
            '<QHIIIIQQ', sum(ch.count for ch in self._channel_list), len(self._schemas),
            len(self._channel_list), 0, len(metadata_indexes), self._chunk_count,
            start, self._end) + U32.pack(len(counts)) + counts)
        for opcode, records in ((OP_SCHEMA, self._schema_records),
                                (OP_CHANNEL, self._channel_records),
                                (OP_STATISTICS, [stats]),
                                (OP_CHUNK_INDEX, self._chunk_indexes),
                                (OP_METADATA_INDEX, metadata_indexes)):
            if not records:
                continue
            group_start = summary_start + len(blob)
            for record in records:
                blob += record
            groups.append((opcode, group_start, summary_start + len(blob) - group_start))
        offset_start = summary_start + len(blob)
        for opcode, group_start, group_len in groups:
            blob += mcap_record(OP_SUMMARY_OFFSET,
                                struct.pack('<BQQ', opcode, group_start, group_len))
        footer_head = PREFIX.pack(OP_FOOTER, 20) + QQ.pack(summary_start, offset_start)
        crc = zlib.crc32(footer_head, zlib.crc32(blob))
        return bytes(blob) + footer_head + U32.pack(crc) + MAGIC

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.close()
        return False
