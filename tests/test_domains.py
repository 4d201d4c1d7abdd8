"""The tests' ROS domain allocator (tests/conftest.py): no domain shared with another session."""

import os
import subprocess
import sys

import pytest

HOLD = '''
import fcntl, os, sys
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT, 0o600)
fcntl.flock(fd, fcntl.LOCK_EX)
print('held', flush=True)
sys.stdin.read()
'''


@pytest.fixture
def allocator(request):
    for plugin in request.config.pluginmanager.get_plugins():
        if callable(getattr(plugin, 'next_domain_id', None)):
            return plugin
    pytest.fail('tests/conftest.py next_domain_id not found')


def test_a_domain_held_by_another_session_is_never_handed_out(allocator):
    base, span = allocator._DOMAIN_BASE, allocator._DOMAIN_SPAN
    theirs = next(d for d in range(base, base + span) if d not in allocator._held)
    lock = f'{allocator._DOMAIN_LOCKS}/{theirs}.lock'
    os.makedirs(allocator._DOMAIN_LOCKS, exist_ok=True)
    other = subprocess.Popen([sys.executable, '-c', HOLD, lock], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == 'held'
        assert not allocator._claim(theirs)
        got = [allocator.next_domain_id() for _ in range(span)]  # once round the whole span
        assert theirs not in got
        assert set(got) <= set(range(base, base + span)) - {theirs}
        assert len(allocator._held) <= allocator._DOMAINS_HELD
    finally:
        other.stdin.close()
        other.wait(timeout=30)
    assert allocator._claim(theirs)  # the other session is gone: free again


def test_a_block_of_domains_is_consecutive_and_skips_a_held_one(allocator):
    base, span = allocator._DOMAIN_BASE, allocator._DOMAIN_SPAN
    theirs = next(d for d in range(base + 2, base + span) if d not in allocator._held)
    lock = f'{allocator._DOMAIN_LOCKS}/{theirs}.lock'
    os.makedirs(allocator._DOMAIN_LOCKS, exist_ok=True)
    other = subprocess.Popen([sys.executable, '-c', HOLD, lock], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == 'held'
        for _ in range(span):  # every start the allocator can take, once round
            first = allocator.next_domain_block(3)
            block = set(range(first, first + 3))
            assert theirs not in block and block <= set(range(base, base + span))
            assert block <= set(allocator._held)  # all three claimed by this session
    finally:
        other.stdin.close()
        other.wait(timeout=30)
    with pytest.raises(ValueError, match='a block of 0 domains'):
        allocator.next_domain_block(0)
