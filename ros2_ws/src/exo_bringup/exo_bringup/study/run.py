"""
Running the study: each run a Ray task on a ROS domain of its own, then the report over the bags.

A task sets ``ROS_DOMAIN_ID`` before ``rclpy.init``, so its launch and observer share it; a
cluster's nodes (``--address``) need this workspace installed and sourced and DIR on a shared
file system. Ctrl-C sets a stop flag every task polls: each stops its launch (SIGINT, then
SIGTERM, SIGKILL) and waits for it, and only then is Ray shut down.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import signal
import socket
import sys
import threading
import time
from typing import Dict, List, Mapping, Sequence, Tuple

from exo_bringup.main_job import (launch_command, RECORDER_NODE, run_graph,
                                  switch_time_from_log)
from exo_bringup.study.plan import _wanted, bag_gaps, RUN_FILE, RunSpec, StudyError

__all__ = ['run_task', 'PROG', 'ATTEMPTS']

#: The command's name: the prefix of every line it prints.
PROG = 'study'
OBSERVER = 'study'
#: Attempts per run when a bag comes out incomplete (e.g. a topic recorded too late).
ATTEMPTS = 2
#: Seconds a task waits between two looks at the stop flag.
STOP_POLL_S = 0.5
#: After SIGINT, seconds until a launch still running gets SIGTERM, then SIGKILL.
STOP_TERM_S, STOP_KILL_S = 45.0, 60.0
#: Seconds the driver waits for the running tasks after Ctrl-C.
STOP_WAIT_S = 75.0


def _say(text: str) -> None:
    print(f'{PROG}: {text}', file=sys.stderr, flush=True)


# ----------------------------------------------------------------------------------------------
# One run (a Ray task; also callable in-process)
# ----------------------------------------------------------------------------------------------

class _RunFailed(Exception):
    pass


class _Incomplete(Exception):
    pass


class _Interrupted(Exception):
    pass


def _children(pid: int) -> List[int]:
    """Return the PIDs of the live child processes of ``pid`` (from /proc)."""
    out = []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat', encoding='utf-8', errors='replace') as stream:
                fields = stream.read().rsplit(')', 1)[1].split()
        except (OSError, IndexError):
            continue
        if len(fields) > 1 and fields[0] != 'Z' and int(fields[1]) == pid:
            out.append(int(entry))
    return out


class _Stopper:
    """
    Stop the launch of a task when the driver says so.

    In a task: watches the driver's stop flag; once it is set (or the driver is gone), sends SIGINT
    to this process's children (the launch), SIGTERM after :data:`STOP_TERM_S`, SIGKILL after
    :data:`STOP_KILL_S`, until the task ends.
    """

    def __init__(self, hub) -> None:
        self.stopping = False
        self._hub = hub
        self._done = threading.Event()
        self._thread = None
        if hub is not None:
            self._thread = threading.Thread(target=self._loop, name='study-stop', daemon=True)
            self._thread.start()

    def _flag(self) -> bool:
        import ray
        try:
            return bool(ray.get(self._hub.stopped.remote(), timeout=10))
        except ray.exceptions.GetTimeoutError:
            return False  # a busy machine: look again
        except Exception:  # the driver (the flag's owner) is gone
            return True

    def _loop(self) -> None:
        sent: Dict[int, Tuple[float, int]] = {}  # pid -> (first signal time, signals sent)
        steps = ((0.0, signal.SIGINT), (STOP_TERM_S, signal.SIGTERM),
                 (STOP_KILL_S, signal.SIGKILL))
        while not self._done.wait(STOP_POLL_S):
            if not self.stopping and self._flag():
                self.stopping = True
            if not self.stopping:
                continue
            now = time.monotonic()
            for pid in _children(os.getpid()):
                first, count = sent.get(pid, (now, 0))
                if count < len(steps) and now - first >= steps[count][0]:
                    try:
                        os.kill(pid, steps[count][1])
                    except ProcessLookupError:
                        pass
                    sent[pid] = (first, count + 1)

    def close(self) -> None:
        self._done.set()
        if self._thread is not None:
            self._thread.join(5)


def run_task(payload: Mapping, hub=None) -> dict:
    """
    One run of the study: the graph on its own ROS domain, the bag check, run.json.

    Runs as a Ray task (one CPU); callable in-process too (``hub`` None: progress on stderr,
    no stop flag). It sets ``ROS_DOMAIN_ID`` (for the launch) and initialises rclpy on that
    domain for the observer node (``main_job.run_graph``), once per attempt; a bag that lacks
    steps is run again (:data:`ATTEMPTS` in all).

    Parameters
    ----------
    payload : mapping
        ``label``, ``head`` (progress prefix), ``run_dir``, ``cmd``, ``duration``,
        ``intention_at`` (None: the command schedules the switch itself, ``switch_at:=``),
        ``domain``, ``settings`` (copied into run.json).
    hub : ray actor handle, optional
        The driver's :class:`_Hub` (progress lines, stop flag).

    Returns
    -------
    dict
        ``{"status": "ok", "record": run.json contents}`` (settings, command, domain, wall
        time, RTF), ``{"status": "failed", "error": one line}`` or ``{"status":
        "interrupted"}``.

    """
    domain = int(payload['domain'])
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    head = payload['head']

    def say(text: str) -> None:
        line = f'{head}: {text}'
        if hub is None:
            _say(line)
        else:
            hub.say.remote(line)

    # The launch is stopped with SIGINT and stops its nodes with SIGINT: it must not inherit
    # an ignored SIGINT, nor a blocked one (a Ray worker blocks SIGINT in the thread that runs
    # tasks, and a child inherits the mask: its nodes would ignore the end-of-run SIGINT and
    # be escalated to SIGTERM 5 s later).
    try:
        old_handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    except ValueError:  # not the main thread
        old_handler = None
    old_mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    stopper = _Stopper(hub)
    try:
        for attempt in range(1, ATTEMPTS + 1):
            if stopper.stopping:
                return {'status': 'interrupted', 'label': payload['label']}
            try:
                record = _attempt(payload, say, stopper, attempt)
                return {'status': 'ok', 'label': payload['label'], 'record': record}
            except _Interrupted:
                return {'status': 'interrupted', 'label': payload['label']}
            except _Incomplete as exc:
                if attempt == ATTEMPTS:
                    return {'status': 'failed', 'label': payload['label'],
                            'error': f'{exc} after {ATTEMPTS} attempts'}
                say(f'warning: {exc}; running it again')
            except _RunFailed as exc:
                return {'status': 'failed', 'label': payload['label'], 'error': str(exc)}
    finally:
        stopper.close()
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
        if old_handler is not None:
            signal.signal(signal.SIGINT, old_handler)
    raise AssertionError('unreachable')


def _attempt(payload: Mapping, say, stopper: _Stopper, attempt: int) -> dict:
    import rclpy
    from rclpy.signals import SignalHandlerOptions
    head, domain = payload['head'], int(payload['domain'])
    duration, intention_at = payload['duration'], payload['intention_at']
    run_dir = Path(payload['run_dir'])
    if run_dir.exists():  # an unfinished run of an earlier attempt
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True)
    bag = run_dir / 'bag'
    log_path = run_dir / 'launch.log'
    cmd = list(payload['cmd'])
    wall0 = time.monotonic()
    from exo_graph.runtime import DdsProfileError, init_rclpy
    try:
        init_rclpy(domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
    except DdsProfileError as exc:
        raise _RunFailed(f'{head}: {exc}') from None
    try:
        used_domain = rclpy.get_default_context().get_domain_id()
        try:
            result = run_graph(cmd, duration=duration, intention_at=intention_at,
                               log_path=log_path, observer=OBSERVER, collect=False,
                               recorder=RECORDER_NODE, say=say)
        except DdsProfileError as exc:
            raise _RunFailed(f'{head}: {exc}') from None
    finally:
        rclpy.try_shutdown()
    if stopper.stopping:
        raise _Interrupted()
    if result.code != 0:
        raise _RunFailed(f'{head}: the graph exited with code {result.code} (see {log_path})')
    if not (bag / 'metadata.yaml').is_file():
        raise _RunFailed(f'{head}: no complete bag in {bag} (see {log_path})')
    if intention_at is not None and result.intention_sent_at is None:
        raise _RunFailed(f'{head}: the intention was never published (see {log_path})')
    steps = int(round(duration * 1000))
    gaps = bag_gaps(bag, steps)
    if gaps:
        raise _Incomplete(f'{head}: the bag lacks steps of {len(gaps)} topic(s), e.g. '
                          f'{gaps[0]} of {steps} (see {log_path})')
    total = time.monotonic() - wall0
    record = {**payload['settings'], 'label': payload['label'], 'command': cmd,
              'ros_domain_id': used_domain, 'env_ros_domain_id': os.environ['ROS_DOMAIN_ID'],
              'attempt': attempt, 'host': socket.gethostname(), 'pid': os.getpid(),
              'intention_sent_at_s': result.intention_sent_at,
              # Ts from /gait/mode (GaitMode.switch_time), and as the gait logged it
              'switch_s': result.switch_time,
              'switch_logged_s': switch_time_from_log(log_path),
              'sim_wall_s': result.wall_s, 'total_wall_s': total,
              'rtf': duration / result.wall_s if result.wall_s > 0 else None}
    tmp = run_dir / f'{RUN_FILE}.tmp'
    tmp.write_text(json.dumps(record, indent=2) + '\n', encoding='utf-8')
    os.replace(tmp, run_dir / RUN_FILE)
    return record


class _Hub:
    """The driver's actor: progress lines from the tasks, and the stop flag."""

    def __init__(self) -> None:
        self._lines: List[str] = []
        self._stop = False

    def say(self, line: str) -> None:
        self._lines.append(line)

    def drain(self) -> List[str]:
        lines, self._lines = self._lines, []
        return lines

    def stop(self) -> None:
        self._stop = True

    def stopped(self) -> bool:
        return self._stop


