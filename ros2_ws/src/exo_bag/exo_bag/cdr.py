"""
Wire-exact CDR: a serialized message as a subscriber in another process receives it.

rclpy's ``serialize_message`` leaves junk in alignment padding and after the end; a recorder in
another process receives exact CDR zero-padded to 4 bytes. :meth:`exo_bag.BagWriter.write_message`
(the in-process experiment's path) normalizes with :func:`normalized` so that its bags hold the
same bytes as a recording of the graph. Decoding is rclpy's (``rclpy.serialization``); this
module only walks the layout to find the padding and the end.
"""

import struct

from exo_bag.interfaces import message_class

_PRIMITIVE_SIZES = {'boolean': 1, 'octet': 1, 'char': 1, 'int8': 1, 'uint8': 1, 'int16': 2,
                    'uint16': 2, 'int32': 4, 'uint32': 4, 'float': 4, 'int64': 8, 'uint64': 8,
                    'double': 8}
_PRIM, _STR, _PRIM_SEQ, _STR_SEQ, _NESTED, _NESTED_SEQ = range(6)


def cdr_plan(cls, depth: int = 0) -> tuple:
    """Field-by-field layout of a generated message class for :func:`normalized`."""
    from rosidl_parser import definition as d
    if depth > 32:
        raise ValueError('message nests too deep')
    plan = []
    for slot in cls.SLOT_TYPES:
        count, is_seq, element = 1, False, slot
        if isinstance(slot, d.Array):
            count, element = slot.size, slot.value_type
        elif isinstance(slot, d.AbstractSequence):
            is_seq, element = True, slot.value_type
        if isinstance(element, d.BasicType):
            size = _PRIMITIVE_SIZES.get(element.typename)
            if size is None:
                raise ValueError(f'unsupported primitive {element.typename}')
            plan.append((_PRIM_SEQ, size, 0) if is_seq else (_PRIM, size, count))
        elif isinstance(element, d.AbstractWString):
            raise ValueError('wstring')
        elif isinstance(element, d.AbstractString):
            plan.append((_STR_SEQ, 0, 0) if is_seq else (_STR, 0, count))
        elif isinstance(element, d.NamespacedType):
            sub = cdr_plan(message_class('/'.join(element.namespaces + [element.name])),
                           depth + 1)
            plan.append((_NESTED_SEQ, sub, 0) if is_seq else (_NESTED, sub, count))
        else:
            raise ValueError(f'unsupported field type {element!r}')
    if not plan:  # empty structures carry one uint8 member
        plan.append((_PRIM, 1, 1))
    return tuple(plan)


def cdr_walk(plan, buf, pos: int, u32, max_align: int, fix) -> int:
    """End offset of ``plan`` read from ``buf`` at ``pos``; zero the padding in ``fix``."""
    for kind, arg, count in plan:
        if kind == _PRIM:
            align = arg if arg < max_align else max_align
            pad = -pos % align
            if pad:
                fix[pos:pos + pad] = _ZEROS[:pad]
            pos += pad + arg * count
        elif kind == _STR:
            for _ in range(count):
                pad = -pos % 4
                if pad:
                    fix[pos:pos + pad] = _ZEROS[:pad]
                pos += pad
                pos += 4 + u32(buf, pos)[0]
        elif kind == _PRIM_SEQ or kind == _STR_SEQ or kind == _NESTED_SEQ:
            pad = -pos % 4
            if pad:
                fix[pos:pos + pad] = _ZEROS[:pad]
            pos += pad
            n = u32(buf, pos)[0]
            pos += 4
            if n > len(buf):
                raise ValueError('sequence length beyond the data')
            if kind == _PRIM_SEQ:
                if n:
                    align = arg if arg < max_align else max_align
                    pad = -pos % align
                    if pad:
                        fix[pos:pos + pad] = _ZEROS[:pad]
                    pos += pad + arg * n
            elif kind == _STR_SEQ:
                for _ in range(n):
                    pad = -pos % 4
                    if pad:
                        fix[pos:pos + pad] = _ZEROS[:pad]
                    pos += pad
                    pos += 4 + u32(buf, pos)[0]
            else:
                for _ in range(n):
                    pos = cdr_walk(arg, buf, pos, u32, max_align, fix)
        else:  # _NESTED
            for _ in range(count):
                pos = cdr_walk(arg, buf, pos, u32, max_align, fix)
        if pos > len(buf):
            raise ValueError('data too short')
    return pos


