# noqa: A005 (this name shadows the stdlib's codecs only for a script run from this folder)
"""
Raw CDR of the graph's hot messages without ROS: precompiled ``struct`` codecs.

Each encoder returns exactly the bytes a subscriber in another process receives from Fast DDS
for the message the project's builders make (:mod:`exo_sim.messages`,
:mod:`exo_control.messages`): little-endian CDR (XCDR1) behind the encapsulation header
``00 01 00 00``, alignment relative to the end of that header, padding zeroed, the whole
zero-padded to a multiple of 4 bytes. That is
``exo_bag.cdr.normalized(serialize_message(msg), cdr_plan(type(msg)))``, which the tests check
byte for byte. The decoders read such bytes, and also rclpy's own ``serialize_message`` output
(junk in the padding and after the end is ignored).

Everything known in advance (the encapsulation header, the frame id, the joint names, the counts,
the padding, the multi-array layout) is laid out once, when a codec is made; an encode is then one
``struct.pack`` of the stamp and the doubles, and a decode of a :class:`JointStateDecoder` that has
seen the names before is one ``struct.unpack_from``.

* ``sensor_msgs/msg/JointState``: :class:`JointStateCodec` (fixed names),
  :func:`decode_joint_state` (any JointState) and :class:`JointStateDecoder` (the same, with
  the names section cached); :class:`JointEffortCodec` (fixed names, efforts only: the
  wearer's torques).
* The effort command (a JointState with one name and one effort): :class:`EffortCommandCodec`,
  :func:`decode_effort_command`.
* ``exo_msgs/msg/ControllerState`` (controller_state): :class:`ControllerStateCodec` (fixed
  joint, empty frame id), :func:`decode_controller_state` (any ControllerState).
* ``std_msgs/msg/Float64MultiArray`` with one dimension (controller_state of bags written before
  exo_msgs): :class:`Float64MultiArrayCodec`, :func:`decode_float64_multi_array`.
* ``rosgraph_msgs/msg/Clock``: :func:`encode_clock`, :func:`decode_clock`.
* ``trajectory_msgs/msg/JointTrajectory`` (the /gait/reference chunks):
  :class:`JointTrajectoryCodec` (fixed names, points and step), :func:`decode_joint_trajectory`
  (any JointTrajectory).

Stamps are integer nanoseconds: ``sec * 10**9 + nanosec`` of the ``builtin_interfaces/Time``
(``sec`` is an int32, so a stamp may be negative), split on encoding as
:func:`exo_graph.stamps.time_msg` does (floor division: ``nanosec`` in ``[0, 10**9)``).
Encoders raise ValueError for a stamp outside the int32 seconds, a wrong number of values or a
value that is not a float; decoders raise ValueError with a one-line message for malformed or
truncated data. Doubles go through unchanged, bit for bit (-0.0, inf, NaN payloads, subnormals).

Values may be any sequences of floats (lists, tuples, NamedTuples, numpy arrays); numpy arrays
are slower to unpack than their ``.tolist()``. No rclpy or message package is imported.
"""

from __future__ import annotations

from operator import itemgetter
import struct
from typing import Dict, NamedTuple, Sequence, Tuple

__all__ = [
    'CDR_LE_HEADER', 'JointStateView', 'JointStateCodec', 'JointEffortCodec', 'JointStateDecoder',
    'decode_joint_state', 'EffortCommandCodec', 'decode_effort_command',
    'MultiArrayDimensionView', 'Float64MultiArrayView', 'Float64MultiArrayCodec',
    'decode_float64_multi_array', 'CONTROLLER_STATE_VALUES', 'ControllerStateView',
    'ControllerStateCodec', 'decode_controller_state', 'encode_clock', 'decode_clock',
    'JointTrajectoryCodec', 'JointTrajectoryPointView', 'JointTrajectoryView',
    'decode_joint_trajectory',
]

#: Encapsulation header of little-endian plain CDR (XCDR1), options 0, as Fast DDS sends it.
CDR_LE_HEADER = b'\x00\x01\x00\x00'

_NS = 1_000_000_000
_SEC_MIN, _SEC_MAX = -2 ** 31, 2 ** 31 - 1
_ENC = b'\x00\x01'  # the representation identifier of CDR_LE
_U32 = struct.Struct('<I')
_U32_UNPACK = _U32.unpack_from
_I32_U32 = struct.Struct('<iI')
_DOUBLE = struct.Struct('<d')
_CLOCK = struct.Struct('<4siI')
_CLOCK_DECODE = struct.Struct('<2s2xiI')
#: Bound of the per-length struct caches (a sender choosing lengths cannot grow them for ever).
_CACHE_LIMIT = 256


# ---------------------------------------------------------------------------------------------
# Laying out a message once


def _cdr_string(text: str, what: str) -> bytes:
    """
    Encode ``text`` as the bytes of a CDR string body (UTF-8 and the NUL, no length).

    A string with a NUL inside cannot travel through ROS 2 (the C side cuts it there).
    """
    if not isinstance(text, str):
        raise ValueError(f'{what}: expected a str, got {type(text).__name__}')
    if '\x00' in text:
        raise ValueError(f'{what}: {text!r} contains a NUL character')
    return text.encode('utf-8') + b'\x00'


