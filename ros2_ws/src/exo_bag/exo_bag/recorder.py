"""
The graph's bag recorder: every topic (or a list), raw CDR bytes into a rosbag2 MCAP bag.

``ros2 run exo_bag recorder [-a | TOPIC ...] [-o DIR] [--overwrite]
[--compression-format {zstd,lz4,none}] [--use-sim-time] [--fail-on-loss]
[--on-record-error {stop,continue}]``
(``ros2 bag record`` runs the same code: :mod:`exo_bag.verb` builds its options with
:func:`add_record_arguments` and calls :func:`run`).

* Subscribes raw (no deserialization) to each selected topic as soon as it has a publisher;
  a periodic graph poll picks up topics that appear later. The subscription QoS follows
  rosbag2's rule: reliable / transient-local only if every publisher offers it; the queue is
  deep (:data:`RECORD_QOS`, deeper than any history the graph keeps) so bursts of the 1 kHz
  graph do not overflow it, and a transient-local subscription made late (the recorder slow
  to start or to discover a topic) receives the publishers' whole history (the graph's
  per-step topics keep 1 s of it).
* Each message is written unchanged through :class:`exo_bag.writer.BagWriter`; log time =
  receive time on the node clock (sim time when ``use_sim_time`` is true, else the DDS receive
  stamp), publish time = the source timestamp, sequence = the publication sequence number.
* Lost messages: gaps in the publication sequence numbers, per topic and per publisher (told
  apart by their sequence streams). On close a per-topic table (count, lost) is logged; with
  ``fail_on_loss`` the exit code is 1 if anything was lost.
* No executor wakes for a message: the recorder's loop takes what is queued on every
  subscription every :data:`BATCH_S` (raw, into the deep queues DDS keeps), which is what lets a
  Python process keep up with tens of kHz of small messages. In sim time (``use_sim_time``) a
  message's log time is the newest ``/clock`` stamp the recorder has taken (``/clock`` is taken
  first in every batch). The graph poll, the flushes and the node's services run on the same
  loop.
* SIGINT/SIGTERM: the queues are drained, the bag is closed (summary + ``metadata.yaml``),
  exit 0. After SIGKILL, :func:`exo_bag.recovery.recover` gets everything up to the last chunk
  written (chunks are written when full and at least every ``flush_period`` seconds).
* A write error (disk full, I/O error) is logged as one error line naming the file and the
  reason; the bag is closed at once with what was written (the writer cuts the file back to
  its last complete chunk and adds the summary if there is room: ``ros2 bag info`` reads it;
  if not, ``ros2 bag recover`` gets every complete chunk; the line says which). Then, by
  ``on_record_error``: ``stop`` (default) ends the process with exit code 1;
  ``continue`` keeps the node running without recording (messages are taken and dropped, with
  a throttled warning) and exits 1 when stopped, since the bag is incomplete.
* ``mode:=realtime`` (the launch passes its ``mode``): the recorder shares the machine with a
  1 kHz realtime loop and must never delay it, nor lose what it cannot take at once. Both its
  thread that takes, writes and compresses (``rt_priority``) and its Fast DDS shared-memory
  receive threads (``rt_receive_priority``) run at SCHED_FIFO 1: below every thread of the
  loop, so the loop preempts them whenever it has work, and above every ordinary thread, so
  they run in the loop's gaps whatever else the machine does. What the receive threads take
  waits in the deep queues (:data:`RECORD_QOS`: 5 s of the 1 kHz topics) for the writing
  thread. Measured on the AMD EPYC machine (8 s recorded runs): receive threads at the default
  scheduler let the transport's queue overflow behind ordinary threads (best-effort samples
  are never sent again); a writing thread at SCHED_IDLE held the reader's queue lock while it
  waited for an idle CPU, the receive thread waited on that lock and the loop's writers on the
  receive thread's shared-memory port: the simulator's SCHED_FIFO 90 thread then started steps
  10-40 ms late in 1 run of 5; receive threads above the loop (SCHED_FIFO 95) took half a core
  from it.
* Exit codes: 0; 1 (a write error, or messages lost with ``fail_on_loss``); 2 (usage error or
  a refused output, before anything is recorded).

Parameters: ``output`` (bag folder; default ``runs/<UTC time>`` under the working directory),
``topics`` (string array; empty = all), ``compression``, ``overwrite``, ``use_sim_time``,
``fail_on_loss``, ``on_record_error`` (``stop`` | ``continue``), ``discovery_period`` (s),
``flush_period`` (s), ``custom_data``, ``mode`` (``lockstep`` | ``realtime``), ``rt_priority``
and ``rt_receive_priority`` (realtime: SCHED_FIFO priorities, default 1 and 1; 0: the default
scheduler). Command-line flags override the parameters.
"""

