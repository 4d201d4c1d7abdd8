"""Test-wide settings: DDS stays on this machine, and every ROS graph gets its own domain."""

import collections
import fcntl
import itertools
import os
import signal
import sys
import tempfile

import pytest

# Shared test helpers (process harness, observer node): tests/support.
sys.path.insert(0, os.path.join(os.path.dirname(__file__), 'support'))

# Localhost-only discovery for every process a test starts (Jazzy's setting); the legacy
# switch must be unset, and no static peers.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.pop('ROS_LOCALHOST_ONLY', None)
os.environ.pop('ROS_STATIC_PEERS', None)
os.environ.setdefault('MPLBACKEND', 'Agg')

# SIGINT at its default for every process a test starts. A shell without job control starts a
# background job (`bash scripts/test.sh &`) with SIGINT ignored, every process inherits that,
# and rclpy does not override it: `ros2 topic pub` then ignored the tests' SIGINT and ran until
# the 30 s deadline. Ctrl-C on the tests themselves keeps working (KeyboardInterrupt).
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

_DOMAIN_BASE = 120
_DOMAIN_SPAN = 100
_domains = itertools.count((os.getpid() * 7) % _DOMAIN_SPAN)
#: Another test session on this machine (a second checkout's suite, a benchmark's) must not
#: share a domain with this one: its graphs would join ours. Each domain this session uses is
#: claimed with an exclusive lock on a file in this directory, released when the session no
#: longer needs it (or exits).
_DOMAIN_LOCKS = os.path.join(tempfile.gettempdir(), f'exo-ros-domains-{os.getuid()}')
#: How many of this session's most recent domains stay claimed (the tests run one at a time;
#: a module's graph may outlive a few tests of its module).
_DOMAINS_HELD = 16
_held: 'collections.OrderedDict[int, int]' = collections.OrderedDict()  # domain -> lock fd


def _claim(domain: int) -> bool:
    """Claim ``domain`` for this session; False if another session holds it."""
    if domain in _held:
        _held.move_to_end(domain)
        return True
    os.makedirs(_DOMAIN_LOCKS, exist_ok=True)
    fd = os.open(os.path.join(_DOMAIN_LOCKS, f'{domain}.lock'), os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return False
    _held[domain] = fd
    while len(_held) > _DOMAINS_HELD:
        _, old = _held.popitem(last=False)
        os.close(old)  # releases its lock
    return True


def next_domain_id() -> int:
    """
    A ROS_DOMAIN_ID (120..219) not used by another graph of this session or of another.

    Within the session the domains go round (the graphs of a test are gone before the next
    test's); a domain another session on this machine holds is skipped.
    """
    for _ in range(_DOMAIN_SPAN):
        domain = _DOMAIN_BASE + next(_domains) % _DOMAIN_SPAN
        if _claim(domain):
            return domain
    raise RuntimeError(f'every ROS_DOMAIN_ID {_DOMAIN_BASE}..{_DOMAIN_BASE + _DOMAIN_SPAN - 1} '
                       f'is held by other test sessions on this machine (locks in '
                       f'{_DOMAIN_LOCKS})')


def next_domain_block(n: int) -> int:
    """
    The first of ``n`` consecutive ROS domains, all claimed as :func:`next_domain_id` claims one.

    For a tool that puts its own graphs on the domains after ``ROS_DOMAIN_ID`` (the study:
    ``ROS_DOMAIN_ID + 1``, ``+ 2``, ...). A block with a domain another session holds is skipped.
    """
    if not 1 <= n <= _DOMAINS_HELD:
        raise ValueError(f'a block of {n} domains: expected 1..{_DOMAINS_HELD}')
    for _ in range(_DOMAIN_SPAN):
        first = _DOMAIN_BASE + next(_domains) % (_DOMAIN_SPAN - n + 1)
        if all(_claim(d) for d in range(first, first + n)):
            return first
    raise RuntimeError(f'no {n} consecutive ROS_DOMAIN_IDs free in {_DOMAIN_BASE}..'
                       f'{_DOMAIN_BASE + _DOMAIN_SPAN - 1} (locks in {_DOMAIN_LOCKS})')


@pytest.fixture
def ros_domain_id(monkeypatch):
    """Give the test (and every process it starts) a ROS domain of its own."""
    domain = next_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    return domain


@pytest.fixture
def ros_domain_block(monkeypatch):
    """The test's ROS domain (in ``ROS_DOMAIN_ID``), with the next two claimed for it too."""
    domain = next_domain_block(3)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    return domain


@pytest.fixture(scope='module')
def module_ros_domain_id():
    """A ROS domain of its own for a module's tests that share one running graph."""
    domain = next_domain_id()
    patch = pytest.MonkeyPatch()
    patch.setenv('ROS_DOMAIN_ID', str(domain))
    yield domain
    patch.undo()