class _Layout:
    """
    A message laid out once: constant byte runs and variable ``struct`` slots, in order.

    Positions count from the start of the data (the 4-byte encapsulation header included); CDR
    alignment is relative to the end of the header. Each :meth:`slot` ends the constant run
    before it: the run becomes one ``s`` item of the format (its bytes are an argument of the
    pack, see :attr:`runs`). The zero padding at the very end is a ``x`` item.
    """

    def __init__(self):
        self.buf = bytearray(CDR_LE_HEADER)
        self.fmt = ['<']
        self.runs = []
        self._mark = 0

    def align(self, size: int) -> None:
        """Zero-pad to a multiple of ``size`` from the end of the header."""
        self.buf += bytes(-(len(self.buf) - 4) % size)

    def u32(self, value: int) -> None:
        """Append a constant uint32."""
        self.align(4)
        self.buf += _U32.pack(value)

    def string(self, text: str, what: str) -> None:
        """Append a constant string."""
        body = _cdr_string(text, what)
        self.u32(len(body))
        self.buf += body

    def slot(self, fmt: str, size: int, align: int) -> None:
        """Append a variable slot of ``size`` bytes (``fmt``, aligned to ``align``)."""
        self.align(align)
        self.runs.append(bytes(self.buf[self._mark:]))
        self.fmt.append(f'{len(self.buf) - self._mark}s{fmt}')
        self.buf += bytes(size)
        self._mark = len(self.buf)

    def doubles(self, count: int) -> None:
        """Append a float64 sequence of ``count`` variable values (the count is constant)."""
        self.u32(count)
        self.slot(f'{count}d', 8 * count, 8 if count else 1)

    def constant(self, data: bytes, align: int) -> None:
        """Append constant bytes (aligned to ``align``)."""
        self.align(align)
        self.buf += data

    def finish(self) -> struct.Struct:
        """
        End the layout with zero padding to 4 bytes; return the struct.

        Constant bytes after the last slot become the last of :attr:`runs` (an ``s`` item).
        """
        if self._mark != len(self.buf):
            self.runs.append(bytes(self.buf[self._mark:]))
            self.fmt.append(f'{len(self.buf) - self._mark}s')
            self._mark = len(self.buf)
        tail = -len(self.buf) % 4
        if tail:
            self.fmt.append(f'{tail}x')
        return struct.Struct(''.join(self.fmt))


def _split_stamp(stamp_ns, what: str) -> Tuple[int, int]:
    """Return ``(sec, nanosec)`` of a stamp (any integral number, as ``time_msg``) or raise."""
    try:
        ns = int(stamp_ns)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f'{what}: stamp {stamp_ns!r} is not an integer number of ns') from None
    sec, nanosec = divmod(ns, _NS)
    if not _SEC_MIN <= sec <= _SEC_MAX:
        raise ValueError(f'{what}: stamp {stamp_ns!r} ns is outside the int32 seconds of '
                         'builtin_interfaces/Time')
    return sec, nanosec


def _check_doubles(what: str, label: str, values, count: int) -> None:
    """Raise ValueError unless ``values`` is ``count`` values that pack as float64."""
    try:
        n = len(values)
    except TypeError:
        raise ValueError(f'{what}: {label} is a {type(values).__name__}, not a sequence') from None
    if n != count:
        raise ValueError(f'{what}: {label} has {n} values, expected {count}')
    for i, value in enumerate(values):
        try:
            _DOUBLE.pack(value)
        except struct.error:
            raise ValueError(f'{what}: {label}[{i}] = {value!r} is not a float') from None


# ---------------------------------------------------------------------------------------------
# Reading


def _field(field: str, index: int) -> str:
    """Return the name of a field, with its index in a sequence if any (for messages)."""
    return field if index < 0 else f'{field}[{index}]'


class _Reader:
    """
    A cursor over CDR little-endian data, with bounds checks that name the field.

    Positions count from the start of the data; the header is checked on construction. Field
    names are formatted only for an error (``field`` and ``index`` of a sequence element).
    """

    __slots__ = ('data', 'pos', 'end', 'what')

    def __init__(self, data: bytes, what: str):
        if len(data) < 4:
            raise ValueError(f'{what}: {len(data)} bytes, shorter than the encapsulation header')
        if data[0] != 0 or data[1] != 1:
            raise ValueError(f'{what}: encapsulation {bytes(data[:2]).hex()} is not '
                             'little-endian CDR (0001)')
        self.data = data
        self.pos = 4
        self.end = len(data)
        self.what = what

    def error(self, text: str) -> ValueError:
        """Return the ValueError of ``text`` about this message."""
        return ValueError(f'{self.what}: {text}')

    def truncated(self, size: int, field: str, index: int = -1) -> ValueError:
        """Return the ValueError of data that ends before ``size`` bytes of a field."""
        return self.error(f'data ends inside {_field(field, index)} ({size} bytes at offset '
                          f'{self.pos}, {self.end - self.pos} left)')

    def u32(self, field: str, index: int = -1) -> int:
        """Read a uint32."""
        pos = self.pos = self.pos + (-self.pos % 4)
        if pos + 4 > self.end:
            raise self.truncated(4, field, index)
        self.pos = pos + 4
        return _U32_UNPACK(self.data, pos)[0]

    def stamp(self) -> int:
        """Read a ``builtin_interfaces/Time`` as integer nanoseconds."""
        if self.pos + 8 > self.end:
            raise self.truncated(8, 'the stamp')
        sec, nanosec = _I32_U32.unpack_from(self.data, self.pos)
        self.pos += 8
        return sec * _NS + nanosec

    def count(self, field: str, min_size: int) -> int:
        """Read the count of sequence ``field``, checking that its elements fit in the data."""
        n = self.u32(field + ' count')
        if n * min_size > self.end - self.pos:
            raise self.error(f'{field} count {n} is beyond the data '
                             f'({self.end - self.pos} bytes left)')
        return n

    def string(self, field: str, index: int = -1) -> str:
        """Read a CDR string: uint32 length with the NUL, UTF-8 bytes, NUL."""
        size = self.u32(field, index)
        pos = self.pos
        stop = pos + size
        if stop > self.end:
            raise self.truncated(size, field, index)
        data = self.data
        if size == 0:
            raise self.error(f'{_field(field, index)} has length 0 (no terminating NUL)')
        if data[stop - 1]:
            raise self.error(f'{_field(field, index)} does not end with a NUL')
        try:
            text = data[pos:stop - 1].decode()
        except UnicodeDecodeError as e:
            raise self.error(f'{_field(field, index)} is not UTF-8 ({e.reason} at byte '
                             f'{e.start})') from None
        self.pos = stop
        return text

    def strings(self, field: str, n: int) -> tuple:
        """Read the ``n`` string elements of sequence ``field``."""
        data, end, pos = self.data, self.end, self.pos
        out = []
        append = out.append
        for i in range(n):
            pos += -pos % 4
            if pos + 4 <= end:
                size = _U32_UNPACK(data, pos)[0]
                stop = pos + 4 + size
                if size and stop <= end and not data[stop - 1]:
                    try:
                        append(data[pos + 4:stop - 1].decode())
                    except UnicodeDecodeError:
                        pass
                    else:
                        pos = stop
                        continue
            self.pos = pos
            self.string(field, i)  # raises the ValueError that names what is wrong
            raise AssertionError('unreachable')  # pragma: no cover
        self.pos = pos
        return tuple(out)

    def doubles(self, field: str) -> tuple:
        """Read a float64 sequence."""
        n = self.count(field, 8)
        if not n:
            return ()
        pos = self.pos = self.pos + (4 - self.pos) % 8
        if pos + 8 * n > self.end:
            raise self.truncated(8 * n, field)
        self.pos = pos + 8 * n
        return _doubles_struct(n).unpack_from(self.data, pos)