from __future__ import annotations

import argparse
import datetime
import os
import signal
import sys
import threading
import time
from typing import Dict, List, Optional, Sequence

from rclpy import logging as rclpy_logging
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from exo_bag.errors import BagError, BagWriteError
from exo_bag.interfaces import message_class
from exo_bag.qos_yaml import qos_profiles_yaml
from exo_bag.records import COMPRESSIONS
from exo_bag.writer import BagWriter, check_output
from exo_graph import realtime
from exo_graph.codecs import decode_clock
from exo_graph.contract import STEPPING_MODES
from exo_graph.runtime import (check_exposure, DdsProfileError, declare_realtime, init_rclpy,
                               log_outcome, quiet_when_stdout_closed)
from exo_graph.throttle import Throttle

#: Subscription template: deep keep-last queue; reliability/durability adapted to the offers.
RECORD_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: At most this many queued messages are taken per topic and batch before other work gets a
#: turn.
DRAIN_LIMIT = 2000
#: Wall s between two batches (every subscription's queue taken): a batch of the 1 kHz graph's
#: messages (22 per step) instead of one executor wake-up per message; far below what the
#: 5000-deep queues hold.
BATCH_S = 0.002
#: Realtime mode: the SCHED_FIFO priority of the writing thread and of the DDS receive threads
#: (below every thread of the loop; see the module docstring).
REALTIME_PRIORITY = 1
#: Wall s between two turns of the executor (the node's parameter services); the graph poll and
#: the flushes keep their own periods.
SERVICE_PERIOD_S = 0.1
DEFAULT_DISCOVERY_PERIOD = 0.1
DEFAULT_FLUSH_PERIOD = 1.0
#: The topic whose stamps are the recorder's sim time.
CLOCK_TOPIC = '/clock'
#: QoS of the time-only /clock subscription: the newest time is all that matters.
CLOCK_TIME_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
#: Sequence numbers the RMW uses for "not supported".
_NO_SEQUENCE = (0, 2 ** 64 - 1)
#: What a write error does (parameter ``on_record_error``): the first is the default.
ON_RECORD_ERROR = ('stop', 'continue')
#: Exit code after a write error (both ``on_record_error`` modes: the bag is incomplete).
EXIT_WRITE_ERROR = 1
#: Seconds between two "not recording" warnings with ``on_record_error`` continue.
DROP_WARNING_PERIOD = 10.0


def default_output(now: Optional[datetime.datetime] = None) -> str:
    """``runs/<UTC timestamp>`` under the working directory."""
    now = now or datetime.datetime.now(datetime.timezone.utc)
    return os.path.join('runs', now.strftime('%Y%m%dT%H%M%SZ'))


def adapt_qos(profiles) -> QoSProfile:
    """
    Return the subscription QoS for a topic offered with ``profiles`` (rosbag2's adaptation).

    Reliable if every publisher is reliable, transient-local if every publisher is; the
    queue depth is the larger of :data:`RECORD_QOS` and the deepest offer.
    """
    profiles = list(profiles)
    reliable = bool(profiles) and all(
        p.reliability == ReliabilityPolicy.RELIABLE for p in profiles)
    latched = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles)
    depth = max([RECORD_QOS.depth] + [int(p.depth) for p in profiles])
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


