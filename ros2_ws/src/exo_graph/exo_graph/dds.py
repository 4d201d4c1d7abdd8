"""
DDS on the loopback interface: the project's Fast DDS profile, checked before and after use.

ROS-free (no rclpy). ``env.sh`` points ``FASTRTPS_DEFAULT_PROFILES_FILE`` at the profile this
package installs (``share/exo_graph/config/fastdds_loopback.xml``): one UDPv4 transport
limited to 127.0.0.1 and no built-in transports, so the domain's ports listen on loopback;
rmw_fastrtps, for ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, adds its shared-memory transport
(the data path) and a UDPv4 transport of its own. Fast DDS falls back to its defaults, every
interface, when it cannot read or parse a profile, and only logs it; so every process of the
project asks :func:`profile_error` before it starts DDS and :func:`exposure_error` once its
participant exists, and ends with a one-line error (exit 2) instead of listening on every
interface.

What stays beyond loopback, and why it is harmless: rmw_fastrtps's own UDPv4 transport has no
interface list, and Fast DDS opens its *send* sockets on ``0.0.0.0`` and on each interface's
address (ephemeral ports). Nothing reads them: a datagram sent to one waits in the kernel's
queue until the socket closes (the tests send some and watch the queue). No RTPS parser sees
what arrives there.
"""

from __future__ import annotations

import ipaddress
import os
import re
import socket
from typing import List, Mapping, NamedTuple, Optional
import xml.etree.ElementTree as ElementTree

#: The environment variable Fast DDS (2.x) reads its XML profiles from.
PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
#: The profile's file name in ``share/exo_graph/config``.
PROFILE_NAME = 'fastdds_loopback.xml'
_NS = '{http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles}'
_UDP_TYPES = ('UDPv4', 'UDPv6')
#: RTPS port mapping (RTPS 2.2, 9.6.1.1; Fast DDS defaults): PB, DG, PG, d0..d3.
_PB, _DG, _PG, _D0, _D1, _D2, _D3 = 7400, 250, 2, 0, 10, 1, 11
#: Participant ids whose unicast ports count as the domain's (Fast DDS picks the first free).
_PARTICIPANT_IDS = 120
#: The ports below the domain ports that Fast DDS binds for default user traffic.
_DEFAULT_USER_PORTS = range(7000, 7400)


def _tag(element) -> str:
    return element.tag[len(_NS):] if element.tag.startswith(_NS) else element.tag


def _find(element, name: str):
    return [e for e in element.iter() if _tag(e) == name]


def _loopback(address: str) -> bool:
    try:
        ip = ipaddress.ip_address(address.strip())
    except ValueError:
        return False
    mapped = getattr(ip, 'ipv4_mapped', None)  # ::ffff:127.0.0.1 is 127.0.0.1 too
    return (mapped or ip).is_loopback


def profile_error(environ: Optional[Mapping[str, str]] = None) -> Optional[str]:
    """
    Check the Fast DDS profile of this process's environment before DDS starts.

    Parameters
    ----------
    environ : mapping, optional
        Default ``os.environ``.

    Returns
    -------
    str or None
        None when no profile is set (DDS widened on purpose: see the README) or the profile
        is readable, parses, and keeps every UDP transport on loopback; else one line naming
        the file and what is wrong.

    """
    environ = os.environ if environ is None else environ
    path = environ.get(PROFILE_VARIABLE, '')
    if not path:
        return None
    what = f'{PROFILE_VARIABLE}={path}'
    try:
        with open(path, 'rb') as stream:
            data = stream.read()
    except OSError as exc:
        return f'{what}: cannot read the DDS profile ({exc.strerror or exc})'
    try:
        root = ElementTree.fromstring(data)
    except ElementTree.ParseError as exc:
        return f'{what}: the DDS profile is not well-formed XML ({exc})'
    participants = [p for p in _find(root, 'participant')
                    if p.get('is_default_profile', '').lower() == 'true']
    if not participants:
        return (f'{what}: the DDS profile has no default participant profile '
                '(is_default_profile="true"): Fast DDS would use its defaults, every interface')
    builtin = _find(participants[0], 'useBuiltinTransports')
    if not builtin or builtin[0].text is None or builtin[0].text.strip().lower() != 'false':
        return (f'{what}: the participant profile must set <useBuiltinTransports>false'
                '</useBuiltinTransports> (the built-in UDP transport listens on every '
                'interface)')
    for transport in _find(root, 'transport_descriptor'):
        kinds = _find(transport, 'type')
        kind = (kinds[0].text or '').strip() if kinds else ''
        ident = ''.join(t.text or '' for t in _find(transport, 'transport_id')).strip()
        if kind not in _UDP_TYPES + ('SHM',):
            return (f'{what}: transport {ident or "?"!r} has type {kind or "(none)"!r}; this '
                    f'profile may only use {", ".join(_UDP_TYPES)} or SHM')
        if kind in _UDP_TYPES:
            addresses = [(a.text or '').strip() for a in _find(transport, 'address')]
            if not addresses:
                return (f'{what}: UDP transport {ident!r} has no interfaceWhiteList: it would '
                        'listen on every interface')
            wide = [a for a in addresses if not _loopback(a)]
            if wide:
                return (f'{what}: UDP transport {ident!r} allows {wide[0]!r}, which is not a '
                        'loopback address')
    return None