_DOUBLES: Dict[int, struct.Struct] = {}


def _doubles_struct(n: int) -> struct.Struct:
    """Return the struct of ``n`` little-endian doubles (cached)."""
    s = _DOUBLES.get(n)
    if s is None:
        if len(_DOUBLES) >= _CACHE_LIMIT:
            _DOUBLES.clear()
        s = _DOUBLES[n] = struct.Struct(f'<{n}d')
    return s


def _as_bytes(data) -> bytes:
    """Return ``data`` (bytes, bytearray, memoryview, ...) as bytes."""
    if data.__class__ is bytes:
        return data
    return memoryview(data).tobytes()  # TypeError for what is not bytes-like (str, int)


# ---------------------------------------------------------------------------------------------
# sensor_msgs/msg/JointState


class JointStateView(NamedTuple):
    """
    The fields of a decoded ``sensor_msgs/msg/JointState``.

    Attributes
    ----------
    stamp_ns : int
        ``header.stamp`` in integer nanoseconds (``sec * 10**9 + nanosec``).
    frame_id : str
        ``header.frame_id``.
    name : tuple of str
        The joint names.
    position, velocity, effort : tuple of float
        The three arrays, each of any length (an empty one when the sender left it out).

    """

    stamp_ns: int
    frame_id: str
    name: Tuple[str, ...]
    position: Tuple[float, ...]
    velocity: Tuple[float, ...]
    effort: Tuple[float, ...]


def _read_joint_state(data: bytes, what: str = 'JointState') -> Tuple[JointStateView, int]:
    """Decode a JointState; also return the offset of the position count (end of the names)."""
    r = _Reader(data, what)
    stamp_ns = r.stamp()
    frame_id = r.string('header.frame_id')
    n = r.count('name', 5)
    names = r.strings('name', n)
    r.pos += -r.pos % 4
    names_end = r.pos
    position = r.doubles('position')
    velocity = r.doubles('velocity')
    effort = r.doubles('effort')
    return JointStateView(stamp_ns, frame_id, names, position, velocity, effort), names_end


def decode_joint_state(data) -> JointStateView:
    """
    Decode any ``sensor_msgs/msg/JointState`` from CDR.

    Parameters
    ----------
    data : bytes-like
        Serialized message: the encapsulation header and little-endian CDR. Bytes after the end
        of the message are ignored.

    Returns
    -------
    JointStateView
        The message's fields.

    Raises
    ------
    ValueError
        Data that is not a little-endian CDR JointState (truncated, a count beyond the data,
        a string without its NUL or not UTF-8).

    """
    return _read_joint_state(_as_bytes(data))[0]


def _joint_state_header(names: Tuple[str, ...], frame_id: str, what: str) -> '_Layout':
    """Lay out a JointState up to its first array: the stamp's slot, frame id, names."""
    layout = _Layout()
    layout.slot('iI', 8, 4)
    layout.string(frame_id, f'{what} frame_id')
    layout.u32(len(names))
    for i, name in enumerate(names):
        layout.string(name, f'{what} names[{i}]')
    return layout


