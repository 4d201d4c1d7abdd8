"""
MCAP records: the constants of the format, and encoding and parsing of single records.

The writer (:mod:`exo_bag.writer`) encodes records with these helpers; :mod:`exo_bag.recover`
walks a possibly truncated file record by record with them, and :mod:`exo_bag.reader` decodes
chunk contents with :func:`chunk_messages` (see there why). Everything else about reading goes
through the ``mcap`` library.
"""

import struct
from typing import Dict, List, Optional, Tuple
import zlib

#: Writer identification stored in the MCAP header (free-form field of the MCAP spec).
LIBRARY = 'exo_bag 0.1 (rosbag2_storage_mcap compatible)'
#: MCAP header profile required by the ros2 profile of the MCAP spec.
PROFILE = 'ros2'
COMPRESSIONS = ('zstd', 'lz4', 'none')
#: zstd level for chunk compression (zstd's own default).
ZSTD_LEVEL = 3

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX = 0x06, 0x07, 0x08
OP_STATISTICS, OP_METADATA, OP_METADATA_INDEX = 0x0B, 0x0C, 0x0D
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F

PREFIX = struct.Struct('<BQ')
MSG_HEADER = struct.Struct('<BQHIQQ')  # opcode, length, channel, sequence, log, publish
MSG_HEADER_LEN = 22  # channel .. publish_time
QQ = struct.Struct('<QQ')
U16 = struct.Struct('<H')
U32 = struct.Struct('<I')
U64 = struct.Struct('<Q')
FOOTER_LEN = 9 + 20


# -- encoding --------------------------------------------------------------------------------

def encode_str(value: str) -> bytes:
    data = value.encode('utf-8')
    return U32.pack(len(data)) + data


def encode_str_map(mapping: Dict[str, str]) -> bytes:
    body = b''.join(encode_str(k) + encode_str(v) for k, v in mapping.items())
    return U32.pack(len(body)) + body


def mcap_record(opcode: int, body: bytes) -> bytes:
    return PREFIX.pack(opcode, len(body)) + body


def schema_record(schema_id: int, name: str, encoding: str, data: bytes) -> bytes:
    return mcap_record(OP_SCHEMA, U16.pack(schema_id) + encode_str(name) + encode_str(encoding)
                       + U32.pack(len(data)) + data)


def channel_record(channel_id: int, schema_id: int, topic: str, encoding: str,
                   metadata: Dict[str, str]) -> bytes:
    return mcap_record(OP_CHANNEL, U16.pack(channel_id) + U16.pack(schema_id) + encode_str(topic)
                       + encode_str(encoding) + encode_str_map(metadata))


# -- parsing ---------------------------------------------------------------------------------

class Truncated(Exception):
    """Internal: the data ends inside a record."""


def get_str(buf, off: int) -> Tuple[str, int]:
    (length,) = U32.unpack_from(buf, off)
    off += 4
    end = off + length
    if end > len(buf):
        raise Truncated()
    return bytes(buf[off:end]).decode('utf-8'), end


def get_bytes32(buf, off: int) -> Tuple[bytes, int]:
    (length,) = U32.unpack_from(buf, off)
    off += 4
    end = off + length
    if end > len(buf):
        raise Truncated()
    return bytes(buf[off:end]), end


def get_str_map(buf, off: int) -> Tuple[Dict[str, str], int]:
    (length,) = U32.unpack_from(buf, off)
    off += 4
    end = off + length
    result = {}
    while off < end:
        key, off = get_str(buf, off)
        value, off = get_str(buf, off)
        result[key] = value
    return result, end


def parse_schema(body) -> Tuple[int, str, str, bytes]:
    (schema_id,) = U16.unpack_from(body, 0)
    name, off = get_str(body, 2)
    encoding, off = get_str(body, off)
    data, _ = get_bytes32(body, off)
    return schema_id, name, encoding, data


def parse_channel(body) -> Tuple[int, int, str, str, Dict[str, str]]:
    channel_id, schema_id = struct.unpack_from('<HH', body, 0)
    topic, off = get_str(body, 4)
    encoding, off = get_str(body, off)
    metadata, _ = get_str_map(body, off)
    return channel_id, schema_id, topic, encoding, metadata


def decompress(compression: str, data, size: int) -> bytes:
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


def parse_chunk(body, validate_crc: bool = True) -> Tuple[int, int, bytes]:
    """(start, end, uncompressed records) of a Chunk record body."""
    start, end, size, crc = struct.unpack_from('<QQQI', body, 0)
    compression, off = get_str(body, 28)
    (length,) = U64.unpack_from(body, off)
    off += 8
    if off + length > len(body):
        raise Truncated()
    records = decompress(compression, memoryview(body)[off:off + length], size)
    if len(records) != size:
        raise ValueError('chunk size mismatch')
    if validate_crc and crc and zlib.crc32(records) != crc:
        raise ValueError('chunk CRC mismatch')
    return start, end, records


def iter_records(buf, off: int = 0, end: Optional[int] = None):
    """(opcode, body memoryview) of the records in ``buf[off:end]``; Truncated at a cut."""
    view = memoryview(buf)
    end = len(buf) if end is None else end
    unpack = PREFIX.unpack_from
    while off < end:
        if off + 9 > end:
            raise Truncated()
        opcode, length = unpack(view, off)
        body_start = off + 9
        off = body_start + length
        if off > end:
            raise Truncated()
        yield opcode, view[body_start:off]


def note_definition(schemas: Dict[int, tuple], channels: Dict[int, tuple], opcode: int,
                    body) -> None:
    """Put a Schema record into ``schemas`` or a Channel record into ``channels`` (first wins)."""
    if opcode == OP_SCHEMA:
        sid, name, encoding, data = parse_schema(body)
        schemas.setdefault(sid, (name, encoding, data))
    elif opcode == OP_CHANNEL:
        cid, sid, topic, _, metadata = parse_channel(body)
        channels.setdefault(cid, (topic, sid, metadata))


_MESSAGE_BODY = struct.Struct('<HIQQ')


def chunk_messages(record: bytes) -> List[tuple]:
    """
    (log_time, publish_time, channel id, data) of the messages of one Chunk record.

    ``record`` is the whole record (opcode, length, body). The CRC is checked; ValueError
    (or Truncated / struct.error) for a damaged chunk.
    """
    if record[:1] != bytes((OP_CHUNK,)):
        raise ValueError('chunk index points at no chunk')
    _, _, records = parse_chunk(memoryview(record)[9:])
    out = []
    append = out.append
    unpack = _MESSAGE_BODY.unpack_from
    for opcode, body in iter_records(records):
        if opcode == OP_MESSAGE:
            cid, _, log_time, publish_time = unpack(body, 0)
            append((log_time, publish_time, cid, bytes(body[22:])))
    return out