class BoundSocket(NamedTuple):
    """One inet socket of a process, as ``/proc/<pid>/net`` lists it."""

    protocol: str      # 'udp', 'udp6', 'tcp', 'tcp6'
    address: str       # local address
    port: int          # local port
    listening: bool    # TCP: LISTEN state; UDP: always True (bound)
    receive_queue: int  # bytes waiting to be read

    @property
    def loopback(self) -> bool:
        """Whether the socket is bound to a loopback address."""
        return _loopback(self.address)

    def __str__(self) -> str:
        host = f'[{self.address}]' if ':' in self.address else self.address
        return f'{self.protocol} {host}:{self.port}'


def _address(hex_address: str) -> str:
    raw = bytes.fromhex(hex_address)
    if len(raw) == 4:
        return socket.inet_ntop(socket.AF_INET, raw[::-1])
    # IPv6: four 32-bit words, each in host (little-endian) order
    words = b''.join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
    return socket.inet_ntop(socket.AF_INET6, words)


def process_sockets(pid='self') -> List[BoundSocket]:
    """
    Return the inet sockets (UDP and TCP, IPv4 and IPv6) a process holds open.

    From ``/proc/<pid>/fd`` (its socket inodes) and ``/proc/<pid>/net/{udp,udp6,tcp,tcp6}``.
    A TCP socket counts as listening in the LISTEN state only (a connected one was bound by
    ``connect``); every bound UDP socket can receive.

    Raises
    ------
    OSError
        When the process is gone or its ``/proc`` is not readable.

    """
    inodes = set()
    fd_dir = f'/proc/{pid}/fd'
    for fd in os.listdir(fd_dir):
        try:
            link = os.readlink(os.path.join(fd_dir, fd))
        except OSError:
            continue
        match = re.fullmatch(r'socket:\[(\d+)\]', link)
        if match:
            inodes.add(match.group(1))
    out: List[BoundSocket] = []
    for protocol in ('udp', 'udp6', 'tcp', 'tcp6'):
        try:
            lines = open(f'/proc/{pid}/net/{protocol}', encoding='ascii').read().splitlines()
        except OSError:
            continue
        for line in lines[1:]:
            fields = line.split()
            if len(fields) < 10 or fields[9] not in inodes:
                continue
            hex_address, hex_port = fields[1].split(':')
            queue = int(fields[4].split(':')[1], 16)
            listening = protocol.startswith('udp') or fields[3] == '0A'  # TCP_LISTEN
            out.append(BoundSocket(protocol, _address(hex_address), int(hex_port, 16),
                                   listening, queue))
    return out


def domain_ports(domain_id: int) -> set:
    """Return the RTPS ports of a domain: discovery and user, multicast and unicast."""
    base = _PB + _DG * int(domain_id)
    ports = {base + _D0, base + _D2}
    for participant in range(_PARTICIPANT_IDS):
        ports |= {base + _D1 + _PG * participant, base + _D3 + _PG * participant}
    return ports | set(_DEFAULT_USER_PORTS)


def ephemeral_ports() -> range:
    """Return the kernel's ephemeral port range (``ip_local_port_range``; Linux default)."""
    try:
        with open('/proc/sys/net/ipv4/ip_local_port_range', encoding='ascii') as stream:
            low, high = (int(v) for v in stream.read().split())
        return range(low, high + 1)
    except (OSError, ValueError):
        return range(32768, 61000)


def applied_profile_missing(domain_id: int, wide_ports, ephemeral: range) -> List[int]:
    """
    Return the ports among ``wide_ports`` that show Fast DDS listening beyond loopback.

    ``wide_ports`` are the ports of a process's sockets bound to an address that is not
    loopback. Fast DDS's send sockets take ephemeral ports, and for a domain above 100 the
    domain's ports lie in the ephemeral range, so one of them can land on a domain port by
    chance. A participant that ignored the profile binds its ports on purpose: a domain port
    outside the ephemeral range, or both unicast ports (discovery and user) of one participant.

    Returns
    -------
    list of int
        Those ports, in increasing order (empty: nothing shows it).

    """
    base = _PB + _DG * int(domain_id)
    wide = set(wide_ports)
    found = {p for p in wide & domain_ports(domain_id) if p not in ephemeral}
    for participant in range(_PARTICIPANT_IDS):
        pair = {base + _D1 + _PG * participant, base + _D3 + _PG * participant}
        if pair <= wide:
            found |= pair
    return sorted(found)


def exposure_error(domain_id: int, environ: Optional[Mapping[str, str]] = None,
                   pid='self') -> Optional[str]:
    """
    Check, once the DDS participant exists, that it listens on loopback only.

    Only with the project's profile in effect (a loopback profile, :func:`profile_error`
    passes): sockets on the domain's RTPS ports (:func:`domain_ports`) bound to another
    address, as :func:`applied_profile_missing` tells them from send sockets, mean Fast DDS
    did not apply the profile.

    Returns
    -------
    str or None
        None, or one line naming the profile and the first such socket.

    """
    environ = os.environ if environ is None else environ
    path = environ.get(PROFILE_VARIABLE, '')
    if not path or profile_error(environ) is not None:
        return None
    try:
        sockets = [s for s in process_sockets(pid) if s.listening and not s.loopback]
    except OSError:
        return None  # no /proc (not Linux): nothing to check
    ports = applied_profile_missing(domain_id, {s.port for s in sockets}, ephemeral_ports())
    wide = [s for s in sockets if s.port in ports]
    if not wide:
        return None
    return (f'{PROFILE_VARIABLE}={path}: Fast DDS did not apply the DDS profile: this process '
            f'listens on {wide[0]} (ROS domain {domain_id}); refusing to run with DDS open to '
            'every interface')