class JointStateCodec:
    """
    Encoder of ``sensor_msgs/msg/JointState`` for a fixed list of joint names.

    The encapsulation header and the bytes between the stamp and the position values (frame
    id, names, counts, padding) are laid out when the codec is made; :meth:`encode` packs the
    stamp and the doubles with one precompiled ``struct.pack``. The result equals the wire bytes of
    ``exo_sim.messages.joint_state_msg(stamp_ns, names, position, velocity, effort)``
    (with ``frame_id`` = ``JOINT_STATES_FRAME``, the default).

    Parameters
    ----------
    names : sequence of str
        The joint names, in the order of the values.
    frame_id : str
        ``header.frame_id``.

    """

    __slots__ = ('names', 'frame_id', '_pack', '_prefix', '_run_velocity', '_run_effort')

    def __init__(self, names: Sequence[str], frame_id: str = 'pelvis'):
        self.names = tuple(names)
        self.frame_id = frame_id
        layout = _joint_state_header(self.names, frame_id, 'JointStateCodec')
        for _ in range(3):
            layout.doubles(len(self.names))
        self._pack = layout.finish().pack
        header, self._prefix, self._run_velocity, self._run_effort = layout.runs
        assert header == CDR_LE_HEADER

    def encode(self, stamp_ns: int, position: Sequence[float], velocity: Sequence[float],
               effort: Sequence[float]) -> bytes:
        """
        Serialize one JointState.

        Parameters
        ----------
        stamp_ns : int
            ``header.stamp`` in integer nanoseconds.
        position, velocity, effort : sequence of float
            One value per name each.

        Returns
        -------
        bytes
            The message as a subscriber in another process receives it.

        Raises
        ------
        ValueError
            A stamp outside the int32 seconds, a wrong number of values, a value not a float.

        """
        sec, nanosec = divmod(stamp_ns, _NS)
        try:
            return self._pack(CDR_LE_HEADER, sec, nanosec, self._prefix, *position,
                              self._run_velocity, *velocity, self._run_effort, *effort)
        except struct.error:
            pass
        # Slow path: a stamp that is not an int, or a message for the ValueError.
        sec, nanosec = _split_stamp(stamp_ns, 'JointStateCodec')
        for label, values in (('position', position), ('velocity', velocity),
                              ('effort', effort)):
            _check_doubles('JointStateCodec', label, values, len(self.names))
        return self._pack(CDR_LE_HEADER, sec, nanosec, self._prefix, *position,
                          self._run_velocity, *velocity, self._run_effort, *effort)

    def __repr__(self) -> str:
        return f'JointStateCodec({list(self.names)!r}, frame_id={self.frame_id!r})'


class JointEffortCodec:
    """
    Encoder of a ``sensor_msgs/msg/JointState`` that carries efforts only.

    ``position`` and ``velocity`` are empty (what ``/wearer/torque`` carries: the wearer's
    torque on each of its joints). Laid out once like :class:`JointStateCodec`; :meth:`encode`
    is one precompiled ``struct.pack``. The result equals the wire bytes of
    ``exo_sim.messages.joint_state_msg(stamp_ns, names, (), (), effort)``.

    Parameters
    ----------
    names : sequence of str
        The joint names, in the order of the values.
    frame_id : str
        ``header.frame_id``.

    """

    __slots__ = ('names', 'frame_id', '_pack', '_prefix')

    def __init__(self, names: Sequence[str], frame_id: str = 'pelvis'):
        self.names = tuple(names)
        self.frame_id = frame_id
        layout = _joint_state_header(self.names, frame_id, 'JointEffortCodec')
        layout.u32(0)  # position: empty
        layout.u32(0)  # velocity: empty
        layout.doubles(len(self.names))
        self._pack = layout.finish().pack
        header, self._prefix = layout.runs
        assert header == CDR_LE_HEADER

    def encode(self, stamp_ns: int, effort: Sequence[float]) -> bytes:
        """
        Serialize one efforts-only JointState.

        Parameters
        ----------
        stamp_ns : int
            ``header.stamp`` in integer nanoseconds.
        effort : sequence of float
            One value per name.

        Returns
        -------
        bytes
            The message as a subscriber in another process receives it.

        Raises
        ------
        ValueError
            A stamp outside the int32 seconds, a wrong number of values, a value not a float.

        """
        sec, nanosec = divmod(stamp_ns, _NS)
        try:
            return self._pack(CDR_LE_HEADER, sec, nanosec, self._prefix, *effort)
        except struct.error:
            pass
        # Slow path: a stamp that is not an int, or a message for the ValueError.
        sec, nanosec = _split_stamp(stamp_ns, 'JointEffortCodec')
        _check_doubles('JointEffortCodec', 'effort', effort, len(self.names))
        return self._pack(CDR_LE_HEADER, sec, nanosec, self._prefix, *effort)

    def __repr__(self) -> str:
        return f'JointEffortCodec({list(self.names)!r}, frame_id={self.frame_id!r})'


class JointStateDecoder:
    """
    Decoder of ``sensor_msgs/msg/JointState`` that caches the last names section it saw.

    The names section is the bytes from ``header.frame_id`` to the position count. When a
    sample carries the same section (and the same array lengths) as the previous one, its stamp
    and three arrays are read with one precompiled ``struct.unpack_from``, and the frame id and
    names tuple are the cached ones; otherwise the sample is decoded as by
    :func:`decode_joint_state` and becomes the cached one. Either way the result is the same.
    Wire bytes (zeroed padding) of a fixed publisher always hit; rclpy's ``serialize_message``
    output may miss (junk in the padding between names).

    Attributes
    ----------
    hits, misses : int
        Decodes served by the cache and by the full decode.

    """

    __slots__ = ('hits', 'misses', '_section', '_unpack', '_counts', '_at', '_frame_id',
                 '_names', '_position', '_velocity', '_effort')

    def __init__(self):
        self.hits = 0
        self.misses = 0
        self._section = None

    def decode(self, data) -> JointStateView:
        """
        Decode one JointState (see :func:`decode_joint_state`).

        Parameters
        ----------
        data : bytes-like
            Serialized message.

        Returns
        -------
        JointStateView
            The message's fields.

        Raises
        ------
        ValueError
            Malformed or truncated data.

        """
        if data.__class__ is not bytes:
            data = _as_bytes(data)
        section = self._section
        if section is not None and data.startswith(section, 12):
            try:
                r = self._unpack(data)
            except struct.error:  # shorter than the cached layout: the full decode says why
                r = None
            if r is not None and r[0] == _ENC and self._at(r) == self._counts:
                self.hits += 1
                return JointStateView(r[1] * _NS + r[2], self._frame_id, self._names,
                                      r[self._position], r[self._velocity], r[self._effort])
        view, names_end = _read_joint_state(data)
        self.misses += 1
        self._remember(data[12:names_end], view)
        return view

    def _remember(self, section: bytes, view: JointStateView) -> None:
        """Make ``section`` and the array lengths of ``view`` the cached layout."""
        fmt = [f'<2s2xiI{len(section)}x']
        pos = 12 + len(section)
        index = 3
        at, spans = [], []
        for values in (view.position, view.velocity, view.effort):
            fmt.append('I')
            at.append(index)
            pos += 4
            index += 1
            if values:
                pad = (4 - pos) % 8
                fmt.append(f'{pad}x{len(values)}d')
                pos += pad + 8 * len(values)
            spans.append(slice(index, index + len(values)))
            index += len(values)
        self._unpack = struct.Struct(''.join(fmt)).unpack_from
        self._at = itemgetter(*at)
        self._counts = tuple(len(v) for v in (view.position, view.velocity, view.effort))
        self._position, self._velocity, self._effort = spans
        self._frame_id = view.frame_id
        self._names = view.name
        self._section = section


