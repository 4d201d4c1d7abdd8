#!/usr/bin/env python3
"""A slower machine for headroom checks: run a command beside a competing load.

Run from the repository root after ``. env.sh``::

    python benchmarks/competing_load.py [--cpus 0,1] [--policy idle|batch|other]
        [--duty 1.0] -- COMMAND [ARG ...]

One busy process per CPU in ``--cpus``, pinned to it, at ``--policy`` (``idle``: SCHED_IDLE,
it runs only when nothing else wants the CPU; ``batch``: SCHED_BATCH nice 19; ``other``: the
default scheduler, nice 0), busy ``--duty`` of every 10 ms (1.0: always), for as long as
COMMAND runs; then the load is stopped and COMMAND's exit code is returned. Its processes
never raise their priority and stop by themselves if this script dies (they check their
parent every period).

Why this makes a slower machine: the realtime loop's threads are SCHED_FIFO and preempt the
load, but the load takes every gap between them, so each wake-up of the loop finds a busy CPU
(its caches and, on a virtual machine, the physical core's other hardware thread taken by the
load) instead of a halted one. The slow-down is measured, not assumed: calibrate it with the
in-process experiment (``benchmarks/bench_experiment.py``) or ``ros2 run exo_control
experiment`` run with and without the load, and compare with ``shared/MACHINES.md``.
A cgroup ``cpu.max`` quota does not do it: CFS bandwidth control does not throttle SCHED_FIFO
threads.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from typing import List

POLICIES = {'idle': 'SCHED_IDLE', 'batch': 'SCHED_BATCH', 'other': 'SCHED_OTHER'}
PERIOD_S = 0.01


def _spin(cpu: int, policy: str, duty: float, parent: int) -> None:
    """The body of one load process: busy ``duty`` of every period on ``cpu``."""
    os.sched_setaffinity(0, {cpu})
    if policy == 'idle':
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    elif policy == 'batch':
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        os.nice(19)
    busy = PERIOD_S * duty
    while os.getppid() == parent:
        start = time.perf_counter()
        while time.perf_counter() - start < busy:
            pass
        rest = PERIOD_S - (time.perf_counter() - start)
        if rest > 0:
            time.sleep(rest)


def _cpus(text: str) -> List[int]:
    try:
        cpus = sorted({int(c) for c in text.split(',') if c.strip()})
    except ValueError:
        raise argparse.ArgumentTypeError(f'--cpus: expected a comma-separated list of CPU '
                                         f'numbers, got {text!r}') from None
    allowed = os.sched_getaffinity(0)
    bad = [c for c in cpus if c not in allowed]
    if not cpus or bad:
        raise argparse.ArgumentTypeError(f'--cpus: {bad or text!r} not among this process\'s '
                                         f'CPUs {sorted(allowed)}')
    return cpus


def _duty(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f'--duty: expected a fraction in (0, 1], got {text!r}')
    return value


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog='competing_load.py', description=__doc__.split('\n')[1])
    p.add_argument('--cpus', type=_cpus, default=sorted(os.sched_getaffinity(0)),
                   help='CPUs to load, one busy process each (default: every CPU)')
    p.add_argument('--policy', choices=sorted(POLICIES), default='idle',
                   help='scheduling class of the load (default idle)')
    p.add_argument('--duty', type=_duty, default=1.0,
                   help='busy fraction of every 10 ms (default 1.0)')
    p.add_argument('command', nargs=argparse.REMAINDER, help='-- COMMAND [ARG ...]')
    ns = p.parse_args(argv)
    command = ns.command[1:] if ns.command[:1] == ['--'] else ns.command
    if not command:
        p.error('a command to run beside the load is required (after --)')
    parent = os.getpid()
    children = []
    for cpu in ns.cpus:
        pid = os.fork()
        if pid == 0:  # the load process
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            try:
                _spin(cpu, ns.policy, ns.duty, parent)
            finally:
                os._exit(0)
        children.append(pid)
    print(f'competing load: {len(children)} process(es) on CPU {",".join(map(str, ns.cpus))}, '
          f'{POLICIES[ns.policy]}, busy {ns.duty:.0%} of every {PERIOD_S * 1000:g} ms',
          file=sys.stderr, flush=True)
    try:
        return subprocess.call(command)
    except KeyboardInterrupt:
        return 130
    except OSError as exc:
        print(f'competing_load.py: cannot run {command[0]!r}: {exc.strerror}', file=sys.stderr)
        return 2
    finally:
        for pid in children:
            try:
                os.kill(pid, signal.SIGTERM)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass


if __name__ == '__main__':
    sys.exit(main())
