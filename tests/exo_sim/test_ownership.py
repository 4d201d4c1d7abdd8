"""The command topics' ownership check (exo_sim.ownership), without ROS."""

import pytest

from exo_sim.ownership import full_node_name, OwnershipCheck, UNKNOWN_NODE

OWNERS = {'left_knee_fe': '/mfanftsmc_left_knee_fe', 'right_knee_fe': '/mfanftsmc_right_knee_fe'}
OWNER = {'left_knee_fe': [('/', 'mfanftsmc_left_knee_fe')],
         'right_knee_fe': [('/', 'mfanftsmc_right_knee_fe')]}
UNNAMED = ('', UNKNOWN_NODE)


def _check(timeout=5.0):
    return OwnershipCheck(owners=OWNERS, identify_timeout=timeout)


def test_full_node_name():
    assert full_node_name('', 'n') == '/n'
    assert full_node_name('/', 'n') == '/n'
    assert full_node_name('/ns', 'n') == '/ns/n'
    assert full_node_name('/ns/', 'n') == '/ns/n'


def test_only_the_owner_is_no_intruder():
    check = _check()
    check.start(0.0)
    assert check.update(OWNER, 1.0) == {}
    assert check.update({}, 2.0) == {}  # no publisher at all: nothing to distrust


def test_another_node_and_a_second_owner_are_named_at_once():
    check = _check()
    pubs = dict(OWNER, left_knee_fe=OWNER['left_knee_fe'] + [('/', 'talker'), ('/x', 'b'),
                                                             ('/', 'mfanftsmc_left_knee_fe')])
    assert check.update(pubs, 0.0) == {
        'left_knee_fe': ('/talker', '/x/b', '/mfanftsmc_left_knee_fe (a second node of that name)')}


def test_an_unnamed_publisher_before_the_start_is_waited_for_not_an_intruder():
    check = _check(timeout=2.0)
    pubs = dict(OWNER, right_knee_fe=OWNER['right_knee_fe'] + [UNNAMED])
    # however long start-up takes, an unnamed publisher is only something to wait for
    assert check.update(pubs, 0.0) == {}
    assert check.update(pubs, 100.0) == {}
    assert check.unidentified == {'right_knee_fe': 1}
    # its name arrives: nothing left to wait for
    assert check.update(OWNER, 101.0) == {}
    assert check.unidentified == {}


def test_an_unnamed_publisher_after_the_start_becomes_an_intruder_after_the_timeout():
    check = _check(timeout=2.0)
    pubs = dict(OWNER, right_knee_fe=OWNER['right_knee_fe'] + [UNNAMED, UNNAMED])
    assert check.update(pubs, 0.0) == {}
    check.start(10.0)
    # the grace counts from the start, not from when it appeared before the start
    assert check.update(pubs, 11.9) == {}
    assert check.update(pubs, 12.1) == {'right_knee_fe': ('2 publisher(s) of no known ROS node',)}
    # it goes away; one that appears later gets its own grace from when it appeared
    assert check.update(OWNER, 13.0) == {}
    assert check.update(pubs, 20.0) == {}
    assert check.update(pubs, 21.9) == {}
    assert check.update(pubs, 22.1) == {'right_knee_fe': ('2 publisher(s) of no known ROS node',)}


@pytest.mark.parametrize('bad', [0, -1.0, float('nan'), float('inf'), '5'])
def test_identify_timeout_is_checked(bad):
    with pytest.raises(ValueError, match='identify_timeout must be a positive finite'):
        _check(timeout=bad)
