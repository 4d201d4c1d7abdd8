#!/usr/bin/env python3
"""What the live bridge (exo_bringup foxglove_bridge) costs a running graph.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_bridge.py [--mode lockstep|realtime] [--repeats 3] [--duration 4]
        [--cases off,idle,panel,all] [--rate-hz 100] [--timeout 240] [--json F] [--markdown F]

Each run is ``ros2 launch exo_bringup exo.launch.yaml duration:=<duration> mode:=<mode>`` (the
default scenario). Cases, interleaved (one run of each per round, in this order):

``off``
    no bridge: the baseline of the round.
``idle``
    the bridge runs beside the graph, no client connected.
``panel``
    a client subscribed to what one plot panel shows: ``/clock``, ``/joint_states``,
    ``/left_knee_fe/controller_state`` and ``/left_knee_fe/effort_command``.
``all``
    a client subscribed to every channel the bridge advertises.

The bridge is started (``ros2 run exo_bringup foxglove_bridge``, an ephemeral port) and the
client connected and subscribed before the graph, so the whole run is served. The client
(``tests/support/foxglove_client.py``, plain sockets) reads every message on a thread and
counts them per topic.

Per run: lockstep: the simulator's steps per wall second between ``discovery complete`` and
``run complete`` (its own log stamps) and its ratio to the ``off`` run of the same round;
realtime: the simulator's verdict, fresh-command fraction and step-lateness p99; both: the
bridge's CPU seconds per wall second (``/proc/<pid>/stat``, over the graph's run; 1.0 = one core
busy), the messages the client received per second per topic (median over its topics), and the
launch's exit code. The medians per case go to a markdown table (printed, ``--markdown F``),
every run to ``--json F``. The load averages go into every output: the machine is shared.
No pass/fail thresholds: the script reports.

ROS domain 230 (localhost-only discovery, ``ROS_LOCALHOST_ONLY`` unset).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import re
import socket
import statistics
import sys
import threading
import time
from typing import Dict, List, Optional

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / 'tests' / 'support'))
from bench_graph import (machine_line, parse_log, Proc, ros_env, uptime_line,  # noqa: E402
                         verdict_of, workspace_error)
from foxglove_client import FoxgloveClient  # noqa: E402

CASES = ('off', 'idle', 'panel', 'all')
PANEL = ('/clock', '/joint_states', '/left_knee_fe/controller_state',
         '/left_knee_fe/effort_command')
DOMAIN = 230
_SERVING = re.compile(r'serving \d+ topics on ws://127\.0\.0\.1:(\d+) ')


def _median(values):
    values = [v for v in values if v is not None and v == v]
    return statistics.median(values) if values else float('nan')


def _cpu_s(pid: int) -> Optional[float]:
    """User + system CPU seconds of process ``pid`` so far (None once it is gone)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


class Reader(threading.Thread):
    """Read every message of a subscribed client and count them per topic."""

    def __init__(self, client: FoxgloveClient):
        super().__init__(daemon=True)
        self.client = client
        self.counts: Dict[str, int] = {}
        self.error: Optional[str] = None
        self._done = threading.Event()

    def run(self) -> None:
        self.client.sock.settimeout(0.5)
        while not self._done.is_set():
            try:
                topic, _, _ = self.client.next_message()
            except (TimeoutError, socket.timeout):
                continue
            except (OSError, ConnectionError, ValueError) as exc:
                if not self._done.is_set():
                    self.error = f'{type(exc).__name__}: {exc}'
                return
            self.counts[topic] = self.counts.get(topic, 0) + 1

    def stop(self) -> None:
        self._done.set()
        self.join(timeout=5.0)
        self.client.close()


def _start_bridge(env: Dict[str, str], rate_hz: float, timeout: float):
    """The bridge process and its port, once it serves (None, None on failure)."""
    bridge = Proc(['ros2', 'run', 'exo_bringup', 'foxglove_bridge', '--ros-args', '-p',
                   'port:=0', '-p', f'rate_hz:={rate_hz}'], env)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and bridge.popen.poll() is None:
        for line in list(bridge.lines):
            m = _SERVING.search(line)
            if m:
                return bridge, int(m.group(1))
        time.sleep(0.05)
    bridge.interrupt()
    return bridge, None


