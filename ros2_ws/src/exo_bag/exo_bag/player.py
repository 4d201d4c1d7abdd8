"""
Play a rosbag2 MCAP bag back onto the graph: ``ros2 run exo_bag player BAG [options]``.

``ros2 bag play`` runs the same code (:mod:`exo_bag.verb` builds its options with
:func:`add_play_arguments` and calls :func:`run`).

Every recorded topic (or ``--topics``) gets a publisher with the QoS its recorded publishers
offered (rosbag2's rule: their common profile when they agree, else the default), and the
recorded bytes are published unchanged in log-time order, paced by the recording timeline
(``--rate``), optionally from ``--start-offset`` seconds in, looping, with ``--remap OLD:=NEW``
and ``--clock [HZ]`` (publish ``/clock`` from the bag timeline; a recorded ``/clock`` is then
left out). SIGINT/SIGTERM stop cleanly with exit 0; bad input exits 2 with one line.

Before the first message the player waits (by default) for the subscriptions that are already in
the graph on the played topics to match its new publishers: a sample published before a
volatile subscription has matched never reaches it. The player's view of the graph is built by
discovery, which needs up to one participant announcement period (Fast DDS: 3 s) to find a
participant that missed the player's initial announcements, so the wait lasts at least
``--discovery-time`` (default :data:`DISCOVERY_TIME`, counted from the player's start) and
ends when every subscription found on a played topic with a matching type and compatible QoS
is matched, at most ``--match-timeout`` seconds (default :data:`MATCH_TIMEOUT`) after the
start; on a timeout the unmatched topics are named in a warning and playback starts anyway.
``--match-timeout 0`` starts at once. ``--wait-for-subscribers`` (wait, without a bound, until
every played topic has a subscriber: for subscribers that do not exist yet) comes first.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

from exo_bag.errors import BagError
from exo_bag.interfaces import message_class
from exo_bag.qos_yaml import qos_from_yaml
from exo_bag.reader import open_bag
from exo_graph.contract import CLOCK_TOPIC
from exo_graph.runtime import (check_exposure, DdsProfileError, init_rclpy,
                               quiet_when_stdout_closed)
from exo_graph.throttle import Throttle

#: Publisher queue depth used for playback (recorded offers carry no usable depth).
PLAY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
#: ``--clock`` without a value: rosbag2's default clock rate, Hz.
DEFAULT_CLOCK_HZ = 40.0
#: How long the end of playback waits for reliable subscribers to acknowledge, seconds.
ACK_TIMEOUT = 5.0
#: Longest sleep between checks for a stop request, seconds.
MAX_SLEEP = 0.05
#: ``--match-timeout`` default: longest wait for the graph's subscriptions to match, seconds.
MATCH_TIMEOUT = 10.0
#: ``--discovery-time`` default, seconds: Fast DDS's participant announcement period (3 s)
#: plus a margin; within it every running participant has announced itself to the player.
DISCOVERY_TIME = 3.5
#: Unmatched topics named in one log line (the rest are counted).
SHOWN_TOPICS = 6


def _same_compatibility(profiles: List[QoSProfile]) -> bool:
    first = profiles[0]
    return all((p.reliability, p.durability, p.deadline.nanoseconds, p.liveliness,
                p.liveliness_lease_duration.nanoseconds)
               == (first.reliability, first.durability, first.deadline.nanoseconds,
                   first.liveliness, first.liveliness_lease_duration.nanoseconds)
               for p in profiles[1:])


def playback_qos(profiles: Sequence[QoSProfile]) -> QoSProfile:
    """
    Return the publisher QoS for a topic recorded with ``profiles`` (rosbag2's adaptation).

    If all recorded publishers offered the same compatibility-relevant policies, those are
    used (unknown or system-default values replaced by :data:`PLAY_QOS`'s); else
    :data:`PLAY_QOS`. History is always keep-last with :data:`PLAY_QOS`'s depth.
    """
    profiles = list(profiles)
    reliability, durability = PLAY_QOS.reliability, PLAY_QOS.durability
    extra = {}
    if profiles and _same_compatibility(profiles):
        first = profiles[0]
        if first.reliability in (ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT):
            reliability = first.reliability
        if first.durability in (DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL):
            durability = first.durability
        for field in ('deadline', 'lifespan'):
            value = getattr(first, field)
            if 0 < value.nanoseconds < 2 ** 63 - 1:
                extra[field] = Duration(nanoseconds=value.nanoseconds)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=PLAY_QOS.depth,
                      reliability=reliability, durability=durability,
                      liveliness=LivelinessPolicy.AUTOMATIC, **extra)


def _finite_ns(duration) -> Optional[int]:
    """Nanoseconds of a QoS duration; None for unset (0) or infinite."""
    ns = int(duration.nanoseconds)
    return ns if 0 < ns < 2 ** 63 - 1 else None


def qos_compatible(offered: QoSProfile, requested: QoSProfile) -> bool:
    """
    Tell whether a publisher offering ``offered`` matches a subscription requesting ``requested``.

    DDS's request-versus-offer rules for reliability, durability, deadline and liveliness;
    unset (0) and infinite durations both mean "none" (the graph reports infinite, a profile
    made in rclpy leaves them 0, which ``rclpy.qos.qos_check_compatible`` takes for a
    mismatch).
    """
    if (requested.reliability == ReliabilityPolicy.RELIABLE
            and offered.reliability == ReliabilityPolicy.BEST_EFFORT):
        return False
    if (requested.durability == DurabilityPolicy.TRANSIENT_LOCAL
            and offered.durability == DurabilityPolicy.VOLATILE):
        return False
    for field in ('deadline', 'liveliness_lease_duration'):
        want = _finite_ns(getattr(requested, field))
        have = _finite_ns(getattr(offered, field))
        if want is not None and (have is None or have > want):
            return False
    if (requested.liveliness == LivelinessPolicy.MANUAL_BY_TOPIC
            and offered.liveliness != LivelinessPolicy.MANUAL_BY_TOPIC):
        return False
    return True


def parse_remaps(remaps: Iterable[str]) -> Dict[str, str]:
    """``['OLD:=NEW', ...]`` as a dict; ValueError naming a malformed entry."""
    out = {}
    for item in remaps or ():
        old, sep, new = item.partition(':=')
        if not sep or not old or not new:
            raise ValueError(f'--remap {item!r}: expected OLD:=NEW')
        out[old if old.startswith('/') else '/' + old] = new if new.startswith('/') else '/' + new
    return out


class Playback:
    """The publishing side of a playback (one node, one publisher per played topic)."""

    def __init__(self, node, reader, *, topics=None, remaps=None, clock_hz=None):
        self.node = node
        self.reader = reader
        available = reader.topics
        if topics:
            wanted = [t if t.startswith('/') else '/' + t for t in topics]
            missing = [t for t in wanted if t not in available]
            if missing:
                raise ValueError(f'{reader.path}: no topic {", ".join(missing)} in this bag')
        else:
            wanted = sorted(available)
        if clock_hz is not None:
            wanted = [t for t in wanted if t != CLOCK_TOPIC]
        self.topics = wanted
        self.clock_hz = clock_hz
        remaps = remaps or {}
        self._publishers = {}
        #: (published topic name, type name, publisher) of every publisher of the playback
        self._outputs: List[Tuple[str, str, object]] = []
        for name in wanted:
            info = available[name]
            cls = message_class(info.type)
            qos = playback_qos(qos_from_yaml(info.qos_yaml))
            out = remaps.get(name, name)
            self._publishers[name] = node.create_publisher(cls, out, qos)
            self._outputs.append((out, info.type, self._publishers[name]))
        self._clock_pub = None
        if clock_hz is not None:
            from rosgraph_msgs.msg import Clock
            from exo_graph.qos import CLOCK_QOS
            self._clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
            self._clock_msg = Clock()
            self._outputs.append((CLOCK_TOPIC, 'rosgraph_msgs/msg/Clock', self._clock_pub))
        self.published = 0

    def wait_for_subscribers(self, stop) -> bool:
        """Block until every publisher has a subscriber (or a stop); True if they all have."""
        pubs = list(self._publishers.values())
        while not stop.requested:
            if all(p.get_subscription_count() > 0 for p in pubs):
                return True
            time.sleep(MAX_SLEEP)
        return False

    def match_state(self) -> List[Tuple[str, int, int]]:
        """
        Return ``(topic, matched, expected)`` for every published topic.

        ``expected`` counts the subscriptions the player's view of the graph has on the topic
        with the same type and a QoS compatible with the player's publisher; ``matched`` is the
        publisher's matched subscription count.
        """
        state = []
        for topic, type_name, pub in self._outputs:
            expected = 0
            for info in self.node.get_subscriptions_info_by_topic(topic):
                if info.topic_type != type_name:
                    continue
                if qos_compatible(pub.qos_profile, info.qos_profile):
                    expected += 1
            state.append((topic, pub.get_subscription_count(), expected))
        return state

    def wait_for_matches(self, stop, *, timeout: float, discovery: float, since: float,
                         log) -> bool:
        """
        Wait until the subscriptions already in the graph have matched the publishers.

        Parameters
        ----------
        stop : StopRequest
            Ends the wait (returns False).
        timeout : float
            Longest wait, seconds after ``since``.
        discovery : float
            Shortest wait, seconds after ``since`` (discovery of running participants).
        since : float
            ``time.monotonic()`` at the player's start (when its discovery began).
        log : logger
            The node's logger: what is waited for, the outcome, unmatched topics on timeout.

        Returns
        -------
        bool
            True if everything found matched in time; False on a timeout or a stop.

        """
        deadline = since + timeout
        discovered = since + min(discovery, timeout)
        throttle = Throttle(1.0)
        log.info(f'Waiting for the subscriptions already in the graph on the '
                 f'{len(self._outputs)} played topics to match (discovery {discovery:g} s, '
                 f'at most {timeout:g} s)')
        last = None
        while not stop.requested:
            now = time.monotonic()
            state = self.match_state()
            pending = [s for s in state if s[1] < s[2]]
            if not pending and now >= discovered:
                found = [s for s in state if s[2]]
                subs = sum(s[2] for s in found)
                log.info(f'{subs} subscription(s) on {len(found)} played topic(s) matched '
                         f'after {now - since:.2f} s' if subs else
                         f'No subscription on the played topics after {now - since:.2f} s')
                return True
            if now >= deadline:
                log.warning(f'Match timeout ({timeout:g} s): playing anyway; not matched: '
                            f'{_describe(pending)}')
                return False
            if pending and pending != last:
                line = throttle.text('pending', f'Waiting for {_describe(pending)}')
                if line is not None:
                    log.info(line)
                    last = pending
            time.sleep(MAX_SLEEP)
        return False

    def publish_clock(self, stamp_ns: int) -> None:
        sec, nanosec = divmod(max(int(stamp_ns), 0), 1_000_000_000)
        self._clock_msg.clock.sec = sec
        self._clock_msg.clock.nanosec = nanosec
        self._clock_pub.publish(self._clock_msg)

    def play_once(self, stop, *, rate: float, start_ns: int) -> bool:
        """Publish the bag from ``start_ns`` once; False if stopped early."""
        publishers = self._publishers
        monotonic = time.monotonic
        clock_period = 1.0 / self.clock_hz if self.clock_hz else None
        wall0 = monotonic()
        next_clock = wall0
        scale = 1.0 / (rate * 1e9)
        if clock_period:
            self.publish_clock(start_ns)
            next_clock = wall0 + clock_period
        for message in self.reader.messages(topics=self.topics, start_ns=start_ns):
            due = wall0 + (message.log_time_ns - start_ns) * scale
            while True:
                if stop.requested:
                    return False
                now = monotonic()
                if clock_period and now >= next_clock:
                    self.publish_clock(start_ns + int((now - wall0) * rate * 1e9))
                    next_clock += clock_period
                    if next_clock < now:
                        next_clock = now + clock_period
                if now >= due:
                    break
                wait = due - now
                if clock_period:
                    wait = min(wait, next_clock - now)
                time.sleep(min(wait, MAX_SLEEP))
            publishers[message.topic].publish(message.data)
            self.published += 1
        return True

    def wait_for_acks(self) -> None:
        """Give reliable subscribers time to receive the tail (bounded by ACK_TIMEOUT)."""
        deadline = time.monotonic() + ACK_TIMEOUT
        for pub in self._publishers.values():
            left = deadline - time.monotonic()
            if left <= 0:
                break
            try:
                pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
            except Exception:  # noqa: BLE001 - best effort; not every RMW supports it
                pass


def _describe(pending: Sequence[Tuple[str, int, int]]) -> str:
    """Return ``/a (0 of 1 matched), ...`` for at most :data:`SHOWN_TOPICS` topics."""
    shown = ', '.join(f'{topic} ({matched} of {expected} matched)'
                      for topic, matched, expected in pending[:SHOWN_TOPICS])
    more = len(pending) - SHOWN_TOPICS
    return shown + (f' and {more} more topics' if more > 0 else '')


def add_play_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the player's options to ``parser``.

    This is the one definition of them, used by :func:`main` and by ``ros2 bag play``
    (:mod:`exo_bag.verb`).
    """
    parser.add_argument('bag', metavar='BAG', help='bag folder or .mcap file')
    parser.add_argument('-r', '--rate', type=float, default=1.0, help='playback rate factor')
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='play only these topics')
    parser.add_argument('--start-offset', type=float, default=0.0, metavar='SEC',
                        help='start this many seconds into the bag')
    parser.add_argument('-l', '--loop', action='store_true', help='play the bag over and over')
    parser.add_argument('--clock', type=float, nargs='?', const=DEFAULT_CLOCK_HZ, default=None,
                        metavar='HZ',
                        help='publish /clock from the bag timeline (default 40 Hz); '
                             'a recorded /clock is not played')
    parser.add_argument('--remap', action='append', default=[], metavar='OLD:=NEW',
                        help='publish topic OLD as NEW (repeatable)')
    parser.add_argument('--wait-for-subscribers', action='store_true',
                        help='start only when every played topic has a subscriber')
    parser.add_argument('--match-timeout', type=float, default=MATCH_TIMEOUT, metavar='SEC',
                        help='before the first message, wait up to SEC for the subscriptions '
                             'already in the graph on the played topics to match (default '
                             f'{MATCH_TIMEOUT:g}; 0: start at once)')
    parser.add_argument('--discovery-time', type=float, default=DISCOVERY_TIME, metavar='SEC',
                        help='with --match-timeout, wait at least SEC after the start for '
                             f'running subscribers to be discovered (default {DISCOVERY_TIME:g})')


def run(ns: argparse.Namespace, args: Optional[Sequence[str]] = None, prog: str = 'player') -> int:
    """Play with parsed options; 0 (done or stopped), 2 (bad input)."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    from exo_bag.recorder import StopRequest

    def usage(message: str) -> int:
        print(f'{prog}: {message}', file=sys.stderr)
        return 2

    if not ns.rate > 0:
        return usage(f'--rate {ns.rate}: must be positive')
    if ns.start_offset < 0:
        return usage(f'--start-offset {ns.start_offset}: must not be negative')
    if ns.clock is not None and not ns.clock > 0:
        return usage(f'--clock {ns.clock}: must be positive')
    if not ns.match_timeout >= 0:
        return usage(f'--match-timeout {ns.match_timeout}: must not be negative')
    if not ns.discovery_time >= 0:
        return usage(f'--discovery-time {ns.discovery_time}: must not be negative')
    try:
        remaps = parse_remaps(ns.remap)
        reader = open_bag(ns.bag)
    except (BagError, ValueError) as err:
        return usage(str(err))
    missing = [t for t in (ns.topics or [])
               if (t if t.startswith('/') else '/' + t) not in reader.topics]
    if missing:  # refused before any DDS traffic
        reader.close()
        return usage(f'{reader.path}: no topic {", ".join(missing)} in this bag')
    stop = StopRequest()
    stop.install()
    node = None
    try:
        try:
            init_rclpy(args=[prog] + list(args or []),
                       signal_handler_options=SignalHandlerOptions.NO)
        except DdsProfileError as err:
            reader.close()
            return usage(str(err))
        started = time.monotonic()  # the player's participant exists: discovery has begun
        node = rclpy.create_node('player')
        try:
            check_exposure(node)
        except DdsProfileError as err:
            return usage(str(err))
        try:
            playback = Playback(node, reader, topics=ns.topics, remaps=remaps,
                                clock_hz=ns.clock)
        except (BagError, ValueError) as err:
            return usage(str(err))
        log = node.get_logger()
        log.info(f'Playing {reader.path}: {len(playback.topics)} topics, '
                 f'{reader.message_count} messages, rate {ns.rate:g}')
        if ns.wait_for_subscribers and not playback.wait_for_subscribers(stop):
            return 0
        if ns.match_timeout > 0:
            playback.wait_for_matches(stop, timeout=ns.match_timeout,
                                      discovery=ns.discovery_time, since=started, log=log)
            if stop.requested:
                log.info('Published 0 messages (stopped)')
                return 0
        start_ns = reader.start_ns + int(ns.start_offset * 1e9)
        while playback.play_once(stop, rate=ns.rate, start_ns=start_ns) and ns.loop:
            pass
        if not stop.requested:
            playback.wait_for_acks()
        log.info(f'Published {playback.published} messages'
                 + (' (stopped)' if stop.requested else ''))
        return 0
    except BagError as err:  # a chunk found damaged while playing
        return usage(str(err))
    except KeyboardInterrupt:
        return 0
    finally:
        stop.restore()
        reader.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


@quiet_when_stdout_closed
def main(args: Optional[Sequence[str]] = None) -> int:
    """Entry point ``player`` (also ``python -m exo_bag.player BAG [options]``)."""
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv[1:] if args is None else args)
    parser = argparse.ArgumentParser(prog='player', description='Play a rosbag2 MCAP bag.')
    add_play_arguments(parser)
    return run(parser.parse_args(remove_ros_args(argv)), argv)


if __name__ == '__main__':
    sys.exit(main())


__all__ = ['Playback', 'add_play_arguments', 'main', 'parse_remaps', 'playback_qos',
           'qos_compatible', 'run', 'PLAY_QOS', 'DEFAULT_CLOCK_HZ', 'DISCOVERY_TIME',
           'MATCH_TIMEOUT']
