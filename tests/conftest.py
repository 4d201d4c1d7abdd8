"""Test-wide settings: DDS stays on this machine, and every ROS graph gets its own domain."""

import os
import signal
import sys
import tempfile

import pytest

# Shared test helpers (process harness, observer node): tests/support.
sys.path.insert(0, os.path.join(os.path.dirname(__file__), 'support'))

from domains import DomainAllocator  # noqa: E402  (tests/support, on the path just above)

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

#: Every graph of this session gets a ROS domain of 120..219 that no other test session on this
#: machine holds (tests/support/domains.py); sessions start at different points of the range.
DOMAINS = DomainAllocator(base=120, span=100, start=os.getpid() * 7,
                          lock_dir=os.path.join(tempfile.gettempdir(),
                                                f'exo-ros-domains-{os.getuid()}'))


def next_domain_id() -> int:
    """A ROS_DOMAIN_ID not used by another graph of this session or of another."""
    return DOMAINS.next_domain()


@pytest.fixture
def ros_domain_id(monkeypatch):
    """Give the test (and every process it starts) a ROS domain of its own."""
    domain = next_domain_id()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    return domain


@pytest.fixture
def ros_domain_block(monkeypatch):
    """The test's ROS domain (in ``ROS_DOMAIN_ID``), with the next two claimed for it too."""
    domain = DOMAINS.next_block(3)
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