def run_case(case: str, ns) -> dict:
    """One launch with ``case``'s bridge and client, to its end; its figures."""
    env = ros_env(DOMAIN)
    result: dict = {'case': case, 'mode': ns.mode,
                    'load_before': [round(v, 2) for v in os.getloadavg()]}
    bridge = reader = None
    if case != 'off':
        bridge, port = _start_bridge(env, ns.rate_hz, ns.timeout)
        if port is None:
            result['error'] = 'the bridge did not start: ' + ' | '.join(bridge.lines[-5:])
            return result
        if case in ('panel', 'all'):
            client = FoxgloveClient(port)
            topics = [t for t in (PANEL if case == 'panel' else client.channels)
                      if t in client.channels]
            client.subscribe(*topics)
            result['subscribed'] = len(topics)
            reader = Reader(client)
            reader.start()
    argv = ['ros2', 'launch', 'exo_bringup', 'exo.launch.yaml', f'duration:={ns.duration}',
            f'mode:={ns.mode}']
    launch = Proc(argv, env)
    cpu0 = wall0 = None
    while launch.popen.poll() is None and cpu0 is None:
        if any('discovery complete: simulation starts' in ln for ln in launch.lines):
            wall0, cpu0 = time.monotonic(), (_cpu_s(bridge.popen.pid) if bridge else None)
        time.sleep(0.01)
    code = launch.wait(ns.timeout)
    if code is None:
        result['hang'] = True
        code = launch.interrupt()
    wall1, cpu1 = time.monotonic(), (_cpu_s(bridge.popen.pid) if bridge else None)
    result['exit_code'] = code
    if reader is not None:
        reader.stop()
        span = (wall1 - wall0) if wall0 is not None else float('nan')
        result['client_msgs_per_s'] = {t: n / span for t, n in sorted(reader.counts.items())}
        result['client_error'] = reader.error
    if bridge is not None:
        result['bridge_exit_code'] = bridge.interrupt()
        if cpu0 is not None and cpu1 is not None and wall1 > wall0:
            result['bridge_cpu'] = (cpu1 - cpu0) / (wall1 - wall0)
        result['bridge_warnings'] = [ln for ln in bridge.lines
                                     if '[WARN]' in ln or '[ERROR]' in ln][:5]
    sim = parse_log(launch.lines, 'sim_node')
    result['steps'] = sim.get('steps')
    result['steps_per_s'] = sim.get('steps_per_s')
    if ns.mode == 'realtime':
        counters = sim.get('counters') or {}
        result['fresh_command_fraction'] = counters.get('fresh_command_fraction')
        result['jitter_p99_us'] = counters.get('jitter_p99_us')
        verdict = verdict_of(launch.lines)
        result['under_control'] = bool(verdict and verdict['ok'])
    result['tracebacks'] = sum('Traceback' in ln for ln in launch.lines)
    return result


def summarize(results: List[dict]) -> Dict[str, dict]:
    """Medians per case, and each run's steps/s as a ratio to its round's ``off`` run."""
    base = {r['round']: r.get('steps_per_s') for r in results if r['case'] == 'off'}
    for r in results:
        b = base.get(r['round'])
        r['ratio_to_off'] = (r['steps_per_s'] / b) if (b and r.get('steps_per_s')) else None
    out: Dict[str, dict] = {}
    for case in CASES:
        runs = [r for r in results if r['case'] == case]
        if not runs:
            continue
        rates = [_median(list((r.get('client_msgs_per_s') or {}).values())) for r in runs]
        out[case] = {
            'runs': len(runs),
            'exit_codes': [r.get('exit_code') for r in runs],
            'steps_per_s': _median([r.get('steps_per_s') for r in runs]),
            'ratio_to_off': _median([r.get('ratio_to_off') for r in runs]),
            'ratio_to_off_all': [r.get('ratio_to_off') for r in runs],
            'bridge_cpu': _median([r.get('bridge_cpu') for r in runs]),
            'client_msgs_per_s': _median(rates),
            'under_control': sum(bool(r.get('under_control')) for r in runs),
            'fresh_command_fraction': _median([r.get('fresh_command_fraction') for r in runs]),
            'jitter_p99_us': _median([r.get('jitter_p99_us') for r in runs]),
            'errors': [r[k] for r in runs for k in ('error', 'client_error') if r.get(k)],
        }
    return out


def _fmt(value, spec: str) -> str:
    return '–' if value is None or value != value else format(value, spec)