class LossCounter:
    """
    Counts gaps in publication sequence numbers on one topic.

    Several publishers interleave their own sequences: a number continues the stream whose
    last number is the largest one below it; a number below every stream starts a new stream
    (a new publisher). The first number of a stream is never a loss (messages published before
    the recorder matched were not offered to it).
    """

    __slots__ = ('streams', 'lost', 'unsupported')

    def __init__(self):
        self.streams: List[int] = []
        self.lost = 0
        self.unsupported = False

    def add(self, seq: int) -> None:
        streams = self.streams
        if streams and seq == streams[-1] + 1:
            streams[-1] = seq
            return
        if seq in _NO_SEQUENCE:
            self.unsupported = True
            return
        best = -1
        for i, last in enumerate(streams):
            if last < seq and (best < 0 or last > streams[best]):
                best = i
        if best < 0:
            streams.append(seq)
            return
        self.lost += seq - streams[best] - 1
        del streams[best]
        streams.append(seq)


def _never(_data) -> None:  # pragma: no cover - the loop takes this queue itself
    """Stand in as the callback of the time-only /clock subscription."""


class Recorder(Node):
    """Records topics into a bag; see the module docstring."""

    def __init__(self, *, parameter_overrides=None):
        super().__init__('recorder', parameter_overrides=parameter_overrides or [])
        check_exposure(self)  # before the bag exists: DdsProfileError, exit 2
        self.declare_parameter('output', '')
        self.declare_parameter('topics', Parameter.Type.STRING_ARRAY)
        self.declare_parameter('compression', 'zstd')
        self.declare_parameter('overwrite', False)
        self.declare_parameter('fail_on_loss', False)
        self.declare_parameter('discovery_period', DEFAULT_DISCOVERY_PERIOD)
        self.declare_parameter('flush_period', DEFAULT_FLUSH_PERIOD)
        self.declare_parameter('custom_data', Parameter.Type.STRING_ARRAY)
        self.declare_parameter('on_record_error', ON_RECORD_ERROR[0])
        self.declare_parameter('mode', 'lockstep')
        #: the graph's stepping mode: realtime changes the recorder's scheduling (module doc)
        self.mode = str(self.get_parameter('mode').value)
        if self.mode not in STEPPING_MODES:
            raise ValueError(f'parameter mode: {self.mode!r} is not one of '
                             f'{", ".join(STEPPING_MODES)}')
        #: realtime: SCHED_FIFO priorities of the writing thread and the DDS receive threads
        self.rt = declare_realtime(self, priority=REALTIME_PRIORITY, cpus=None,
                                   what='the writing thread',
                                   receive_priority=REALTIME_PRIORITY)
        output = self.get_parameter('output').value or default_output()
        try:
            topics = list(self.get_parameter('topics').value or [])
        except ParameterUninitializedException:  # declared without a value: all topics
            topics = []
        compression = str(self.get_parameter('compression').value or 'none').lower()
        if compression not in COMPRESSIONS:
            raise ValueError(f'compression {compression!r}: choose zstd, lz4 or none')
        self.fail_on_loss = bool(self.get_parameter('fail_on_loss').value)
        self.on_record_error = str(self.get_parameter('on_record_error').value).strip().lower()
        if self.on_record_error not in ON_RECORD_ERROR:
            raise ValueError(f'parameter on_record_error: {self.on_record_error!r} is not one of '
                             f'{", ".join(ON_RECORD_ERROR)}')
        self._wanted = {t if t.startswith('/') else '/' + t for t in topics} or None
        self._sim_time = bool(self.get_parameter('use_sim_time').value)
        self.output = output
        try:
            custom = list(self.get_parameter('custom_data').value or [])
        except ParameterUninitializedException:
            custom = []
        custom_data = {}
        for item in custom:
            key, sep, value = str(item).partition('=')
            if not sep or not key.strip():
                raise ValueError(f'parameter custom_data: {item!r} is not KEY=VALUE')
            custom_data[key.strip()] = value.strip()
        self._writer = BagWriter(output, compression=compression,
                                 overwrite=bool(self.get_parameter('overwrite').value))
        for key, value in custom_data.items():  # the bag's rosbag2 custom_data (e.g. scenario)
            self._writer.set_custom_data(key, value)
        self._subs: Dict[str, object] = {}
        self._losses: Dict[str, LossCounter] = {}
        self._skipped: Dict[str, str] = {}
        self._closed = False
        #: The write error (one line) once writing failed; None while recording.
        self.write_error: Optional[str] = None
        #: True when the process should end (``on_record_error`` stop after a write error).
        self.stop_requested = False
        #: Messages received after a write error (not recorded).
        self.dropped = 0
        self._drop_throttle = Throttle(DROP_WARNING_PERIOD)
        self._write = self._writer.write
        #: sim time (ns): the newest /clock stamp taken (use_sim_time); 0 before the first
        self.sim_now = 0
        #: a /clock subscription for the time only, when /clock itself is not recorded
        self._time_sub = None
        if self._sim_time and not self._selected(CLOCK_TOPIC):
            self._time_sub = self.create_subscription(Clock, CLOCK_TOPIC, _never, CLOCK_TIME_QOS,
                                                      raw=True)
        # graph polling and flushing run on the wall clock (the loop's): sim time only moves
        # once /clock is published, which may wait for the recorder's subscriptions
        self._periods = {'discover': max(float(self.get_parameter('discovery_period').value),
                                         0.01)}
        flush = float(self.get_parameter('flush_period').value)
        if flush > 0:
            self._periods['flush'] = max(flush, 0.05)
        self._due = dict.fromkeys(self._periods, 0.0)
        what = ', '.join(sorted(self._wanted)) if self._wanted else 'all topics'
        self.get_logger().info(f'Recording {what} to {output} '
                               f'({compression}, {"sim" if self._sim_time else "system"} time)')
        self._discover()

    # -- discovery -------------------------------------------------------------------------

    def _selected(self, name: str) -> bool:
        if self._wanted is not None:
            return name in self._wanted
        return not any(part.startswith('_') for part in name.split('/'))  # hidden topics

    def _discover(self) -> None:
        if self._closed or self.write_error is not None:
            return
        for name, types in self.get_topic_names_and_types():
            if name in self._subs or name in self._skipped or not self._selected(name):
                continue
            infos = self.get_publishers_info_by_topic(name)
            if not infos:
                continue  # subscribe once there is an offer to adapt to
            type_name = infos[0].topic_type or types[0]
            try:
                cls = message_class(type_name)
                qos_yaml = qos_profiles_yaml([i.qos_profile for i in infos])
                hashes = [str(i.topic_type_hash) for i in infos]
                type_hash = next((h for h in hashes if h.startswith('RIHS')), '')
                self._writer.add_topic(name, type_name, qos_yaml=qos_yaml, type_hash=type_hash)
            except BagWriteError as err:
                self._write_failed(err)
                return
            except BagError as err:
                self._skipped[name] = str(err)
                self.get_logger().warning(f'Not recording {name}: {err}')
                continue
            losses = self._losses[name] = LossCounter()
            qos = adapt_qos(i.qos_profile for i in infos)
            holder: list = []
            callback = self._make_callback(name, losses, holder)
            sub = self.create_subscription(cls, name, callback, qos, raw=True)
            holder.append(sub)
            self._subs[name] = sub
            self.get_logger().info(
                f"Subscribed to topic '{name}' ({type_name}; {qos.reliability.name.lower()}, "
                f"{qos.durability.name.lower().replace('_', '-')}, depth {qos.depth})")

    def _make_callback(self, topic: str, losses: LossCounter, holder: list):
        write = self._write
        add = losses.add
        sim_time = self._sim_time
        clock = topic == CLOCK_TOPIC

        def take(data, info, sim_now=None):
            if self.write_error is not None:
                self._drop()
                return
            if clock and sim_time:
                self._tick(data)
            if not sim_time:
                log_time = info['received_timestamp']
            else:
                log_time = sim_now if sim_now is not None else self.sim_now
            seq = info['publication_sequence_number'] or 0
            add(seq)
            try:
                write(topic, data, log_time, info['source_timestamp'], seq)
            except BagError as err:
                self._write_failed(err)

        def on_message(data, info):
            # only an executor calls this (the loop takes the queues itself, :meth:`poll`)
            take(data, info)
            self.drain(DRAIN_LIMIT)

        on_message.take = take
        return on_message

    def _tick(self, data) -> None:
        """Advance the recorder's sim time to a raw /clock message's stamp (never back)."""
        try:
            stamp = decode_clock(data)
        except ValueError:
            return  # recorded as it is; it does not move the time
        if stamp > self.sim_now:
            self.sim_now = stamp

    def _flush(self) -> None:
        if not self._closed and self.write_error is None:
            try:
                self._writer.flush()
            except BagError as err:
                self._write_failed(err)

    # -- write errors ----------------------------------------------------------------------

    def _write_failed(self, err: BagError) -> None:
        """
        Handle the first write error: close the bag with what it holds, log one line.

        Then stop (``on_record_error`` stop: :attr:`stop_requested`) or keep running without
        recording (continue).
        """
        if self.write_error is not None:
            return
        self.write_error = str(err)
        try:
            self._writer.close()  # the writer already cut the file back to its last chunk
        except BagError:
            pass
        written = sum(self._writer.message_counts.values())
        if self._writer.summary_written:
            state = f'closed the bag with the {written} messages written before it'
        else:
            state = (f'no room to close the bag: `ros2 bag recover {self.output}` gets the '
                     f'{written} messages written before it')
        if self.on_record_error == 'stop':
            action = f'on_record_error=stop: exiting with code {EXIT_WRITE_ERROR}'
            self.stop_requested = True
        else:
            action = ('on_record_error=continue: no longer recording, the node keeps running '
                      f'(exit code {EXIT_WRITE_ERROR} at the end)')
        self._log().error(f'Recording failed: {err}; {state}; {action}')

    def _drop(self) -> None:
        """Count a message received after a write error (continue: a throttled warning)."""
        self.dropped += 1
        if self.on_record_error != 'continue' or self._closed:
            return
        line = self._drop_throttle.text(
            'dropped', f'Not recording since the write error ({self.output}): '
                       f'messages dropped so far: {self.dropped}')
        if line is not None:
            self._log().warning(line)

    def _log(self):
        """Return the node's logger, or the plain logger once the context is gone."""
        if self.context.ok():
            return self.get_logger()
        return rclpy_logging.get_logger(self.get_logger().name)  # no /rosout any more

    # -- closing ---------------------------------------------------------------------------

    def poll(self, now: float) -> None:
        """
        One turn of the recorder's loop at wall time ``now`` (s, monotonic).

        Take every queued message (:meth:`drain`), then poll the graph and flush when due.
        """
        self.drain(DRAIN_LIMIT)
        for what, period in self._periods.items():
            if now >= self._due[what]:
                self._due[what] = now + period
                (self._discover if what == 'discover' else self._flush)()

    def drain(self, limit: Optional[int] = None) -> None:
        """
        Take what is queued on every topic (at most ``limit`` per topic; None: everything).

        ``/clock`` first (in sim time, the newest stamp taken is the log time of what follows).
        Called by the loop every :data:`BATCH_S`, and at shutdown (DDS may hold acknowledged
        samples). Every topic is asked in every batch: an empty take costs about 2 us, so the
        quiet topics (gain changes, the mode) cost about 1 % of a core, and a topic is never
        taken later than the batch after its message arrived (its log time in sim time).
        """
        subs = sorted(self._subs.items(), key=lambda item: item[0] != CLOCK_TOPIC)
        if self._time_sub is not None:
            self._take_time(limit)
        for name, sub in subs:
            take = sub.callback.take
            try:
                with sub.handle:
                    n = 0
                    while limit is None or n < limit:
                        item = sub.handle.take_message(sub.msg_type, True)
                        if item is None:
                            break
                        take(item[0], item[1])
                        n += 1
            except Exception:  # noqa: BLE001 - handle already invalid at teardown
                continue

    def _take_time(self, limit: Optional[int]) -> None:
        """Take the time-only /clock subscription's queue (use_sim_time, /clock not recorded)."""
        sub = self._time_sub
        try:
            with sub.handle:
                for _ in range(limit or DRAIN_LIMIT):
                    item = sub.handle.take_message(sub.msg_type, True)
                    if item is None:
                        break
                    self._tick(item[0])
        except Exception:  # noqa: BLE001 - handle already invalid at teardown
            return

    def close(self) -> int:
        """Drain, close the bag, log the per-topic table; returns the number of lost messages."""
        if self._closed:
            return self.total_lost
        self.drain()
        try:
            self._writer.close()
        except BagError as err:  # the first write error happened in closing
            self._write_failed(err)
        self._closed = True
        counts = self._writer.message_counts
        log = self._log()
        total = sum(counts.values())
        log.info(f'Recorded {total} messages on {len(counts)} topics to {self.output}')
        width = max([len('topic')] + [len(t) for t in counts])
        log.info(f'{"topic":<{width}}  {"count":>9}  {"lost":>6}')
        for topic in sorted(counts):
            loss = self._losses.get(topic)
            lost = 'n/a' if loss is None or loss.unsupported else str(loss.lost)
            log.info(f'{topic:<{width}}  {counts[topic]:>9}  {lost:>6}')
        if self.total_lost:
            level = log.error if self.fail_on_loss else log.warning
            level(f'{self.total_lost} messages lost (gaps in publication sequence numbers)')
        if self.dropped:
            log.warning(f'{self.dropped} messages received after the write error were not '
                        'recorded')
        return self.total_lost

    @property
    def exit_code(self) -> int:
        """Return the process exit code for what happened (see the module docstring)."""
        if self.write_error is not None:
            return EXIT_WRITE_ERROR
        return 1 if (self.fail_on_loss and self.total_lost) else 0

    @property
    def total_lost(self) -> int:
        return sum(loss.lost for loss in self._losses.values())

    @property
    def message_counts(self) -> Dict[str, int]:
        return self._writer.message_counts


