"""
The main job: one scenario (default rehab) on the lockstep ROS graph, with a real intention.

``main_job [--controller NAME] [--scenario rehab|paper] [--gains FILE] [--duration 8]
[--intention-at 4] [--out DIR] [--no-record]``

1. starts ``ros2 launch exo_bringup exo.launch.yaml`` (lockstep, ``duration``) with this job's
   own node as an observer the simulator waits for; the observer lets step 0 go only once the
   gait node is matched to its intention publisher (and, with ``--record``, the recorder has
   subscribed to every controller topic, so the bag is whole);
2. shows progress (sim time vs duration, real-time factor);
3. at sim time ``intention-at`` publishes ``fast`` on ``/gait/intention`` (as a user would with
   ``ros2 topic pub --once /gait/intention std_msgs/msg/String "{data: fast}"``);
4. when the launch has ended (exit 0), prints the summary metrics and writes
   ``DIR/metrics.json`` (same keys as the in-process experiment's), computed from every
   ``/<joint>/controller_state``: read from the bag the recorder wrote (the default), or,
   with ``--no-record``, collected by this job's node while the graph runs.

The observer costs the graph nothing it can avoid: no executor wakes for a message (its loop
takes the newest ``/clock`` raw every few milliseconds), and with a bag it subscribes to no
controller topic (the recorder already has them).

Steps 1-3 are reusable (the comparison study, :mod:`exo_bringup.study`, runs them once per
run): :func:`launch_command` builds the launch command line, :func:`run_graph` runs it with the
observer node (progress lines, the intention message, optionally the controller states) and
:func:`switch_time_from_log` reads the gait's scheduled switch time from the launch log.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from datetime import datetime, timezone
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time
from typing import Callable, Dict, List, Optional, Sequence

from exo_graph.runtime import quiet_when_stdout_closed

OBSERVER = 'main_job'
#: Node name of the launch's recorder (``record:=true``).
RECORDER_NODE = 'recorder'
#: Wall seconds between the last needed subscription and releasing step 0.
SETTLE_S = 0.5
#: Sim seconds between two progress lines.
PROGRESS_EVERY_S = 1.0
#: Wall s between two turns of the observer's loop (the intention is published within one turn
#: of the sim time it is due at, and the gait takes it at its next uncovered chunk anyway).
POLL_S = 0.005
_SWITCH_LINE = 'switch to fast mode scheduled at t = '


def _parser():
    p = argparse.ArgumentParser(prog='main_job', description=__doc__.strip().splitlines()[0])
    p.add_argument('--controller', default='mfanftsmc')
    p.add_argument('--scenario', default=None,
                   help='scenario: rehab (default), rehab_device, rehab_spastic or paper (gait, '
                        'drives, device, wearer, gains)')
    p.add_argument('--gains', default=None,
                   help="controller gains YAML (default: the scenario's gains of the law)")
    p.add_argument('--duration', type=float, default=8.0, help='sim seconds (default 8)')
    p.add_argument('--intention-at', type=float, default=4.0,
                   help='sim time of the "fast" intention message (default 4)')
    p.add_argument('--layout', choices=('composed', 'separate'), default='composed')
    p.add_argument('--out', default=None, help='output folder (default runs/main_<UTC time>)')
    p.add_argument('--record', action=argparse.BooleanOptionalAction, default=True,
                   help='record every topic to an MCAP bag in DIR/bag (default; --no-record: off)')
    return p


def _stderr(prefix: str) -> Callable[[str], None]:
    def say(text: str) -> None:
        print(f'{prefix}: {text}', file=sys.stderr, flush=True)
    return say


def launch_command(*, controller: str, duration: float, layout: str = 'composed',
                   observer: str = OBSERVER, bag: Optional[os.PathLike] = None,
                   scenario: Optional[str] = None, gains: Optional[os.PathLike] = None,
                   extra: Sequence[str] = ()) -> List[str]:
    """
    Return the ``ros2 launch exo_bringup exo.launch.yaml ...`` command of one lockstep run.

    Parameters
    ----------
    controller : str
        Control law (launch argument ``controller``).
    duration : float
        Sim seconds (``duration``; the graph shuts down at the end).
    layout : str
        ``composed`` or ``separate``.
    observer : str
        Node name the simulator's step 0 waits for (``wait_for``): :func:`run_graph`'s node.
    bag : path, optional
        Record every topic into this bag folder (``record:=true bag:=...``).
    scenario : str, optional
        ``scenario:=`` (default: the launch's, rehab).
    gains : path, optional
        ``gains_file:=`` (default: the scenario's gains of the law).
    extra : sequence of str
        More ``name:=value`` launch arguments (e.g. ``body_mass:=52.5``).

    """
    cmd = ['ros2', 'launch', 'exo_bringup', 'exo.launch.yaml', f'duration:={duration}',
           f'controller:={controller}', f'layout:={layout}', 'mode:=lockstep',
           f'wait_for:={observer}']
    if scenario:
        cmd.append(f'scenario:={scenario}')
    if gains:
        cmd.append(f'gains_file:={gains}')
    if bag is not None:
        cmd += ['record:=true', f'bag:={bag}']
    return cmd + list(extra)


@dataclass
class GraphRun:
    """
    What :func:`run_graph` observed.

    Attributes
    ----------
    code : int
        The launch's exit code.
    wall_s : float
        Wall seconds from the first ``/clock`` to the launch's end (nan without a clock).
    rows : dict
        Joint -> list of ``controller_state`` tuples (empty lists unless collected).
    intention_sent_at : float or None
        Sim time (s) of the last ``/clock`` seen when ``fast`` was published; None if not.
    log_path : pathlib.Path
        The launch's output.
    switch_time : float or None
        Ts (sim s): ``switch_time`` of the newest ``exo_msgs/msg/GaitMode`` on ``/gait/mode``
        with a switch scheduled; None if none was seen.

    """

    code: int
    wall_s: float
    rows: Dict[str, list] = field(default_factory=dict)
    intention_sent_at: Optional[float] = None
    log_path: Optional[Path] = None
    switch_time: Optional[float] = None


def recorded_topics() -> List[str]:
    """
    Return the topics a bag needs for the report.

    Every joint's controller_state and effort_command, ``/clock`` and ``/gait/mode``
    (``/joint_states`` the simulator waits for itself).
    """
    from exo_description.model import ACTUATED_JOINTS
    from exo_graph import contract
    topics = [contract.CLOCK_TOPIC, contract.MODE_TOPIC]
    for j in ACTUATED_JOINTS:
        topics += [contract.controller_state_topic(j), contract.effort_command_topic(j)]
    return topics


def run_graph(cmd: Sequence[str], *, duration: float, intention_at: Optional[float],
              log_path: os.PathLike, observer: str = OBSERVER, collect: bool = True,
              recorder: Optional[str] = None,
              say: Optional[Callable[[str], None]] = None) -> GraphRun:
    """
    Run one lockstep launch with an observer node; publish the intention; show progress.

    rclpy must be initialised by the caller (the default context); the observer node is
    created and destroyed here. Blocks until the launch has exited.

    Parameters
    ----------
    cmd : sequence of str
        The launch command (:func:`launch_command` with ``observer``).
    duration : float
        Sim seconds of the run (for the progress lines and the drain of the states).
    intention_at : float or None
        Sim time at which ``fast`` is published on ``/gait/intention``; None: never. Step 0
        waits until the intention publisher is matched (gait node, and recorder).
    log_path : path
        File receiving the launch's output.
    observer : str
        The observer node's name (the launch's ``wait_for``).
    collect : bool
        Keep every ``/<joint>/controller_state`` row (:attr:`GraphRun.rows`).
    recorder : str, optional
        Name of the launch's recorder node: the simulator's step 0 is then held (this node
        subscribes to ``/joint_states``, which the simulator waits for, only then) until the
        recorder has subscribed to every topic of :func:`recorded_topics` (it discovers topics
        periodically; without this the first steps of late topics are not in the bag).
    say : callable, optional
        Receives the progress lines (default: stderr with the prefix ``main_job``).

    Raises
    ------
    KeyboardInterrupt
        After forwarding SIGINT to the launch and waiting for it (30 s).

    """
    say = say or _stderr('main_job')
    watcher = _Observer(observer, collect=collect, intention_at=intention_at,
                        recorder=recorder)
    log_path = Path(log_path)
    try:
        with open(log_path, 'w') as log:
            launch = subprocess.Popen(list(cmd), stdout=log, stderr=subprocess.STDOUT)
        try:
            code = watcher.follow(launch, duration, say)
        except KeyboardInterrupt:
            launch.send_signal(signal.SIGINT)
            launch.wait(30)
            raise
        wall = watcher.wall_s()
        if collect:
            watcher.drain(int(round(duration * 1000)))
    finally:
        watcher.close()
    return GraphRun(code=code, wall_s=wall, rows=watcher.rows,
                    intention_sent_at=watcher.sent_at, log_path=log_path,
                    switch_time=watcher.switch_time)


class _Observer:
    """
    :func:`run_graph`'s node: holds step 0, sends the intention, shows progress, collects.

    Step 0 is held (the simulator's ``wait_for`` needs this node's ``/joint_states``
    subscription) until the intention can be delivered (``/gait/intention`` is volatile: the
    gait node, and the recorder, must be matched before it is published), the recorder has
    subscribed to the topics the report needs and, when collecting, each of this node's
    controller-state readers has matched its controller's writer. (A reader shown in the graph
    is not yet matched: once, under load, one of the ten matched only after the controllers
    had gone, and the run had none of that joint's states.)

    No executor spins the node: :meth:`follow` takes the newest ``/clock`` (raw, keep last 1)
    and, when collecting, the queued controller states (raw, decoded here) every
    :data:`POLL_S`. An executor woken by every ``/clock`` sample, and the ten controller
    topics deserialized into Python messages, had cost the graph about half its speed.
    """

    def __init__(self, name: str, *, collect: bool, intention_at: Optional[float],
                 recorder: Optional[str]):
        import rclpy
        from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,
                               ReliabilityPolicy)
        from rosgraph_msgs.msg import Clock
        from exo_msgs.msg import ControllerState, GaitMode
        from std_msgs.msg import String

        from exo_description.model import ACTUATED_JOINTS
        from exo_graph import contract
        from exo_graph import qos as graph_qos

        keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                              reliability=ReliabilityPolicy.RELIABLE,
                              durability=DurabilityPolicy.TRANSIENT_LOCAL)
        latest = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node = rclpy.create_node(name, start_parameter_services=False)
        from exo_graph.runtime import check_exposure
        try:
            check_exposure(self.node)
        except Exception:
            self.node.destroy_node()
            raise
        self.rows = {j: [] for j in ACTUATED_JOINTS}
        self.now = 0.0
        self._states = []
        if collect:
            self._states = [(j, self.node.create_subscription(
                ControllerState, contract.controller_state_topic(j), _never, keep_all,
                raw=True)) for j in ACTUATED_JOINTS]
        self._clock = self.node.create_subscription(Clock, contract.CLOCK_TOPIC, _never,
                                                    latest, raw=True)
        #: Ts (sim s) from /gait/mode's GaitMode.switch_time, once the gait has scheduled it
        self.switch_time: Optional[float] = None
        self._mode = self.node.create_subscription(GaitMode, contract.MODE_TOPIC, _never,
                                                   graph_qos.MODE_QOS)
        self._string = String
        self.intention = self.node.create_publisher(String, contract.INTENTION_TOPIC,
                                                    graph_qos.INTENTION_QOS)
        self.intention_at = intention_at
        self.recorder = recorder
        self.needed = recorded_topics() if recorder else []
        self.readers = (1 + (1 if recorder else 0)) if intention_at is not None else 0
        self.held = bool(self.needed or self.readers or self._states)
        self.sent_at: Optional[float] = None
        self._start_sub = None
        self.wall0: Optional[float] = None
        self.wall_end: Optional[float] = None
        if not self.held:
            self._release_start()

    def _take(self) -> None:
        """Take the newest /clock and (collecting) every queued controller state."""
        import math
        from exo_graph.codecs import decode_clock, decode_controller_state
        with self._mode.handle:
            while True:
                got = self._mode.handle.take_message(self._mode.msg_type, False)
                if got is None:
                    break
                if math.isfinite(got[0].switch_time):
                    self.switch_time = float(got[0].switch_time)
        item = _take_last(self._clock)
        if item is not None:
            try:
                self.now = decode_clock(item) / 1e9
            except ValueError:
                pass  # not a clock: the time stays
        for joint, sub in self._states:
            rows = self.rows[joint]
            with sub.handle:
                while True:
                    got = sub.handle.take_message(sub.msg_type, True)
                    if got is None:
                        break
                    rows.append(decode_controller_state(got[0]).values)

    def _ready_to_start(self) -> bool:
        node = self.node
        return self.intention.get_subscription_count() >= self.readers and all(
            sub.get_publisher_count() >= 1 for _, sub in self._states) and all(
            any(i.node_name == self.recorder for i in node.get_subscriptions_info_by_topic(t))
            for t in self.needed)

    def _release_start(self) -> None:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from exo_graph import contract
        # only for the simulator's wait_for (discovery): raw, never taken; one sample kept;
        # destroyed once the run has started (a 1 kHz reader costs the simulator a send a step)
        latest_only = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                 reliability=ReliabilityPolicy.BEST_EFFORT)
        self._start_sub = self.node.create_subscription(
            JointState, contract.JOINT_STATES_TOPIC, _never, latest_only, raw=True)

    def follow(self, launch, duration: float, say: Callable[[str], None]) -> int:
        """Poll until the launch exits: release step 0, send the intention, show progress."""
        ready_since = None
        next_report = PROGRESS_EVERY_S
        code = None
        while code is None:
            time.sleep(POLL_S)
            self._take()
            code = launch.poll()
            if self.held:
                if ready_since is None and self._ready_to_start():
                    ready_since = time.monotonic()
                if ready_since is not None and time.monotonic() - ready_since >= SETTLE_S:
                    self.held = False
                    who = 'the gait node' + (f' and the {self.recorder}'
                                             if self.recorder else '')
                    say(f'{who} subscribed: the simulation may start')
                    self._release_start()
            t = self.now
            if t > 0 and self.wall0 is None:
                self.wall0 = time.monotonic()
                if self._start_sub is not None:  # step 0 has gone: the simulator needs it no more
                    self.node.destroy_subscription(self._start_sub)
                    self._start_sub = None
            if self.sent_at is None and self.intention_at is not None and t >= self.intention_at:
                self.intention.publish(self._string(data='fast'))
                self.sent_at = t
                say(f'published intention "fast" at sim t = {t:.3f} s')
            if self.wall0 is not None and t >= next_report:
                rtf = t / max(time.monotonic() - self.wall0, 1e-9)
                say(f'sim {t:5.2f} / {duration:.2f} s, real-time factor {rtf:.2f}')
                next_report += PROGRESS_EVERY_S
        self.wall_end = time.monotonic()
        return code

    def wall_s(self) -> float:
        """Wall seconds from the first ``/clock`` to the launch's end (nan without a clock)."""
        if self.wall0 is None or self.wall_end is None:
            return float('nan')
        return self.wall_end - self.wall0

    def drain(self, steps: int, timeout_s: float = 5.0) -> None:
        """Take what is still queued until every joint has ``steps`` rows (or the timeout)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and min(len(r) for r in self.rows.values()) < steps:
            self._take()
            time.sleep(POLL_S)

    def close(self) -> None:
        self.node.destroy_node()


def _never(_msg) -> None:  # pragma: no cover - no executor spins the observer
    """Stand in as the callback of the observer's subscriptions (its loop takes them)."""


def _take_last(sub):
    """Return the newest raw message queued on ``sub`` (None if none); drop the older."""
    last = None
    with sub.handle:
        while True:
            got = sub.handle.take_message(sub.msg_type, True)
            if got is None:
                return last
            last = got[0]


def switch_time_from_log(log_path: os.PathLike) -> Optional[float]:
    """Return the gait node's logged switch time Ts (sim s), or None if the log has none."""
    switch = None
    for line in Path(log_path).read_text().splitlines():
        if _SWITCH_LINE in line:
            switch = float(line.split(_SWITCH_LINE)[1].split()[0])
    return switch


@quiet_when_stdout_closed
def main(args=None) -> int:
    """Entry point of ``main_job``."""
    ns = _parser().parse_args(args)
    if ns.duration <= 0 or ns.intention_at < 0:
        print('main_job: error: --duration must be > 0 and --intention-at >= 0', file=sys.stderr)
        return 2
    from exo_control.gains import GainsError, gains_for, load_gains
    from exo_control.laws import controller_names
    from exo_description.scenario import ScenarioError, load_scenario
    if ns.controller not in controller_names():
        print(f'main_job: error: --controller: unknown law {ns.controller!r} (known: '
              f'{", ".join(controller_names())})', file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(ns.scenario)
        gains_path = Path(ns.gains) if ns.gains else scenario.gains_path(ns.controller)
        table = load_gains(gains_path)
    except (ScenarioError, GainsError) as exc:
        print(f'main_job: error: {"--gains" if ns.gains else "--scenario"}: {exc}',
              file=sys.stderr)
        return 2
    from exo_graph import dds
    from exo_graph.runtime import DdsProfileError, init_rclpy
    error = dds.profile_error()
    if error:
        print(f'main_job: error: {error}', file=sys.stderr)
        return 2
    stamp = datetime.now(timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    out = Path(ns.out or os.path.join('runs', f'main_{stamp}'))
    if out.exists() and any(out.iterdir()):
        print(f'main_job: error: --out: {out} exists and is not empty', file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)

    import numpy as np
    import rclpy

    from exo_control.experiment import summary_table
    from exo_control.laws import FIELDS
    from exo_control.metrics import run_metrics
    from exo_description.model import ACTUATED_JOINTS, ALL_JOINTS
    from exo_graph.contract import TRUE_JOINT_STATES_TOPIC

    cmd = launch_command(controller=ns.controller, duration=ns.duration, layout=ns.layout,
                         bag=out / 'bag' if ns.record else None, scenario=scenario.name,
                         gains=gains_path if ns.gains else None)
    log_path = out / 'launch.log'
    print(f'main_job: {" ".join(cmd)}  (log: {log_path})', file=sys.stderr)
    try:
        init_rclpy()
    except DdsProfileError as exc:
        print(f'main_job: error: {exc}', file=sys.stderr)
        return 2
    try:
        result = run_graph(cmd, duration=ns.duration, intention_at=ns.intention_at,
                           log_path=log_path, collect=not ns.record,
                           recorder=RECORDER_NODE if ns.record else None)
    except KeyboardInterrupt:
        print('main_job: interrupted', file=sys.stderr)
        return 130
    except DdsProfileError as exc:
        print(f'main_job: error: {exc}', file=sys.stderr)
        return 2
    finally:
        rclpy.try_shutdown()
    code, wall, rows = result.code, result.wall_s, result.rows
    if code != 0:
        print(f'main_job: error: the graph exited with code {code} (see {log_path})',
              file=sys.stderr)
        return 1
    run = None
    if ns.record:
        from exo_bringup.report import read_run, ReportError
        try:
            run = read_run(os.fspath(out / 'bag'), 'main_job', quiet=True)
        except ReportError as exc:
            print(f'main_job: error: the bag {out / "bag"}: {exc}', file=sys.stderr)
            return 1
        rows = run.records
    n = min(len(r) for r in rows.values())
    what = 'recorded' if ns.record else 'received'
    if n < int(round(ns.duration * 1000)):
        print(f'main_job: error: {what} {n} controller states per joint, expected '
              f'{int(round(ns.duration * 1000))}', file=sys.stderr)
        return 1
    records = {j: np.array(r[:n]) for j, r in rows.items()}
    tau_max = {j: gains_for(ns.controller, j, table).tau_max for j in ACTUATED_JOINTS}
    true_q = errors_of = None
    if run is not None and run.truth_topic == TRUE_JOINT_STATES_TOPIC:
        true_q = {j: run.true_q[:n, ALL_JOINTS.index(j)] for j in records}
        errors_of = 'the true state (/sim/true_joint_states)'
    elif run is None and (scenario.device_path is not None):
        errors_of = "the controllers' readings (not recorded: the true state is in the bag)"
    true_qdot = None
    if run is not None and run.true_qdot is not None:
        true_qdot = {j: run.true_qdot[:n, ALL_JOINTS.index(j)] for j in records}
    elif run is None and scenario.device_path is None:   # the controllers read the truth
        true_qdot = {j: r[:, FIELDS.index('qdot')] for j, r in records.items()}
    # a live gain change (ros2 param set) is in the bag: the TDE error takes it from its step
    retunes = controllers = None
    if run is not None:
        from exo_bringup.report import run_retunes
        notes: list = []
        retunes = run_retunes(run, notes)
        for note in notes:  # the gains of a change cannot be rebuilt: no TDE error, said so
            print(f'main_job: warning: {note}', file=sys.stderr)
    if true_qdot is not None and (run is None or retunes is not None):
        from exo_control.experiment import build_controllers
        controllers = build_controllers(ns.controller, gains_path=gains_path)
    body = run_metrics(records, 1e-3, field_names=FIELDS, tau_max=tau_max, true_q=true_q,
                       true_qdot=true_qdot, controllers=controllers, retunes=retunes)
    # Ts from /gait/mode (GaitMode.switch_time); the gait's log line only if none was seen
    switch = result.switch_time if result.switch_time is not None else \
        switch_time_from_log(log_path)
    metrics = {'controller': ns.controller, 'scenario': scenario.name,
               'gains_file': os.fspath(gains_path), 'duration_s': ns.duration,
               'switch_at_s': switch,
               'steps': n, 'dt_s': 1e-3, 'joints': body['joints'], 'feet': body['feet'],
               'wall_s': wall, 'rtf': ns.duration / wall, 'source': 'ros2 graph (lockstep)',
               'errors_of': errors_of or 'the true state'}
    (out / 'metrics.json').write_text(json.dumps(metrics, indent=2) + '\n')
    print(summary_table(metrics))
    print(f'switch time Ts = {switch} s (intention published at sim t >= {ns.intention_at} s); '
          f'metrics: {out / "metrics.json"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