# ---------------------------------------------------------------------------------------------
# The effort command: a JointState with one name and one effort


def _effort_layout(joint: str) -> Tuple[struct.Struct, bytes]:
    """Return the struct and the constant run (frame id to the effort) of one joint's command."""
    layout = _Layout()
    layout.slot('iI', 8, 4)
    layout.string('', 'effort command frame_id')
    layout.u32(1)
    layout.string(joint, 'EffortCommandCodec joint')
    layout.u32(0)  # position
    layout.u32(0)  # velocity
    layout.u32(1)  # effort
    layout.slot('d', 8, 8)
    pack = layout.finish()
    header, middle = layout.runs
    assert header == CDR_LE_HEADER
    return pack, middle


#: Constant run (frame id to the effort value) of an effort command -> (joint, unpack_from of
#: (encapsulation, sec, nanosec, effort)). Filled by the codecs made and by full decodes of
#: wire-exact commands.
_EFFORT_LAYOUTS: Dict[bytes, tuple] = {}


def _remember_effort_layout(joint: str, middle: bytes) -> None:
    """Cache the decode layout of ``joint``'s wire-exact effort commands."""
    if len(_EFFORT_LAYOUTS) >= _CACHE_LIMIT:
        _EFFORT_LAYOUTS.clear()
    unpack = struct.Struct(f'<2s2xiI{len(middle)}xd').unpack_from
    _EFFORT_LAYOUTS[middle] = (joint, unpack)


class EffortCommandCodec:
    """
    Encoder of one joint's effort command (``sensor_msgs/msg/JointState``).

    One name, one effort, empty frame id, empty position and velocity: the bytes of
    ``exo_control.messages.effort_command_msg(stamp_ns, joint, effort)`` on the wire.

    Parameters
    ----------
    joint : str
        The joint's name.

    """

    __slots__ = ('joint', '_pack', '_middle')

    def __init__(self, joint: str):
        self.joint = joint
        pack, self._middle = _effort_layout(joint)
        self._pack = pack.pack
        _remember_effort_layout(joint, self._middle)

    def encode(self, stamp_ns: int, effort: float) -> bytes:
        """
        Serialize one effort command.

        Parameters
        ----------
        stamp_ns : int
            ``header.stamp`` (the stamp of the state the command answers), integer ns.
        effort : float
            The torque command.

        Returns
        -------
        bytes
            The message as a subscriber in another process receives it.

        Raises
        ------
        ValueError
            A stamp outside the int32 seconds, an effort that is not a float.

        """
        sec, nanosec = divmod(stamp_ns, _NS)
        try:
            return self._pack(CDR_LE_HEADER, sec, nanosec, self._middle, effort)
        except struct.error:
            pass
        sec, nanosec = _split_stamp(stamp_ns, 'EffortCommandCodec')
        _check_doubles('EffortCommandCodec', 'effort', (effort,), 1)
        return self._pack(CDR_LE_HEADER, sec, nanosec, self._middle, effort)

    def __repr__(self) -> str:
        return f'EffortCommandCodec({self.joint!r})'


def decode_effort_command(data) -> Tuple[int, str, float]:
    """
    Decode an effort command: a JointState with exactly one name and one effort.

    The frame id and the position and velocity arrays may be anything (they are ignored).
    Wire-exact commands of a joint seen before (an :class:`EffortCommandCodec` made in this
    process, or an earlier decode) are read with one precompiled ``struct.unpack_from``.

    Parameters
    ----------
    data : bytes-like
        Serialized message.

    Returns
    -------
    tuple
        ``(stamp_ns, name, effort)``.

    Raises
    ------
    ValueError
        Malformed or truncated data, or a JointState that does not have exactly one name and
        one effort.

    """
    if data.__class__ is not bytes:
        data = _as_bytes(data)
    known = _EFFORT_LAYOUTS.get(data[12:-8])
    if known is not None:
        enc, sec, nanosec, effort = known[1](data)
        if enc == _ENC:
            return sec * _NS + nanosec, known[0], effort
    view, _ = _read_joint_state(data, 'effort command')
    if len(view.name) != 1 or len(view.effort) != 1:
        raise ValueError(f'effort command: expected exactly 1 name and 1 effort, got '
                         f'{len(view.name)} names and {len(view.effort)} efforts')
    name, effort = view.name[0], view.effort[0]
    if not view.frame_id and not view.position and not view.velocity and '\x00' not in name:
        middle = _effort_layout(name)[1]
        if data[12:-8] == middle:
            _remember_effort_layout(name, middle)
    return view.stamp_ns, name, effort


# ---------------------------------------------------------------------------------------------
# std_msgs/msg/Float64MultiArray


class MultiArrayDimensionView(NamedTuple):
    """One ``std_msgs/msg/MultiArrayDimension``."""

    label: str
    size: int
    stride: int


class Float64MultiArrayView(NamedTuple):
    """
    The fields of a decoded ``std_msgs/msg/Float64MultiArray``.

    Attributes
    ----------
    dim : tuple of MultiArrayDimensionView
        ``layout.dim``.
    data_offset : int
        ``layout.data_offset``.
    data : tuple of float
        The values.

    """

    dim: Tuple[MultiArrayDimensionView, ...]
    data_offset: int
    data: Tuple[float, ...]