def build_parser(prog: str = 'recorder') -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog,
                                     description='Record topics into a rosbag2 MCAP bag.')
    add_record_arguments(parser)
    return parser


def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the recorder's options to ``parser``.

    This is the one definition of them, used by :func:`build_parser` and by ``ros2 bag record``
    (:mod:`exo_bag.verb`).
    """
    parser.add_argument('topics', nargs='*', metavar='TOPIC', help='topics to record')
    parser.add_argument('-a', '--all', action='store_true', help='record every topic (default)')
    parser.add_argument('-o', '--output', help='bag folder (default runs/<UTC time>)')
    parser.add_argument('--overwrite', action='store_true', default=None,
                        help='replace an existing bag folder')
    parser.add_argument('--compression-format', choices=('zstd', 'lz4', 'none'),
                        help='MCAP chunk compression (default zstd)')
    parser.add_argument('--use-sim-time', action='store_true', default=None,
                        help='stamp messages with /clock time')
    parser.add_argument('--fail-on-loss', action='store_true', default=None,
                        help='exit 1 if a message was lost')
    parser.add_argument('--on-record-error', choices=ON_RECORD_ERROR, default=None,
                        help='after a write error (e.g. disk full), which closes the bag with '
                             'what was written: stop (default: exit 1 at once) or continue '
                             '(keep running without recording; exit 1 at the end)')


def overrides_from_args(ns: argparse.Namespace) -> List[Parameter]:
    """Parameter overrides for the options given on the command line."""
    if ns.all and ns.topics:
        raise ValueError('give either -a or a list of topics, not both')
    out = []
    if ns.topics:
        out.append(Parameter('topics', Parameter.Type.STRING_ARRAY, list(ns.topics)))
    if ns.output:
        out.append(Parameter('output', Parameter.Type.STRING, ns.output))
    if ns.overwrite:
        out.append(Parameter('overwrite', Parameter.Type.BOOL, True))
    if ns.compression_format:
        out.append(Parameter('compression', Parameter.Type.STRING, ns.compression_format))
    if ns.use_sim_time:
        out.append(Parameter('use_sim_time', Parameter.Type.BOOL, True))
    if ns.fail_on_loss:
        out.append(Parameter('fail_on_loss', Parameter.Type.BOOL, True))
    if getattr(ns, 'on_record_error', None):
        out.append(Parameter('on_record_error', Parameter.Type.STRING, ns.on_record_error))
    return out


class StopRequest:
    """
    SIGINT/SIGTERM only set a flag.

    The spin loop stops between callbacks, so no write is cut in half and the context stays valid
    for the final drain, close and report.
    """

    def __init__(self):
        self.requested = False
        self._previous = {}

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for signum in (signal.SIGINT, signal.SIGTERM):
            self._previous[signum] = signal.signal(signum, self._handle)

    def _handle(self, signum, frame) -> None:
        self.requested = True

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()


def run(ns: argparse.Namespace, args: Optional[Sequence[str]] = None,
        prog: str = 'recorder') -> int:
    """
    Run the recorder with parsed options; ``args`` carries ``--ros-args`` (if any).

    Returns the exit code: 0, 1 (a write error; messages lost and ``fail_on_loss``) or 2
    (usage error, refused output).
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    try:
        overrides = overrides_from_args(ns)
        if ns.output:  # refuse before any DDS traffic
            check_output(ns.output, overwrite=bool(ns.overwrite))
    except (BagError, ValueError) as err:
        print(f'{prog}: {err}', file=sys.stderr)
        return 2
    stop = StopRequest()
    stop.install()
    node = None
    try:
        try:
            init_rclpy(args=[prog] + list(args or []),
                       signal_handler_options=SignalHandlerOptions.NO)
        except DdsProfileError as err:
            print(f'{prog}: {err}', file=sys.stderr)
            return 2
        try:
            node = Recorder(parameter_overrides=overrides)
        except (BagError, ValueError, DdsProfileError) as err:
            print(f'{prog}: {err}', file=sys.stderr)
            return 2
        if node.mode == 'realtime':  # this thread; DDS's receive threads exist already
            for setting in realtime.apply(**node.rt):
                log_outcome(node.get_logger(), setting.ok, f'realtime: {setting.text}')
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            services_due = 0.0
            while not stop.requested and not node.stop_requested:
                now = time.monotonic()
                node.poll(now)
                if now >= services_due:  # parameter services (and nothing that takes data)
                    services_due = now + SERVICE_PERIOD_S
                    executor.spin_once(timeout_sec=0.0)
                time.sleep(BATCH_S)  # let the next batch gather (the queues are 5000 deep)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            node.close()
            executor.remove_node(node)
            executor.shutdown()
    except KeyboardInterrupt:
        if node is not None:
            node.close()
    finally:
        stop.restore()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return node.exit_code if node is not None else 0


@quiet_when_stdout_closed
def main(args: Optional[Sequence[str]] = None) -> int:
    """Entry point ``recorder``: parse the options (ROS args pass through) and record."""
    from rclpy.utilities import remove_ros_args
    argv = list(sys.argv[1:] if args is None else args)
    ns = build_parser().parse_args(remove_ros_args(argv))
    return run(ns, argv)


if __name__ == '__main__':
    sys.exit(main())