def normalized(data: bytes, plan, compiled=None) -> bytes:
    """
    Return ``data`` as a subscriber in another process receives it from Fast DDS.

    That is: cut to the exact CDR length, alignment padding zeroed, then zero-padded to a
    multiple of 4 bytes (the RTPS serialized payload; the encapsulation options stay 0).

    ``compiled`` is ``compile_walker(plan)``, used for CDR (the ROS 2 default encapsulation).
    """
    kind = data[1] if len(data) >= 4 and data[0] == 0 else -1
    if kind in (0, 1):        # CDR big/little endian
        max_align = 8
    elif kind in (6, 7):      # plain CDR2
        max_align = 4
        compiled = None
    else:
        raise ValueError('unknown CDR encapsulation')
    u32 = _U32_LE if kind % 2 else _U32_BE
    payload = bytearray(memoryview(data)[4:])
    if compiled is not None:
        end = compiled(payload, payload, u32)
    else:
        end = cdr_walk(plan, payload, 0, u32, max_align, payload)
    del payload[end:]
    payload += _ZEROS[:-end % 4]  # DDS pads the serialized payload to 4 bytes with zeros
    return bytes(data[:4]) + payload


_U32_LE = struct.Struct('<I').unpack_from
_U32_BE = struct.Struct('>I').unpack_from


_ZEROS = bytes(8)


def compile_walker(plan):
    """
    Build a straight-line Python function doing what :func:`cdr_walk` does, for CDR.

    The generated function handles CDR with alignment <= 8.

    The position is tracked at generation time as a residue modulo a power of two, so padding
    that is known in advance (most of a message's fields) costs nothing at run time.
    """
    lines = ['def walk(buf, fix, u32):', '    pos = 0']
    names = iter(range(1 << 30))
    unknown = (0, 1)

    def emit(depth, text):
        lines.append('    ' * depth + text)

    def align(depth, a, state):
        res, mod = state
        if a <= 1:
            return state
        if a <= mod:
            pad = -res % a
            if pad:
                emit(depth, f'fix[pos:pos + {pad}] = Z[:{pad}]')
                emit(depth, f'pos += {pad}')
            return ((res + pad) % mod, mod)
        emit(depth, f'p = -pos % {a}')
        emit(depth, 'if p:')
        emit(depth + 1, 'fix[pos:pos + p] = Z[:p]')
        emit(depth + 1, 'pos += p')
        return (0, a)

    def count_var(depth):
        n = f'n{next(names)}'
        emit(depth, f'{n} = u32(buf, pos)[0]')
        emit(depth, 'pos += 4')
        emit(depth, f'if {n} > len(buf):')
        emit(depth + 1, 'raise ValueError("sequence beyond the data")')
        return n

    def fields(sub, depth, state):
        for kind, arg, count in sub:
            if kind == _PRIM:
                state = align(depth, min(arg, 8), state)
                emit(depth, f'pos += {arg * count}')
                state = ((state[0] + arg * count) % state[1], state[1])
            elif kind == _STR:
                for _ in range(count):
                    align(depth, 4, state)
                    emit(depth, 'pos += 4 + u32(buf, pos)[0]')
                    state = unknown
            elif kind == _NESTED:
                for _ in range(count):
                    state = fields(arg, depth, state)
            else:
                state = align(depth, 4, state)
                n = count_var(depth)
                emit(depth, f'for _ in range({n}):' if kind != _PRIM_SEQ else f'if {n}:')
                if kind == _PRIM_SEQ:
                    align(depth + 1, min(arg, 8), ((state[0] + 4) % state[1], state[1]))
                    emit(depth + 1, f'pos += {arg} * {n}')
                elif kind == _STR_SEQ:
                    align(depth + 1, 4, unknown)
                    emit(depth + 1, 'pos += 4 + u32(buf, pos)[0]')
                else:
                    emit(depth + 1, 'pass')
                    fields(arg, depth + 1, unknown)
                state = unknown
        return state

    fields(plan, 1, (0, 8))
    emit(1, 'if pos > len(buf):')
    emit(2, 'raise ValueError("data too short")')
    emit(1, 'return pos')
    namespace = {'Z': _ZEROS}
    exec('\n'.join(lines), namespace)  # noqa: S102 - source generated from the message layout
    return namespace['walk']
