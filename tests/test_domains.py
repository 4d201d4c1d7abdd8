"""The tests' ROS domain allocator (tests/support/domains.py): never a domain of another session.

Each test makes its own allocator on a lock directory of its own; "another session" is another
process holding a lock file there.
"""

import subprocess
import sys

import pytest

from domains import DomainAllocator

HOLD = '''
import fcntl, os, sys
fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT, 0o600)
fcntl.flock(fd, fcntl.LOCK_EX)
print('held', flush=True)
sys.stdin.read()
'''
BASE, SPAN = 120, 100


@pytest.fixture
def other_session(tmp_path):
    """Hold a domain's lock from another process: ``hold(domain)``; released at the end."""
    procs = []

    def hold(domain):
        proc = subprocess.Popen([sys.executable, '-c', HOLD, str(tmp_path / f'{domain}.lock')],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        procs.append(proc)
        assert proc.stdout.readline().strip() == 'held'
        return proc

    yield hold
    for proc in procs:
        proc.stdin.close()
        proc.wait(timeout=30)


def _allocator(tmp_path, **kwargs):
    return DomainAllocator(base=BASE, span=SPAN, lock_dir=str(tmp_path), **kwargs)


def test_a_domain_held_by_another_session_is_never_handed_out(tmp_path, other_session):
    allocator = _allocator(tmp_path, start=41)
    theirs = BASE + 42
    proc = other_session(theirs)
    assert not allocator.claim(theirs)
    got = [allocator.next_domain() for _ in range(SPAN)]  # once round the whole span
    assert got[0] == BASE + 41 and theirs not in got
    assert set(got) == set(range(BASE, BASE + SPAN)) - {theirs}
    assert len(allocator.held) == 16 and allocator.held == tuple(got[-16:])
    proc.stdin.close()
    proc.wait(timeout=30)
    assert allocator.claim(theirs)  # the other session is gone: free again


def test_a_released_domain_is_free_for_another_session(tmp_path):
    mine = _allocator(tmp_path, hold=2)
    other = _allocator(tmp_path, hold=2)
    first = mine.next_domain()
    assert not other.claim(first)
    mine.next_domain()
    mine.next_domain()   # the third: the oldest (first) is released
    assert first not in mine.held and other.claim(first)


def test_a_block_of_domains_is_consecutive_and_skips_a_held_one(tmp_path, other_session):
    allocator = _allocator(tmp_path)
    theirs = BASE + 50
    other_session(theirs)
    for _ in range(SPAN):  # every start the allocator can take, once round
        first = allocator.next_block(3)
        block = set(range(first, first + 3))
        assert theirs not in block and block <= set(range(BASE, BASE + SPAN))
        assert block <= set(allocator.held)  # all three claimed by this session


def test_bad_arguments_and_a_full_range_are_one_line_errors(tmp_path, other_session):
    allocator = _allocator(tmp_path)
    for n in (0, 17):
        with pytest.raises(ValueError, match=f'a block of {n} domains: expected 1..16'):
            allocator.next_block(n)
    with pytest.raises(ValueError, match=r'domains 230..239: expected within 0..232'):
        DomainAllocator(base=230, span=10, lock_dir=str(tmp_path))
    (tmp_path / 'small').mkdir()
    small = DomainAllocator(base=BASE, span=2, lock_dir=str(tmp_path / 'small'))
    for domain in (BASE, BASE + 1):
        other_session(f'small/{domain}')
    with pytest.raises(RuntimeError, match=r'^no ROS_DOMAIN_ID free in 120..121: held by other '
                                           r'test sessions on this machine'):
        small.next_domain()