# ----------------------------------------------------------------------------------------------
# The driver: Ray tasks, progress, the report
# ----------------------------------------------------------------------------------------------

def _payload(i: int, n: int, spec: RunSpec, ns) -> dict:
    run_dir = ns.out / spec.label
    key = (spec.scenario, spec.gain_set, spec.controller)
    extra = spec.launch_args()
    if ns.intention_at is None:  # the scripted switch, at exactly the tuner's Ts
        extra.append(f'switch_at:={ns.switch_at}')
    cmd = launch_command(controller=spec.controller, duration=ns.duration, observer=OBSERVER,
                         bag=run_dir / 'bag', scenario=spec.scenario, gains=ns.gains[key],
                         extra=extra)
    return {'label': spec.label, 'head': f'run {i}/{n} {spec.label}', 'run_dir': str(run_dir),
            'cmd': [str(c) for c in cmd], 'duration': ns.duration,
            'intention_at': ns.intention_at, 'domain': ns.domains[spec.label],
            'settings': _wanted(spec, ns)}


def _fmt_eta(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f'{seconds // 60} min {seconds % 60:02d} s' if seconds >= 60 else f'{seconds} s'


def _run_on_ray(ns, todo: Sequence[RunSpec], n: int, records: Dict[str, dict]) -> None:
    """
    Run ``todo`` as Ray tasks (one CPU each), ``ns.workers`` at once; fills ``records``.

    On a local Ray instance (:func:`exo_control.tune.start_ray`) or the cluster at
    ``ns.address``; progress on stderr: run i/N, its sim time and real-time factor, an ETA.
    """
    from exo_control.tune import TuneError, start_ray
    where = (f'the Ray cluster at {ns.address}' if ns.address else
             f'a local Ray instance with {ns.workers} worker(s)')
    _say(f'{len(todo)} run(s) to do on {where}')
    try:
        ray = start_ray(ns.workers, ns.address)
    except TuneError as exc:
        raise StudyError(str(exc)) from None
    index = {s.label: i for i, s in enumerate(ns.specs, 1)}
    pending: Dict[object, RunSpec] = {}
    hub = None
    try:
        hub = ray.remote(num_cpus=0)(_Hub).remote()
        task = ray.remote(num_cpus=1, max_retries=0)(run_task)
        queue = list(todo)
        failures: List[str] = []
        t0 = time.monotonic()
        done_here = 0

        def drain() -> None:
            for line in ray.get(hub.drain.remote()):
                _say(line)

        while queue or pending:
            while queue and not failures and len(pending) < ns.workers:
                spec = queue.pop(0)
                payload = _payload(index[spec.label], n, spec, ns)
                _say(f'{payload["head"]} ({spec.describe()}; ROS_DOMAIN_ID '
                     f'{payload["domain"]}): {" ".join(payload["cmd"])}')
                pending[task.remote(payload, hub)] = spec
            if failures and not pending:
                break
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
            drain()
            for ref in ready:
                spec = pending.pop(ref)
                head = f'run {index[spec.label]}/{n} {spec.label}'
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayError as exc:
                    result = {'status': 'failed',
                              'error': f'{head}: the task failed: '
                                       f'{" ".join(str(exc).split())[:300]}'}
                if result['status'] != 'ok':
                    failures.append(result.get('error') or f'{head}: {result["status"]}')
                    continue
                record = records[spec.label] = result['record']
                done_here += 1
                rtf = 'n/a' if record['rtf'] is None else f'{record["rtf"]:.2f}'
                left = len(queue) + len(pending)
                eta = (time.monotonic() - t0) / done_here * left
                _say(f'{head}: done: {record["total_wall_s"]:.1f} s wall, real-time factor '
                     f'{rtf}, ROS_DOMAIN_ID {record["ros_domain_id"]}; {len(records)} of {n} '
                     f'run(s) done' + (f', about {_fmt_eta(eta)} left' if left else ''))
        if failures:
            raise _RunFailed(failures[0] + (f' (and {len(failures) - 1} more failed run(s))'
                                            if len(failures) > 1 else ''))
    except KeyboardInterrupt:
        if pending and hub is not None:
            _say(f'interrupted: stopping {len(pending)} running graph(s)')
            try:
                ray.get(hub.stop.remote(), timeout=10)
                ray.wait(list(pending), num_returns=len(pending), timeout=STOP_WAIT_S)
                for line in ray.get(hub.drain.remote(), timeout=10):
                    _say(line)
            except Exception as exc:  # noqa: BLE001 - best effort while stopping
                _say(f'while stopping: {" ".join(str(exc).split())[:200]}')
        raise
    finally:
        ray.shutdown()


def _report(out: Path, bags: Sequence[Tuple[Path, str]]) -> dict:
    from exo_bringup import report
    args = [f'{path}={label}' for path, label in bags] + ['--out', str(out), '--overwrite',
                                                          '--quiet']
    _say(f'report over {len(bags)} bag(s) into {out}')
    code = report.main(args)
    if code != 0:
        raise _RunFailed(f'the report into {out} failed with exit code {code}')
    return json.loads((out / 'metrics.json').read_text(encoding='utf-8'))