class Float64MultiArrayCodec:
    """
    Encoder of ``std_msgs/msg/Float64MultiArray`` with one dimension and ``data_offset`` 0.

    The layout (and the count, for ``size`` values) is laid out when the codec is made;
    :meth:`encode` is one ``struct.pack`` of the doubles. For controller_state,
    ``Float64MultiArrayCodec(CONTROLLER_STATE_LABEL, len(FIELDS), len(FIELDS))`` gives the wire
    bytes of ``exo_control.messages.controller_state_msg(record)``.

    Parameters
    ----------
    label, size, stride : str, int, int
        ``layout.dim[0]``.

    """

    __slots__ = ('label', 'size', 'stride', '_pack', '_prefix', '_other')

    def __init__(self, label: str, size: int, stride: int):
        for field, value in (('size', size), ('stride', stride)):
            if not isinstance(value, int) or not 0 <= value < 2 ** 32:
                raise ValueError(f'Float64MultiArrayCodec: {field} {value!r} is not a uint32')
        self.label = label
        self.size = size
        self.stride = stride
        self._other: Dict[int, tuple] = {}
        self._pack, self._prefix = self._layout(size)

    def _layout(self, count: int) -> tuple:
        """Return the pack function and the constant prefix for ``count`` values."""
        layout = _Layout()
        layout.u32(1)
        layout.string(self.label, 'Float64MultiArrayCodec label')
        layout.u32(self.size)
        layout.u32(self.stride)
        layout.u32(0)  # data_offset
        layout.doubles(count)
        pack = layout.finish().pack
        (prefix,) = layout.runs
        return pack, prefix

    def encode(self, values: Sequence[float]) -> bytes:
        """
        Serialize one message with ``values`` as its data.

        Parameters
        ----------
        values : sequence of float
            The data (any length; ``size`` of them is the precompiled case).

        Returns
        -------
        bytes
            The message as a subscriber in another process receives it.

        Raises
        ------
        ValueError
            A value that is not a float.

        """
        try:
            return self._pack(self._prefix, *values)
        except struct.error:
            pass
        # Slow path: another number of values, or a message for the ValueError.
        try:
            n = len(values)
        except TypeError:
            raise ValueError(f'Float64MultiArrayCodec: values is a {type(values).__name__}, '
                             'not a sequence') from None
        _check_doubles('Float64MultiArrayCodec', 'values', values, n)
        other = self._other.get(n)
        if other is None:
            if len(self._other) >= _CACHE_LIMIT:
                self._other.clear()
            other = self._other[n] = self._layout(n)
        return other[0](other[1], *values)

    def __repr__(self) -> str:
        return f'Float64MultiArrayCodec({self.label!r}, {self.size}, {self.stride})'


def decode_float64_multi_array(data) -> Float64MultiArrayView:
    """
    Decode any ``std_msgs/msg/Float64MultiArray`` from CDR.

    Parameters
    ----------
    data : bytes-like
        Serialized message.

    Returns
    -------
    Float64MultiArrayView
        The message's fields.

    Raises
    ------
    ValueError
        Malformed or truncated data.

    """
    r = _Reader(_as_bytes(data), 'Float64MultiArray')
    n = r.count('layout.dim', 13)
    dims = []
    for i in range(n):
        label = r.string('layout.dim', i)
        size = r.u32('layout.dim', i)
        stride = r.u32('layout.dim', i)
        dims.append(MultiArrayDimensionView(label, size, stride))
    data_offset = r.u32('layout.data_offset')
    return Float64MultiArrayView(tuple(dims), data_offset, r.doubles('data'))


# ---------------------------------------------------------------------------------------------
# exo_msgs/msg/ControllerState

#: The number of float64 fields after ``joint`` (the step record, exo_control.laws.FIELDS).
CONTROLLER_STATE_VALUES = 11


class ControllerStateView(NamedTuple):
    """
    The fields of a decoded ``exo_msgs/msg/ControllerState``.

    Attributes
    ----------
    stamp_ns : int
        ``header.stamp`` in integer nanoseconds.
    frame_id : str
        ``header.frame_id`` (empty in the graph's messages).
    joint : str
        The joint.
    values : tuple of float
        The 11 float64 fields ``q_d`` ... ``tau``, in message order (exo_control.laws.FIELDS).

    """

    stamp_ns: int
    frame_id: str
    joint: str
    values: Tuple[float, ...]