def markdown_table(summary: Dict[str, dict], ns, uptimes: Dict[str, str]) -> str:
    """The medians per case, as markdown."""
    out = [f'{ns.mode}, {ns.duration:g} s of sim time, default scenario, bridge `rate_hz` '
           f'{ns.rate_hz:g}; medians over {ns.repeats} interleaved round(s). '
           f'Start: {uptimes["start"]}; end: {uptimes["end"]}.', '']
    if ns.mode == 'lockstep':
        out += ['| case | steps/s | x off (per round) | bridge CPU (cores) | client msgs/s per '
                'topic | exit codes |', '| --- | --- | --- | --- | --- | --- |']
        for case, s in summary.items():
            out.append(f'| `{case}` | {_fmt(s["steps_per_s"], ".0f")} | '
                       f'{_fmt(s["ratio_to_off"], ".3f")} '
                       f'({", ".join(_fmt(v, ".3f") for v in s["ratio_to_off_all"])}) | '
                       f'{_fmt(s["bridge_cpu"], ".3f")} | {_fmt(s["client_msgs_per_s"], ".0f")} '
                       f'| {", ".join(str(c) for c in s["exit_codes"])} |')
    else:
        out += ['| case | under control / runs | fresh cmd fraction | jitter p99 (us) | bridge '
                'CPU (cores) | client msgs/s per topic | exit codes |',
                '| --- | --- | --- | --- | --- | --- | --- |']
        for case, s in summary.items():
            out.append(f'| `{case}` | {s["under_control"]} / {s["runs"]} | '
                       f'{_fmt(s["fresh_command_fraction"], ".4f")} | '
                       f'{_fmt(s["jitter_p99_us"], ".0f")} | {_fmt(s["bridge_cpu"], ".3f")} | '
                       f'{_fmt(s["client_msgs_per_s"], ".0f")} | '
                       f'{", ".join(str(c) for c in s["exit_codes"])} |')
    errors = [e for s in summary.values() for e in s['errors']]
    if errors:
        out += ['', 'Errors: ' + '; '.join(errors)]
    return '\n'.join(out)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep')
    p.add_argument('--repeats', type=int, default=3, help='rounds (default 3)')
    p.add_argument('--duration', type=float, default=4.0, help='sim s per run (default 4)')
    p.add_argument('--cases', default=','.join(CASES),
                   help=f'comma-separated subset of {", ".join(CASES)} (default: all; the '
                        'ratios need off)')
    p.add_argument('--rate-hz', type=float, default=100.0,
                   help="the bridge's rate_hz (default 100)")
    p.add_argument('--timeout', type=float, default=240.0,
                   help='wall s after which a run counts as a hang (default 240)')
    p.add_argument('--json', default=None, help='write every run and the summary here')
    p.add_argument('--markdown', default=None, help='write the table here')
    return p


def main(args=None) -> int:
    """Entry point."""
    parser = _parser()
    ns = parser.parse_args(args)
    cases = [c.strip() for c in ns.cases.split(',') if c.strip()]
    bad = [c for c in cases if c not in CASES]
    if bad or not cases:
        parser.error(f'--cases: unknown case(s) {", ".join(bad) or "(none given)"}; '
                     f'choose from {", ".join(CASES)}')
    if ns.repeats < 1 or not ns.duration > 0 or not ns.rate_hz > 0:
        parser.error('--repeats must be >= 1, --duration and --rate-hz > 0')
    error = workspace_error('bench_bridge')
    if error:
        print(error, file=sys.stderr)
        return 2
    uptimes = {'start': uptime_line()}
    print(machine_line(), flush=True)
    results: List[dict] = []
    total = ns.repeats * len(cases)
    for rnd in range(ns.repeats):
        for case in cases:
            print(f'[{len(results) + 1}/{total}] round {rnd + 1} {case} ...', end=' ', flush=True)
            r = run_case(case, ns)
            r['round'] = rnd
            results.append(r)
            print(f'exit {r.get("exit_code")}, {_fmt(r.get("steps_per_s"), ".0f")} steps/s, '
                  f'bridge CPU {_fmt(r.get("bridge_cpu"), ".3f")}'
                  + (f', {r["error"]}' if r.get('error') else ''), flush=True)
    uptimes['end'] = uptime_line()
    summary = summarize(results)
    table = markdown_table(summary, ns, uptimes)
    print(table)
    if ns.markdown:
        Path(ns.markdown).write_text(machine_line() + '\n\n' + table + '\n')
    if ns.json:
        Path(ns.json).write_text(json.dumps({'machine': machine_line(), 'uptime': uptimes,
                                             'runs': results, 'summary': summary}, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
