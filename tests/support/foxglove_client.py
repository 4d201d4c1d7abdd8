"""
A minimal Foxglove WebSocket protocol client (``foxglove.sdk.v1``), for the tests and benchmarks.

Plain sockets (RFC 6455: text and binary messages, pings answered, no extensions), so what it
checks does not depend on a websocket library's own handling of the protocol.
"""

import base64
import json
import os
import socket
import struct
import time

SUBPROTOCOL = 'foxglove.sdk.v1'
#: Default wall seconds for the connection and for each awaited protocol message.
WAIT_S = 60.0


class WsClient:
    """A minimal RFC 6455 client (text and binary messages, ping answered, no extensions)."""

    def __init__(self, port, subprotocol=SUBPROTOCOL, host='127.0.0.1', timeout=WAIT_S,
                 rcvbuf=None):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        if rcvbuf:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.sock.settimeout(timeout)
        self.sock.connect((host, port))
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f'GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n'
                           f'Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n'
                           f'Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: '
                           f'{subprotocol}\r\n\r\n').encode())
        self.buf = b''
        while b'\r\n\r\n' not in self.buf:
            chunk = self.sock.recv(4096)
            if not chunk:
                break
            self.buf += chunk
        head, _, self.buf = self.buf.partition(b'\r\n\r\n')
        self.status_line = head.split(b'\r\n')[0].decode(errors='replace')
        self.pending = []    # binary messages read while looking for a text one

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(1 << 16)
            if not chunk:
                raise ConnectionError('the server closed the connection')
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def recv(self):
        """``(opcode, payload)`` of the next whole message (1: text, 2: binary, 8: close)."""
        parts, opcode = [], None
        while True:
            b0, b1 = self._read(2)
            n = b1 & 0x7f
            if n == 126:
                n = struct.unpack('>H', self._read(2))[0]
            elif n == 127:
                n = struct.unpack('>Q', self._read(8))[0]
            if b1 & 0x80:
                self._read(4)  # a server never masks; tolerate it
            data = self._read(n)
            op = b0 & 0x0f
            if op == 9:
                self._send(10, data)
                continue
            if op >= 8:
                if op == 8:
                    return 8, data
                continue
            opcode = op if opcode is None else opcode
            parts.append(data)
            if b0 & 0x80:
                return opcode, b''.join(parts)

    def _send(self, op, data):
        n = len(data)
        head = bytes([0x80 | op])
        if n < 126:
            head += bytes([0x80 | n])
        elif n < 1 << 16:
            head += bytes([0x80 | 126]) + struct.pack('>H', n)
        else:
            head += bytes([0x80 | 127]) + struct.pack('>Q', n)
        mask = os.urandom(4)
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def send_json(self, obj):
        self._send(1, json.dumps(obj).encode())

    def send_binary(self, data):
        self._send(2, data)

    def close(self):
        try:
            self._send(8, b'')
        except OSError:
            pass
        self.sock.close()


class FoxgloveClient(WsClient):
    """The protocol's client side: server info, channels, subscriptions, parameters."""

    def __init__(self, port, **kwargs):
        super().__init__(port, **kwargs)
        self.others = []     # text messages read while looking for another
        assert self.status_line.startswith('HTTP/1.1 101'), self.status_line
        self.info = self.next_json('serverInfo')
        self.channels = {ch['topic']: ch
                         for ch in self.next_json('advertise')['channels']}
        self.by_subscription = {}

    def next_json(self, op, timeout=WAIT_S):
        """The next text message of ``op`` (binary ones are kept in ``pending``)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            kind, data = self.recv()
            if kind == 2:
                self.pending.append(data)
                continue
            assert kind == 1, (kind, data)
            msg = json.loads(data)
            if msg.get('op') == op:
                return msg
            self.others.append(msg)
        raise AssertionError(f'no {op} message within {timeout} s')

    def subscribe(self, *topics):
        subs = []
        for topic in topics:
            sid = len(self.by_subscription) + 1
            self.by_subscription[sid] = topic
            subs.append({'id': sid, 'channelId': self.channels[topic]['id']})
        self.send_json({'op': 'subscribe', 'subscriptions': subs})

    def next_message(self):
        """``(topic, log_time_ns, cdr bytes)`` of the next message data."""
        while True:
            if self.pending:
                data = self.pending.pop(0)
            else:
                kind, data = self.recv()
                if kind == 1:
                    self.others.append(json.loads(data))
                    continue
                assert kind == 2, (kind, data)
            if data[0] != 0x01:
                continue  # time, service response ...
            sid, log_time = struct.unpack_from('<IQ', data, 1)
            return self.by_subscription[sid], log_time, data[13:]

    def get_parameters(self, names=(), request_id='get'):
        self.send_json({'op': 'getParameters', 'parameterNames': list(names), 'id': request_id})
        reply = self.next_json('parameterValues')
        assert reply.get('id') == request_id, reply
        return {p['name']: p['value'] for p in reply['parameters']}