class ControllerStateCodec:
    """
    Encoder of ``exo_msgs/msg/ControllerState`` for one joint (``header.frame_id`` empty).

    The header's frame id, the joint name and the padding before the doubles are laid out when
    the codec is made; :meth:`encode` is one ``struct.pack`` of the stamp and the 11 doubles. The
    result equals the wire bytes of
    ``exo_control.messages.controller_state_msg(stamp_ns, joint, record)``.

    Parameters
    ----------
    joint : str
        ``joint`` of every message.

    """

    __slots__ = ('joint', '_pack', '_pack_stamped', '_middle')

    def __init__(self, joint: str):
        self.joint = joint
        layout = _Layout()
        layout.slot('iI', 8, 4)
        layout.string('', 'ControllerStateCodec frame_id')
        layout.string(joint, 'ControllerStateCodec joint')
        layout.slot(f'{CONTROLLER_STATE_VALUES}d', 8 * CONTROLLER_STATE_VALUES, 8)
        packer = layout.finish()
        self._pack = packer.pack
        header, self._middle = layout.runs
        assert header == CDR_LE_HEADER
        # the same layout with the encapsulation header and the stamp as one 12-byte run
        self._pack_stamped = struct.Struct(
            '<12s' + packer.format[len('<4siI'):]).pack

    def encode_stamped(self, stamped: bytes, values: Sequence[float]) -> bytes:
        """
        Serialize one step record with the stamp of an already encoded message.

        The hot path of the controller node: ``stamped`` is the wire bytes of a message of the
        same stamp that also begins with a ``std_msgs/Header`` (the step's effort command, from
        :class:`EffortCommandCodec`), so its first 12 bytes are this message's encapsulation
        header and ``header.stamp``. They are copied as they are (``struct``'s ``12s`` takes
        the first 12 bytes): no stamp split, one ``struct.pack``, as fast as the
        Float64MultiArray encode of the old contract.

        ``stamped`` is not checked (a check would cost what this saves): it must come from
        one of this module's encoders of a message with a header.

        Raises
        ------
        ValueError
            ``stamped`` that is not bytes, not 11 float values.

        """
        try:
            return self._pack_stamped(stamped, self._middle, *values)
        except (struct.error, TypeError):
            pass
        if not isinstance(stamped, (bytes, bytearray)):
            raise ValueError(f'ControllerStateCodec: stamped is a {type(stamped).__name__}, '
                             'not bytes')
        _check_doubles('ControllerStateCodec', 'values', values, CONTROLLER_STATE_VALUES)
        raise AssertionError('unreachable')  # pragma: no cover

    def encode(self, stamp_ns: int, values: Sequence[float]) -> bytes:
        """
        Serialize one step record.

        Parameters
        ----------
        stamp_ns : int
            ``header.stamp`` (the stamp of the state the step answered), integer ns.
        values : sequence of float
            The 11 values (a StepRecord, a tuple, a list).

        Returns
        -------
        bytes
            The message as a subscriber in another process receives it.

        Raises
        ------
        ValueError
            A stamp outside the int32 seconds, not 11 values, a value that is not a float.

        """
        try:
            sec, nanosec = divmod(stamp_ns, _NS)
            return self._pack(CDR_LE_HEADER, sec, nanosec, self._middle, *values)
        except (struct.error, TypeError):
            pass
        # Slow path: for the ValueError that says what is wrong.
        sec, nanosec = _split_stamp(stamp_ns, 'ControllerStateCodec')
        _check_doubles('ControllerStateCodec', 'values', values, CONTROLLER_STATE_VALUES)
        return self._pack(CDR_LE_HEADER, sec, nanosec, self._middle, *values)

    def __repr__(self) -> str:
        return f'ControllerStateCodec({self.joint!r})'


_CONTROLLER_STATE_VALUES = struct.Struct(f'<{CONTROLLER_STATE_VALUES}d')


def decode_controller_state(data) -> ControllerStateView:
    """
    Decode any ``exo_msgs/msg/ControllerState`` from CDR.

    Parameters
    ----------
    data : bytes-like
        Serialized message.

    Returns
    -------
    ControllerStateView
        The message's fields.

    Raises
    ------
    ValueError
        Malformed or truncated data.

    """
    r = _Reader(_as_bytes(data), 'ControllerState')
    stamp_ns = r.stamp()
    frame_id = r.string('header.frame_id')
    joint = r.string('joint')
    pos = r.pos = r.pos + (4 - r.pos) % 8
    size = _CONTROLLER_STATE_VALUES.size
    if pos + size > r.end:
        raise r.truncated(size, 'the values')
    return ControllerStateView(stamp_ns, frame_id, joint,
                               _CONTROLLER_STATE_VALUES.unpack_from(r.data, pos))


# ---------------------------------------------------------------------------------------------
# rosgraph_msgs/msg/Clock


def encode_clock(stamp_ns: int) -> bytes:
    """
    Serialize the ``rosgraph_msgs/msg/Clock`` of a stamp.

    Parameters
    ----------
    stamp_ns : int
        The clock in integer nanoseconds.

    Returns
    -------
    bytes
        The bytes of ``exo_sim.messages.clock_msg(stamp_ns)`` on the wire.

    Raises
    ------
    ValueError
        A stamp outside the int32 seconds.

    """
    sec, nanosec = divmod(stamp_ns, _NS)
    try:
        return _CLOCK.pack(CDR_LE_HEADER, sec, nanosec)
    except struct.error:
        pass
    return _CLOCK.pack(CDR_LE_HEADER, *_split_stamp(stamp_ns, 'encode_clock'))


def decode_clock(data) -> int:
    """
    Decode a ``rosgraph_msgs/msg/Clock`` to integer nanoseconds.

    Parameters
    ----------
    data : bytes-like
        Serialized message.

    Returns
    -------
    int
        The clock, ``sec * 10**9 + nanosec``.

    Raises
    ------
    ValueError
        Malformed or truncated data.

    """
    if len(data) >= 12:
        enc, sec, nanosec = _CLOCK_DECODE.unpack_from(data)
        if enc == _ENC:
            return sec * _NS + nanosec
    return _Reader(_as_bytes(data), 'Clock').stamp()


# ---------------------------------------------------------------------------------------------
# trajectory_msgs/msg/JointTrajectory


