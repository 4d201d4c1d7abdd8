"""Tests of :mod:`exo_graph.throttle` (ROS-free)."""

import doctest

import pytest

from exo_graph import throttle
from exo_graph.throttle import shorten, Throttle


class FakeClock:
    """A clock the test moves by hand."""

    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_first_line_passes_then_suppressed_until_period():
    clock = FakeClock()
    t = Throttle(1.0, clock=clock)
    assert t.text('a', 'x') == 'x'
    clock.t = 0.5
    assert t.text('a', 'x') is None
    assert t.text('a', 'x') is None
    clock.t = 1.0
    assert t.text('a', 'x') == 'x (2 more suppressed in the last 1.0 s)'
    clock.t = 2.5
    assert t.text('a', 'x') == 'x'
    assert t.count('a') == 5


def test_causes_are_independent_and_pending_counts():
    clock = FakeClock()
    t = Throttle(1.0, clock=clock)
    assert t.allow('a') == (0, 0.0)
    assert t.allow('b') == (0, 0.0)
    assert t.allow('a') is None
    assert t.pending() == {'a': 1}
    assert t.count('c') == 0


def test_clock_going_backwards_lets_a_line_through():
    clock = FakeClock()
    clock.t = 10.0
    t = Throttle(1.0, clock=clock)
    t.allow('a')
    clock.t = 5.0
    assert t.allow('a') is not None


def test_at_most_one_line_per_second_in_a_flood():
    clock = FakeClock()
    t = Throttle(1.0, clock=clock)
    lines = 0
    for i in range(3000):           # 3000 messages in 3 s
        clock.t = i / 1000.0
        lines += t.text('flood', 'w') is not None
    assert lines == 3


def test_bad_period_is_refused():
    with pytest.raises(ValueError, match='period_s'):
        Throttle(0.0)


def test_shorten():
    assert shorten('fast') == "'fast'"
    long = 'x' * 1_000_000
    out = shorten(long)
    assert len(out) < 230
    assert out.endswith('... (1000002 chars)')
    assert shorten('abc', limit=2) == "'a... (5 chars)"


def test_doctests():
    assert doctest.testmod(throttle).failed == 0
