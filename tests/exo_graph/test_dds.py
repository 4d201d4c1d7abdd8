"""The project's Fast DDS profile and the socket checks (exo_graph.dds): no DDS needed."""

import os
import pathlib
import socket

import pytest

from exo_graph import dds

PROFILE = (pathlib.Path(__file__).resolve().parents[2] / 'ros2_ws' / 'src' / 'exo_graph'
           / 'config' / dds.PROFILE_NAME)


def _env(path):
    return {dds.PROFILE_VARIABLE: str(path)}


def _variant(tmp_path, old, new, name='variant.xml'):
    text = PROFILE.read_text()
    assert old in text, old
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


def test_the_shipped_profile_passes_and_no_profile_is_a_choice():
    assert dds.profile_error(_env(PROFILE)) is None
    assert dds.profile_error({}) is None  # EXO_DDS_SCOPE=subnet: no profile on purpose


def test_env_sh_points_at_the_installed_profile():
    """The tests run under env.sh: the profile in effect is the one this package installs."""
    path = os.environ.get(dds.PROFILE_VARIABLE)
    assert path and path.endswith(os.path.join('share', 'exo_graph', 'config',
                                               dds.PROFILE_NAME)), path
    assert pathlib.Path(path).read_bytes() == PROFILE.read_bytes()


@pytest.mark.parametrize('old, new, fragment', [
    ('<address>127.0.0.1</address>', '<address>192.0.2.2</address>',
     "allows '192.0.2.2', which is not a loopback address"),
    ('<address>127.0.0.1</address>', '<address>999.1.1.1</address>',
     "allows '999.1.1.1', which is not a loopback address"),
    ('<interfaceWhiteList>\n          <address>127.0.0.1</address>\n        </interfaceWhiteList>',
     '', "has no interfaceWhiteList: it would listen on every interface"),
    ('<type>UDPv4</type>', '<type>UDPv9</type>', "has type 'UDPv9'"),
    ('<useBuiltinTransports>false</useBuiltinTransports>',
     '<useBuiltinTransports>true</useBuiltinTransports>', 'must set <useBuiltinTransports>'),
    ('is_default_profile="true"', 'is_default_profile="false"',
     'has no default participant profile'),
    ('</dds>', '', 'is not well-formed XML'),
])
def test_a_profile_that_would_open_dds_is_one_line_naming_the_file(tmp_path, old, new,
                                                                   fragment):
    path = _variant(tmp_path, old, new)
    error = dds.profile_error(_env(path))
    assert error is not None and fragment in error, error
    assert error.startswith(f'{dds.PROFILE_VARIABLE}={path}: ') and '\n' not in error


def test_an_unreadable_profile_is_one_line(tmp_path):
    error = dds.profile_error(_env(tmp_path / 'missing.xml'))
    assert error == (f'{dds.PROFILE_VARIABLE}={tmp_path / "missing.xml"}: cannot read the DDS '
                     'profile (No such file or directory)')
    error = dds.profile_error(_env(tmp_path))  # a folder
    assert 'cannot read the DDS profile' in error and '\n' not in error


def test_process_sockets_lists_this_process_bound_sockets():
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tcp = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    udp6 = socket.socket(socket.AF_INET6, socket.SOCK_DGRAM)
    mapped = socket.socket(socket.AF_INET6, socket.SOCK_STREAM)
    try:
        udp.bind(('127.0.0.1', 0))
        mapped.bind(('::ffff:127.0.0.1', 0))  # IPv4-mapped loopback (as Ray binds it)
        mapped.listen(1)
        tcp.bind(('0.0.0.0', 0))
        tcp.listen(1)
        udp6.bind(('::1', 0))
        got = {(s.protocol, s.address, s.port): s for s in dds.process_sockets()}
        u = got[('udp', '127.0.0.1', udp.getsockname()[1])]
        assert u.listening and u.loopback and str(u) == f'udp 127.0.0.1:{u.port}'
        t = got[('tcp', '0.0.0.0', tcp.getsockname()[1])]
        assert t.listening and not t.loopback
        v6 = got[('udp6', '::1', udp6.getsockname()[1])]
        assert v6.loopback and str(v6) == f'udp6 [::1]:{v6.port}'
        assert got[('tcp6', '::ffff:127.0.0.1', mapped.getsockname()[1])].loopback
        # a datagram waits in the queue of a socket nobody reads
        udp.sendto(b'x' * 50, udp.getsockname())
        queued = {s.port: s.receive_queue for s in dds.process_sockets()}
        assert queued[u.port] > 0
    finally:
        for s in (udp, tcp, udp6, mapped):
            s.close()


def test_domain_ports_follow_the_rtps_port_mapping():
    ports = dds.domain_ports(97)
    assert {31650, 31651, 31660, 31661, 31662, 31663} <= ports  # 7400 + 250 * 97 + ...
    assert 31652 not in ports and 7000 in ports


def test_a_send_socket_on_a_domain_port_by_chance_is_not_an_unapplied_profile():
    """Domains above 100 have their ports in the ephemeral range, where send sockets land."""
    ephemeral = range(32768, 61000)
    base = 7400 + 250 * 179                       # 52150: inside the ephemeral range
    one = base + 10 + 2 * 5                       # participant 5's discovery port only
    assert dds.applied_profile_missing(179, {one, 40001}, ephemeral) == []
    # both unicast ports of one participant: bound on purpose
    assert dds.applied_profile_missing(179, {one, one + 1, 40001}, ephemeral) == [one, one + 1]
    # a domain port outside the ephemeral range is never a send socket's
    assert dds.applied_profile_missing(3, {8160}, ephemeral) == [8160]
    assert dds.applied_profile_missing(3, {7001}, ephemeral) == [7001]
    assert dds.applied_profile_missing(3, {8160}, range(1024, 65536)) == []


def test_the_ephemeral_range_is_the_kernels():
    ports = dds.ephemeral_ports()
    assert 1024 <= ports.start < ports.stop <= 65536


def test_exposure_error_names_a_domain_port_bound_beyond_loopback():
    """A participant whose profile Fast DDS refused listens on 0.0.0.0: the check says so."""
    wide = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        wide.bind(('0.0.0.0', 7400 + 250 * 3 + 10))  # domain 3, participant 0, discovery
    except OSError:
        wide.close()
        pytest.skip('the port of the fake participant is taken on this machine')
    try:
        error = dds.exposure_error(3, _env(PROFILE))
        assert error == (f'{dds.PROFILE_VARIABLE}={PROFILE}: Fast DDS did not apply the DDS '
                         'profile: this process listens on udp 0.0.0.0:8160 (ROS domain 3); '
                         'refusing to run with DDS open to every interface')
        assert dds.exposure_error(4, _env(PROFILE)) is None  # another domain's ports
        assert dds.exposure_error(3, {}) is None             # no profile: widened on purpose
    finally:
        wide.close()