class JointTrajectoryCodec:
    """
    Encoder of the ``/gait/reference`` chunks (``trajectory_msgs/msg/JointTrajectory``).

    Fixed joint names, number of points and time step: point ``i`` has ``time_from_start = i *
    step_ns``, positions, velocities and accelerations for every joint and no effort; the frame
    id is empty. Everything but the stamp and the doubles is laid out when the codec is made.
    The result equals the wire bytes of ``exo_gait.messages.chunk_to_msg(chunk)`` for such a
    chunk (rclpy's conversion and serialization of 20 points took about 0.35 ms).

    Parameters
    ----------
    names : sequence of str
        ``joint_names``.
    points : int
        Points per message (>= 1).
    step_ns : int
        Time between two points (ns, >= 0).

    """

    __slots__ = ('names', 'points', 'step_ns', '_pack', '_runs')

    def __init__(self, names: Sequence[str], points: int, step_ns: int):
        if not isinstance(points, int) or points < 1:
            raise ValueError(f'JointTrajectoryCodec: points {points!r} is not an integer >= 1')
        if not isinstance(step_ns, int) or step_ns < 0:
            raise ValueError(f'JointTrajectoryCodec: step_ns {step_ns!r} is not an integer >= 0')
        self.names = tuple(names)
        self.points = points
        self.step_ns = step_ns
        n = len(self.names)
        layout = _Layout()
        layout.slot('iI', 8, 4)
        layout.string('', 'JointTrajectoryCodec frame_id')
        layout.u32(n)
        for i, name in enumerate(self.names):
            layout.string(name, f'JointTrajectoryCodec joint_names[{i}]')
        layout.u32(points)
        for i in range(points):
            for _ in range(3):
                layout.doubles(n)
            layout.u32(0)  # effort
            sec, nanosec = _split_stamp(i * step_ns, 'JointTrajectoryCodec time_from_start')
            layout.constant(_I32_U32.pack(sec, nanosec), 4)
        self._pack = layout.finish().pack
        self._runs = layout.runs

    def encode(self, stamp_ns: int, positions: Sequence[Sequence[float]],
               velocities: Sequence[Sequence[float]],
               accelerations: Sequence[Sequence[float]]) -> bytes:
        """
        Serialize one chunk.

        Parameters
        ----------
        stamp_ns : int
            ``header.stamp`` (the first point's sim time) in integer nanoseconds.
        positions, velocities, accelerations : sequence of sequences of float
            One row per point, one value per joint.

        Returns
        -------
        bytes
            The message as a subscriber in another process receives it.

        Raises
        ------
        ValueError
            A stamp outside the int32 seconds, a wrong number of points or values, a value not a
            float.

        """
        sec, nanosec = _split_stamp(stamp_ns, 'JointTrajectoryCodec')
        runs = self._runs
        n = len(self.names)
        args = [runs[0], sec, nanosec]
        k = 1
        try:
            for i in range(self.points):
                for label, rows in (('positions', positions), ('velocities', velocities),
                                    ('accelerations', accelerations)):
                    row = rows[i]
                    if len(row) != n:
                        _check_doubles('JointTrajectoryCodec', f'{label}[{i}]', row, n)
                    args.append(runs[k])
                    args.extend(row)
                    k += 1
        except (IndexError, TypeError):
            raise ValueError(f'JointTrajectoryCodec: expected {self.points} rows of {n} values '
                             'each for positions, velocities and accelerations') from None
        args.append(runs[k])
        try:
            return self._pack(*args)
        except struct.error:
            for label, rows in (('positions', positions), ('velocities', velocities),
                                ('accelerations', accelerations)):
                for i, row in enumerate(rows):
                    _check_doubles('JointTrajectoryCodec', f'{label}[{i}]', row, n)
            raise  # pragma: no cover - every value packed on its own

    def __repr__(self) -> str:
        return (f'JointTrajectoryCodec({list(self.names)!r}, points={self.points}, '
                f'step_ns={self.step_ns})')


class JointTrajectoryPointView(NamedTuple):
    """
    One decoded ``trajectory_msgs/msg/JointTrajectoryPoint``.

    Attributes
    ----------
    positions, velocities, accelerations, effort : tuple of float
        The four arrays, each of any length.
    time_from_start_ns : int
        ``time_from_start`` in integer nanoseconds (``sec * 10**9 + nanosec``).

    """

    positions: Tuple[float, ...]
    velocities: Tuple[float, ...]
    accelerations: Tuple[float, ...]
    effort: Tuple[float, ...]
    time_from_start_ns: int


class JointTrajectoryView(NamedTuple):
    """
    The fields of a decoded ``trajectory_msgs/msg/JointTrajectory``.

    Attributes
    ----------
    stamp_ns : int
        ``header.stamp`` in integer nanoseconds.
    frame_id : str
        ``header.frame_id``.
    joint_names : tuple of str
    points : tuple of JointTrajectoryPointView

    """

    stamp_ns: int
    frame_id: str
    joint_names: Tuple[str, ...]
    points: Tuple[JointTrajectoryPointView, ...]


def decode_joint_trajectory(data) -> JointTrajectoryView:
    """
    Decode any ``trajectory_msgs/msg/JointTrajectory`` from CDR.

    One decode replaces rclpy's conversion of the message to Python objects (a chunk of 20
    points is about a thousand objects), which a process with a subscription per joint node
    paid once per node.

    Parameters
    ----------
    data : bytes-like
        Serialized message. Bytes after the end of the message are ignored.

    Returns
    -------
    JointTrajectoryView
        The message's fields.

    Raises
    ------
    ValueError
        Malformed or truncated data (a count beyond the data, a string without its NUL or not
        UTF-8).

    """
    r = _Reader(_as_bytes(data), 'JointTrajectory')
    stamp_ns = r.stamp()
    frame_id = r.string('header.frame_id')
    names = r.strings('joint_names', r.count('joint_names', 5))
    n = r.count('points', 24)  # four empty arrays and the duration
    points = []
    doubles = r.doubles
    for i in range(n):
        positions = doubles('points.positions')
        velocities = doubles('points.velocities')
        accelerations = doubles('points.accelerations')
        effort = doubles('points.effort')
        pos = r.pos = r.pos + (-r.pos % 4)
        if pos + 8 > r.end:
            raise r.truncated(8, 'points.time_from_start', i)
        sec, nanosec = _I32_U32.unpack_from(r.data, pos)
        r.pos = pos + 8
        points.append(JointTrajectoryPointView(positions, velocities, accelerations, effort,
                                               sec * _NS + nanosec))
    return JointTrajectoryView(stamp_ns, frame_id, names, tuple(points))
