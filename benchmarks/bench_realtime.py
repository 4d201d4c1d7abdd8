#!/usr/bin/env python3
"""Realtime mode (1 kHz on the wall clock): counters, histograms and tracking against lockstep.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_realtime.py [--repeats 3] [--duration 8] [--switch-at 4]
        [--cases ...] [--timeout 240] [--json F] [--markdown F] [--figures DIR] [--log-dir D]

Every run is ``ros2 launch exo_bringup exo.launch.yaml duration:=8.0 switch_at:=4.0 ...`` (the
default scenario, the scripted slow-to-fast switch at 4 s) with a bag and a statistics file in
a temporary folder of its own (removed after the run). Cases, interleaved (one run of each per
round, in this order):

``lockstep_record``
    ``mode:=lockstep record:=true``: the tracking baseline of the round (deterministic).
``realtime`` / ``realtime_separate``
    ``mode:=realtime stats_file:=...``, composed / separate layout, no recorder.
``realtime_record`` / ``realtime_separate_record``
    the same with ``record:=true`` (the recorder shares the 2 cores with the graph).
``realtime_viz`` (not in the default set)
    ``realtime`` with ``viz:=true``: the live bridge runs, no client connected.

Per run, also the CPU seconds per wall second of every process of the launch (1.0 = one core
busy), read from ``/proc/<pid>/stat`` from 1 s after the simulator's schedule starts to 2 s
before the end (:class:`CpuSampler`); ``graph`` is the simulator, the gait node and the
controllers together (the CPU budget; the recorder apart).

Per run: the launch's exit code and every process's (the simulator exits 0 when under control,
3 when not); the simulator's ``realtime counters: ...`` and ``realtime verdict: ...`` lines;
its statistics file (counters, step-lateness and command-age histograms); for recorded runs
the recorder's closing table (messages recorded, lost per topic) and the tracking figures of
``ros2 run exo_bringup report BAG --out DIR --quiet`` (metrics.json): the max ankle error
(``exo_control.tune.objective_terms``: the largest max |error| of the D-H y and z of both
ankles), the per-foot y/z maxima, the worst joint's max |e|, and how many samples the report
could align; for realtime recorded runs the ratio of its max ankle errors to the lockstep
baseline of the same round (the overall maximum and the largest per foot-axis ratio; the
target is <= 1.5x, reported, not enforced).

Output: progress per run; a markdown table of the medians per case (printed, and written with
``--markdown F``): fresh_command_fraction, the worst joint's safe-torque-off fraction, jitter
p50/p99 (us), overruns, late commands, verdicts (runs under control / runs), max ankle error
and its ratio to lockstep, messages lost; ``--json F``: every run and the summary; PNG
histograms (``--figures DIR``, default ``benchmarks/figures/``) of the step lateness
(log-scale counts) and the command age (steps; -1 = no command yet) per realtime case, one
line per run. The load averages (``uptime``) at the start, before every run and at the end go
into every output: the machine is shared.

ROS domains: 231 and 232, alternating (localhost-only discovery, ``ROS_LOCALHOST_ONLY``
unset: :func:`bench_graph.ros_env`). Fast DDS refuses domain IDs above 232 (the port
computation overflows), so 233..240 cannot be used. Before each run the domain is probed
(``--probe``, default on): if nodes of another run are visible in it, the other domain is
tried, then both again after a pause.

A run that does not end within ``--timeout`` wall s is SIGINTed (its process group), then
SIGKILLed, and reported as a hang (with gdb stacks of its processes when ``--log-dir`` is
given). No pass/fail thresholds: the script reports.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
from pathlib import Path
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from typing import Dict, List, Optional

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_graph import (dump_stacks, launched_pids, machine_line, make_log_dir,  # noqa: E402
                         parse_log, Proc, process_exit_codes, recorder_table, ros_env,
                         short_topics, tree_state, uptime_line, verdict_of, warnings_of,
                         workspace_error)

#: case -> (mode, layout, record)
CASES = {
    'lockstep_record': ('lockstep', 'composed', True),
    'realtime': ('realtime', 'composed', False),
    'realtime_separate': ('realtime', 'separate', False),
    'realtime_record': ('realtime', 'composed', True),
    'realtime_separate_record': ('realtime', 'separate', True),
}
#: Cases that also start the live bridge (``viz:=true``: exo_bringup foxglove_bridge, no
#: client): what serving the graph costs a realtime run when nobody watches. Not in the
#: default set; ``--cases realtime,realtime_viz`` pairs them.
VIZ_CASES = {'realtime_viz': ('realtime', 'composed', False)}
ALL_CASES = {**CASES, **VIZ_CASES}
BASELINE = 'lockstep_record'
REALTIME_CASES = tuple(c for c, (mode, _, _) in CASES.items() if mode == 'realtime') + (
    'realtime_viz',)
#: Fast DDS: a domain ID above 232 overflows the UDP port computation.
DOMAINS = (231, 232)
RATIO_TARGET = 1.5
FOOT_AXES = (('left', 1, 'y'), ('left', 2, 'z'), ('right', 1, 'y'), ('right', 2, 'z'))
DEFAULT_FIGURES = HERE / 'figures'
#: Log lines counted per run (key -> text in the line): the controllers' zero-torque episodes
#: (logged once per episode and joint, throttled), their recoveries, refused states, the
#: simulator's overload warnings.
LINE_COUNTS = {
    'zero_torque_reference_ran_out': 'commanding zero torque: the reference has run out',
    'zero_torque': 'commanding zero torque:',
    'recovered': 'inputs good again after',
    'refused_state': 'refusing a /joint_states sample',
    'overload_warning': 'realtime overload',
}

_PROBE = '''
import sys, time, rclpy
rclpy.init()
node = rclpy.create_node('bench_realtime_probe')
deadline = time.monotonic() + float(sys.argv[1])
names = set()
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
    names |= {n for n, _ in node.get_node_names_and_namespaces()}
names.discard('bench_realtime_probe')
print('NODES:' + ','.join(sorted(names)))
node.destroy_node()
rclpy.shutdown()
'''


def domain_busy(domain: int, seconds: float = 1.5) -> List[str]:
    """The node names visible in ``domain`` (other runs'); empty when the domain is free."""
    try:
        out = subprocess.run([sys.executable, '-c', _PROBE, str(seconds)], env=ros_env(domain),
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                             timeout=60).stdout.strip()
    except subprocess.TimeoutExpired:
        return ['(probe timed out)']
    # Fast DDS prints its own errors on stdout: take only the probe's line
    lines = [ln for ln in out.splitlines() if ln.startswith('NODES:')]
    if not lines:
        return []
    return [n for n in lines[-1][len('NODES:'):].split(',') if n]


def pick_domain(preferred: int, probe: bool, log) -> int:
    """``preferred`` if free, else the other of :data:`DOMAINS`; waits while both are busy."""
    if not probe:
        return preferred
    order = [preferred] + [d for d in DOMAINS if d != preferred]
    for attempt in range(20):
        for d in order:
            busy = domain_busy(d)
            if not busy:
                return d
            log(f'    domain {d} in use (nodes: {", ".join(busy[:6])}); trying another')
        time.sleep(10.0)
    log('    both domains stayed in use: running anyway in', preferred)
    return preferred


def _median(values):
    values = [v for v in values if isinstance(v, (int, float)) and v == v]
    return statistics.median(values) if values else float('nan')


# ------------------------------------------------------------------------------ one run

def tracking(metrics_path: Path) -> dict:
    """The tracking figures of a report's metrics.json (one bag)."""
    from exo_control.tune import objective_terms
    doc = json.loads(metrics_path.read_text())
    bag = next(iter(doc['bags'].values()))
    terms = objective_terms(bag)
    joints = bag['joints']
    worst = max(joints, key=lambda j: joints[j]['max_abs_e'])
    feet = {f'{side}_{axis}': 1000.0 * bag['feet'][side]['max_abs_m'][i]
            for side, i, axis in FOOT_AXES if side in bag['feet']}
    return {'max_ankle_error_mm': 1000.0 * terms['max_ankle_error_m'],
            'ankle_max_mm': feet,
            'worst_joint': worst, 'worst_joint_error_rad': joints[worst]['max_abs_e'],
            'joint_max_abs_e_rad': {j: v['max_abs_e'] for j, v in joints.items()},
            'samples': bag['samples'], 'dt_s': bag['dt_s'], 't_end_s': bag['t_end_s'],
            'dropped_samples': sum(bag.get('dropped_samples', {}).values()),
            'timing': bag.get('timing'), 'notes': bag.get('notes', [])}


def bag_tracking(bag: Path) -> dict:
    """Every-step ankle error straight from a bag: ``/joint_states`` q against the reference.

    q_d of each published state is looked up in the ``/gait/reference`` chunks (taken in the
    order the recorder received them, with the controllers' own replacement rule,
    :class:`exo_gait.chunks.ReferenceBuffer`), so every recorded state counts, whether or not
    the controllers' records of it made it into the bag. States the reference does not cover
    are counted, not used.
    """
    import numpy as np
    from rclpy.serialization import deserialize_message
    from trajectory_msgs.msg import JointTrajectory

    from exo_bag.reader import open_bag
    from exo_control.metrics import ankle_errors
    from exo_description.model import ACTUATED_LEG_JOINTS, load_dh, SIDES
    from exo_gait.chunks import ReferenceBuffer
    from exo_gait.messages import msg_to_chunk
    from exo_graph.codecs import decode_joint_state

    states: Dict[int, tuple] = {}
    ref = ReferenceBuffer(keep=1_000_000)
    columns: Dict[str, int] = {}
    with open_bag(bag) as reader:
        for m in reader.messages(['/joint_states', '/gait/reference']):
            if m.topic == '/joint_states':
                v = decode_joint_state(m.data)
                states[v.stamp_ns] = (v.name, v.position)
            else:
                chunk = msg_to_chunk(deserialize_message(m.data, JointTrajectory))
                columns = {name: i for i, name in enumerate(chunk.joint_names)}
                ref.add(chunk)
    dh = load_dh()
    stamps = sorted(states)
    q = {side: [] for side in SIDES}
    q_d = {side: [] for side in SIDES}
    uncovered = 0
    for stamp in stamps:
        names, pos = states[stamp]
        index = {n: i for i, n in enumerate(names)}
        rows = {}
        for side in SIDES:
            joints = [f'{side}_{j}' for j in ACTUATED_LEG_JOINTS]
            looked = [ref.lookup(stamp, columns[j]) if j in columns else None for j in joints]
            if any(x is None for x in looked) or any(j not in index for j in joints):
                break
            rows[side] = ([pos[index[j]] for j in joints], [x[0] for x in looked])
        else:
            for side, (qs, qds) in rows.items():
                q[side].append(qs)
                q_d[side].append(qds)
            continue
        uncovered += 1
    feet = {}
    for side in SIDES:
        if q[side]:
            err = np.abs(ankle_errors(np.array(q[side]), np.array(q_d[side]), dh[side]))
            feet[side] = err.max(axis=0)
    out = {'states': len(stamps), 'states_used': len(q[SIDES[0]]), 'uncovered': uncovered,
           't_end_s': stamps[-1] / 1e9 if stamps else None,
           'ankle_max_mm': {f'{side}_{axis}': 1000.0 * float(feet[side][i])
                            for side, i, axis in FOOT_AXES if side in feet}}
    if out['ankle_max_mm']:
        out['max_ankle_error_mm'] = max(out['ankle_max_mm'].values())
    return out


def run_report(bag: Path, out: Path, env: Dict[str, str], timeout: float) -> dict:
    """``ros2 run exo_bringup report BAG --out DIR --quiet``; its tracking figures."""
    try:
        proc = subprocess.run(['ros2', 'run', 'exo_bringup', 'report', str(bag), '--out',
                               str(out), '--quiet'], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True, errors='replace',
                              timeout=timeout)
    except subprocess.TimeoutExpired:
        return {'error': f'report did not end within {timeout:g} s'}
    if proc.returncode != 0 or not (out / 'metrics.json').is_file():
        return {'error': f'report exit {proc.returncode}: {proc.stdout.strip()[-300:]}'}
    try:
        return tracking(out / 'metrics.json')
    except (KeyError, ValueError, StopIteration) as exc:
        return {'error': f'metrics.json: {exc!r}'}


def worst_off_fraction(counters: dict) -> Optional[float]:
    """The largest safe-torque-off fraction over the joints (None without counters)."""
    steps = counters.get('steps')
    off = [v for k, v in counters.items() if k.startswith('safe_torque_off_steps/')
           and isinstance(v, float)]
    if not steps or not off:
        return None
    return max(off) / steps


def age_figures(hist: Dict[str, int]) -> dict:
    """Summary of a command-age histogram (steps -> joint-steps; -1 = no command yet)."""
    items = sorted((int(k), int(v)) for k, v in hist.items())
    total = sum(v for _, v in items)
    if not total:
        return {}

    def quantile(q: float) -> int:
        seen = 0
        for age, count in items:
            seen += count
            if seen >= q * total:
                return age
        return items[-1][0]
    return {'p50': quantile(0.5), 'p90': quantile(0.9), 'p99': quantile(0.99),
            'max': items[-1][0],
            'share_le_1': sum(v for a, v in items if 0 <= a <= 1) / total,
            'share_gt_20': sum(v for a, v in items if a > 20) / total,
            'share_none': sum(v for a, v in items if a < 0) / total}


_STARTED_AS = re.compile(r'\[(\S+?)-\d+\]: process started with pid \[(\d+)\]')
#: The simulator's line when the measured part of a run begins.
SCHEDULE_LINE = {'realtime': 'the 1 kHz schedule starts', 'lockstep': 'discovery complete'}


def cpu_ticks(pid: int) -> Optional[int]:
    """User + system CPU time of ``pid`` (clock ticks; None once it is gone)."""
    try:
        fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    except (OSError, IndexError):
        return None
    return int(fields[11]) + int(fields[12])  # utime, stime (fields 14 and 15 of stat)


class CpuSampler(threading.Thread):
    """
    CPU seconds per wall second of each process of a launch, over the middle of its run.

    Waits for the simulator's :data:`SCHEDULE_LINE`, then ``lead`` wall s (the start-up is not
    measured), reads every launched process's CPU time from ``/proc/<pid>/stat``, again after
    ``window`` wall s, and keeps the difference over the wall time between the readings
    (1.0 = one core busy). Named by the launch's process label (``sim_node``, ``gait_node``,
    ``mfanftsmc_node``, ``recorder``; several processes of one label are summed).
    """

    def __init__(self, proc: 'Proc', mode: str, *, lead: float, window: float):
        super().__init__(daemon=True)
        self.proc, self.mode, self.lead, self.window = proc, mode, lead, window
        self.cpu: Dict[str, float] = {}
        self.error: Optional[str] = None

    def _pids(self) -> Dict[int, str]:
        return {int(m.group(2)): m.group(1) for ln in list(self.proc.lines)
                for m in [_STARTED_AS.search(ln)] if m}

    def run(self) -> None:
        line = SCHEDULE_LINE[self.mode]
        while not any(line in ln for ln in list(self.proc.lines)):
            if self.proc.popen.poll() is not None:
                self.error = f'the run ended before "{line}"'
                return
            time.sleep(0.05)
        time.sleep(self.lead)
        tick = os.sysconf('SC_CLK_TCK')
        pids = self._pids()
        first = {pid: cpu_ticks(pid) for pid in pids}
        t0 = time.monotonic()
        time.sleep(self.window)
        last = {pid: cpu_ticks(pid) for pid in pids}
        wall = time.monotonic() - t0
        for pid, name in pids.items():
            if first[pid] is None or last[pid] is None:
                self.error = f'{name} (pid {pid}) ended inside the window'
                continue
            self.cpu[name] = self.cpu.get(name, 0.0) + (last[pid] - first[pid]) / tick / wall


def run_case(case: str, ns, domain: int, label: str, log_dir: Optional[Path]) -> dict:
    """One launch of ``case`` to its end (or hang); its figures and the raw facts."""
    mode, layout, record = ALL_CASES[case]
    env = ros_env(domain)
    tmp = Path(tempfile.mkdtemp(prefix=f'bench_realtime_{case}_'))
    argv = ['ros2', 'launch', 'exo_bringup', 'exo.launch.yaml', f'duration:={ns.duration}',
            f'switch_at:={ns.switch_at}', f'mode:={mode}', f'layout:={layout}']
    stats = tmp / 'stats.json'
    bag = tmp / 'bag'
    if mode == 'realtime':
        argv.append(f'stats_file:={stats}')
    if record:
        argv += ['record:=true', f'bag:={bag}']
    if case in VIZ_CASES:
        argv.append('viz:=true')
    result: dict = {'case': case, 'mode': mode, 'layout': layout, 'record': record,
                    'domain': domain, 'argv': argv,
                    'load_before': [round(v, 2) for v in os.getloadavg()]}
    wall0 = time.monotonic()
    try:
        launch = Proc(argv, env)
        sampler = CpuSampler(launch, mode, lead=1.0, window=max(ns.duration - 3.0, 1.0))
        sampler.start()
        code = launch.wait(ns.timeout)
        sampler.join(timeout=5.0)
        result['cpu'] = dict(sampler.cpu)
        result['cpu_graph'] = sum(v for k, v in sampler.cpu.items() if k != 'recorder')
        if sampler.error:
            result['cpu_error'] = sampler.error
        result['hang'] = code is None
        if code is None:
            children = launched_pids(launch.lines)
            result['stacks'] = dump_stacks(children, log_dir, label) if log_dir else []
            result['sigint_exit_code'] = launch.interrupt(grace=20.0, children=children)
        result['exit_code'] = launch.popen.returncode
        launch.finish()
        result['wall_total_s'] = time.monotonic() - wall0
        lines = launch.lines
        sim = parse_log(lines, 'sim_node')
        result['counters'] = sim.get('counters', {})
        result['steps_logged'] = sim.get('steps')
        if mode == 'lockstep' and sim.get('steps_per_s'):
            result['steps_per_s'] = sim['steps_per_s']
        result['process_exit_codes'] = process_exit_codes(lines)
        result['sim_exit_code'] = result['process_exit_codes'].get('sim_node')
        if mode == 'realtime':
            result['verdict'] = verdict_of(lines)
            result['worst_off_fraction'] = worst_off_fraction(result['counters'])
            if stats.is_file():
                try:
                    doc = json.loads(stats.read_text())
                    result['lateness_us'] = doc.get('lateness_us', {})
                    result['command_age_steps'] = doc.get('command_age_steps', {})
                    result['command_age'] = age_figures(result['command_age_steps'])
                    result['stats_counters'] = doc.get('counters', {})
                    # the simulator's own tracking (every step against the reference) and its
                    # ratio to the gains file's lockstep figure (when it judged it)
                    result['sim_tracking'] = doc.get('tracking') or {}
                except ValueError as exc:
                    result['stats_error'] = repr(exc)
            else:
                result['stats_error'] = 'no statistics file written'
        if record:
            result['recorder'] = recorder_table(lines)
            if mode == 'lockstep':
                result['missing_at_start'] = short_topics(result['recorder'],
                                                          int(round(ns.duration * 1000)))
            if bag.is_dir() and not result['hang']:
                result['tracking'] = run_report(bag, tmp / 'report', env, ns.timeout)
                try:
                    result['bag_tracking'] = bag_tracking(bag)
                except Exception as exc:  # noqa: BLE001 - reported, the run goes on
                    result['bag_tracking'] = {'error': f'{type(exc).__name__}: {exc}'[:300]}
            else:
                result['tracking'] = {'error': 'no bag' if not bag.is_dir() else 'hang'}
        result['warnings'] = warnings_of(lines)
        result['line_counts'] = {k: sum(text in ln for ln in lines)
                                 for k, text in LINE_COUNTS.items()}
        result['tracebacks'] = sum('Traceback' in ln for ln in lines)
        if log_dir is not None:
            (log_dir / f'{label}.log').write_text('\n'.join(lines) + '\n')
        if result['hang']:
            result['tail'] = lines[-30:]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return result


def _ratios(tr: dict, base: dict) -> Optional[dict]:
    if 'max_ankle_error_mm' not in tr or 'max_ankle_error_mm' not in base:
        return None
    per_axis = {k: tr['ankle_max_mm'][k] / v for k, v in base['ankle_max_mm'].items()
                if v > 0 and k in tr['ankle_max_mm']}
    return {'max_ankle_error': (tr['max_ankle_error_mm'] / base['max_ankle_error_mm']
                                if base['max_ankle_error_mm'] > 0 else float('nan')),
            'per_foot_axis': per_axis,
            'worst_foot_axis': max(per_axis.values()) if per_axis else float('nan')}


def add_ratios(result: dict, baseline: Optional[dict]) -> None:
    """The ratios of a realtime recorded run's ankle errors to its round's lockstep baseline.

    ``ratio_to_lockstep``: the report's figures; ``bag_ratio_to_lockstep``: the every-step
    figures of :func:`bag_tracking`.
    """
    baseline = baseline or {}
    for key, out in (('tracking', 'ratio_to_lockstep'),
                     ('bag_tracking', 'bag_ratio_to_lockstep')):
        ratio = _ratios(result.get(key) or {}, baseline.get(key) or {})
        if ratio is not None:
            result[out] = ratio


def progress_line(r: dict) -> str:
    """One line per run."""
    parts = [f'exit {r.get("exit_code")} (sim {r.get("sim_exit_code")})']
    if r.get('hang'):
        parts.append('HANG')
    c = r.get('counters') or {}
    if r['mode'] == 'realtime':
        if c:
            off = r.get('worst_off_fraction')
            parts.append(f'fresh {c.get("fresh_command_fraction")}, worst STO '
                         f'{"n/a" if off is None else f"{off:.2%}"}, jitter p50/p99 '
                         f'{c.get("jitter_p50_us")}/{c.get("jitter_p99_us")} us, overruns '
                         f'{_fmt(c.get("overruns"), ".0f")}, late '
                         f'{_fmt(c.get("late_commands"), ".0f")}')
        age = r.get('command_age') or {}
        if age:
            parts.append(f'commands <= 1 step old {age["share_le_1"]:.2%} (max {age["max"]})')
        st = r.get('sim_tracking') or {}
        if st.get('max_ankle_error_mm') is not None:
            parts.append(f'sim tracking {st["max_ankle_error_mm"]:.2f} mm'
                         + (f' (x{st["tracking_ratio"]:.2f} lockstep)'
                            if st.get('tracking_ratio') is not None else ''))
        v = r.get('verdict')
        parts.append('no verdict line' if not v else
                     ('under control' if v['ok'] else 'NOT under control'))
    elif r.get('steps_per_s'):
        parts.append(f'{r["steps_per_s"]:.0f} steps/s')
    tr = r.get('tracking')
    if tr:
        if 'error' in tr:
            parts.append(f'report: {tr["error"][:120]}')
        else:
            parts.append(f'max ankle error {tr["max_ankle_error_mm"]:.2f} mm '
                         f'({tr["samples"]} samples)')
    ratio = r.get('ratio_to_lockstep')
    if ratio:
        parts.append(f'x{ratio["max_ankle_error"]:.2f} lockstep (worst foot-axis '
                     f'x{ratio["worst_foot_axis"]:.2f})')
    bt = r.get('bag_tracking')
    if bt:
        if 'error' in bt:
            parts.append(f'bag tracking: {bt["error"][:120]}')
        elif 'max_ankle_error_mm' in bt:
            ratio = r.get('bag_ratio_to_lockstep')
            parts.append(f'every-step max ankle error {bt["max_ankle_error_mm"]:.2f} mm '
                         f'({bt["states_used"]} states'
                         + (f', x{ratio["max_ankle_error"]:.2f} lockstep' if ratio else '')
                         + ')')
    rec = r.get('recorder')
    if rec:
        parts.append(f'recorded {rec.get("messages")}, lost {rec.get("lost")}')
    if r.get('cpu'):
        parts.append('CPU (cores) ' + ', '.join(f'{k} {v:.2f}' for k, v in r['cpu'].items())
                     + f'; graph {r["cpu_graph"]:.2f}')
    if r.get('missing_at_start'):
        parts.append(f'per-step messages missing (fewer than steps): '
                     f'{sum(r["missing_at_start"].values())} on '
                     f'{len(r["missing_at_start"])} topics')
    lc = r.get('line_counts') or {}
    if lc.get('zero_torque') or lc.get('refused_state'):
        parts.append(f'zero-torque episodes {lc.get("zero_torque")} (reference ran out '
                     f'{lc.get("zero_torque_reference_ran_out")}), refused states '
                     f'{lc.get("refused_state")}')
    if r.get('tracebacks'):
        parts.append(f'{r["tracebacks"]} traceback(s)')
    return '; '.join(parts)


# ------------------------------------------------------------------------------ summary

def summarize(results: List[dict]) -> dict:
    """Medians per case."""
    summary: Dict[str, dict] = {}
    for case in ALL_CASES:
        runs = [r for r in results if r['case'] == case]
        if not runs:
            continue
        s: dict = {'runs': len(runs), 'hangs': sum(bool(r.get('hang')) for r in runs),
                   'exit_codes': [r.get('exit_code') for r in runs],
                   'sim_exit_codes': [r.get('sim_exit_code') for r in runs],
                   'tracebacks': sum(r.get('tracebacks', 0) for r in runs),
                   'wall_total_s': _median([r.get('wall_total_s') for r in runs])}
        counters = [r.get('counters') or {} for r in runs]
        if ALL_CASES[case][0] == 'realtime':
            for key in ('fresh_command_fraction', 'jitter_p50_us', 'jitter_p99_us',
                        'jitter_mean_us', 'jitter_max_us', 'overruns', 'late_commands',
                        'steps'):
                s[key] = _median([c.get(key) for c in counters])
                s[key + '_all'] = [c.get(key) for c in counters]
            s['worst_off_fraction'] = _median([r.get('worst_off_fraction') for r in runs])
            s['command_age'] = [r.get('command_age') or {} for r in runs]
            s['share_le_1_all'] = [(r.get('command_age') or {}).get('share_le_1') for r in runs]
            s['share_le_1'] = _median(s['share_le_1_all'])
            s['sim_ratio_all'] = [(r.get('sim_tracking') or {}).get('tracking_ratio')
                                  for r in runs]
            s['sim_ratio'] = _median(s['sim_ratio_all'])
            s['worst_off_fraction_all'] = [r.get('worst_off_fraction') for r in runs]
            verdicts = [r.get('verdict') for r in runs]
            s['under_control'] = sum(bool(v and v['ok']) for v in verdicts)
            s['verdicts'] = len([v for v in verdicts if v])
        else:
            s['steps_per_s'] = _median([r.get('steps_per_s') for r in runs])
        if ALL_CASES[case][2]:
            trs = [r.get('tracking') or {} for r in runs]
            s['max_ankle_error_mm'] = _median([t.get('max_ankle_error_mm') for t in trs])
            s['max_ankle_error_mm_all'] = [t.get('max_ankle_error_mm') for t in trs]
            s['worst_joint_error_rad'] = _median([t.get('worst_joint_error_rad') for t in trs])
            s['report_samples'] = [t.get('samples') for t in trs]
            s['report_errors'] = [t['error'] for t in trs if 'error' in t]
            bts = [r.get('bag_tracking') or {} for r in runs]
            s['bag_max_ankle_error_mm'] = _median([t.get('max_ankle_error_mm') for t in bts])
            s['bag_max_ankle_error_mm_all'] = [t.get('max_ankle_error_mm') for t in bts]
            s['bag_states_used'] = [t.get('states_used') for t in bts]
            recs = [r.get('recorder') or {} for r in runs]
            s['lost_messages'] = [rec.get('lost') for rec in recs]
            s['lost_median'] = _median(s['lost_messages'])
            s['missing_vs_steps'] = [sum((r.get('missing_at_start') or {}).values())
                                     if ALL_CASES[case][0] == 'lockstep' else None for r in runs]
            s['recorded_messages'] = [rec.get('messages') for rec in recs]
            if case != BASELINE:
                rats = [r.get('ratio_to_lockstep') or {} for r in runs]
                s['ratio_max_ankle_error'] = _median([x.get('max_ankle_error') for x in rats])
                s['ratio_max_ankle_error_all'] = [x.get('max_ankle_error') for x in rats]
                s['ratio_worst_foot_axis'] = _median([x.get('worst_foot_axis') for x in rats])
                brats = [r.get('bag_ratio_to_lockstep') or {} for r in runs]
                s['bag_ratio_max_ankle_error'] = _median([x.get('max_ankle_error')
                                                          for x in brats])
                s['bag_ratio_max_ankle_error_all'] = [x.get('max_ankle_error') for x in brats]
                s['bag_ratio_worst_foot_axis'] = _median([x.get('worst_foot_axis')
                                                          for x in brats])
        s['line_counts'] = {k: [(r.get('line_counts') or {}).get(k) for r in runs]
                            for k in LINE_COUNTS}
        names = sorted({k for r in runs for k in (r.get('cpu') or {})})
        s['cpu'] = {k: _median([(r.get('cpu') or {}).get(k) for r in runs]) for k in names}
        s['cpu_graph'] = _median([r.get('cpu_graph') for r in runs if r.get('cpu')])
        s['cpu_graph_all'] = [r.get('cpu_graph') for r in runs]
        summary[case] = s
    return summary


def _fmt(value, spec: str, scale: float = 1.0) -> str:
    if value is None or not isinstance(value, (int, float)) or value != value:
        return '–'
    return format(value * scale if scale != 1.0 else value, spec)


def _list(values, spec: str) -> str:
    return ', '.join(_fmt(v, spec) for v in values) or '–'


def markdown_table(summary: dict, ns, uptimes: Dict[str, str]) -> str:
    """The medians per case (and a detail table of the tracking runs), as markdown."""
    out = [f'{ns.duration:g} s of sim time (switch at {ns.switch_at:g} s), default scenario; '
           f'medians over the runs of each case ({ns.repeats} round(s)). '
           f'Start: {uptimes["start"]}; end: {uptimes["end"]}.', '',
           '| case | fresh cmd fraction | commands <= 1 step old (per run) | simulator\'s '
           'tracking, x lockstep (per run) | worst joint STO fraction | jitter p50 / p99 (us) | '
           'overruns | under control / runs | max ankle error, report (mm) | x lockstep '
           '(worst foot-axis) | max ankle error, every step (mm) | x lockstep | lost msgs '
           '(per run) | hangs |',
           '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for case, s in summary.items():
        rt = ALL_CASES[case][0] == 'realtime'
        rec = ALL_CASES[case][2]
        ratio = bag_ratio = '–'
        if rec and case != BASELINE:
            ratio = (f'{_fmt(s.get("ratio_max_ankle_error"), ".2f")} '
                     f'({_fmt(s.get("ratio_worst_foot_axis"), ".2f")})')
            bag_ratio = (f'{_fmt(s.get("bag_ratio_max_ankle_error"), ".2f")} '
                         f'({_fmt(s.get("bag_ratio_worst_foot_axis"), ".2f")})')
        elif case == BASELINE:
            ratio = bag_ratio = '1 (baseline)'
        cells = [
            f'`{case}`',
            _fmt(s.get('fresh_command_fraction'), '.3f') if rt else '–',
            _list(s.get('share_le_1_all', []), '.2%') if rt else '–',
            _list(s.get('sim_ratio_all', []), '.2f') if rt else '–',
            _fmt(s.get('worst_off_fraction'), '.2%') if rt else '–',
            (f'{_fmt(s.get("jitter_p50_us"), ".0f")} / {_fmt(s.get("jitter_p99_us"), ".0f")}'
             if rt else '–'),
            _fmt(s.get('overruns'), '.0f') if rt else '–',
            f'{s["under_control"]} / {s["runs"]}' if rt else f'lockstep ({s["runs"]} runs)',
            _fmt(s.get('max_ankle_error_mm'), '.2f') if rec else '–',
            ratio,
            _fmt(s.get('bag_max_ankle_error_mm'), '.2f') if rec else '–',
            bag_ratio,
            _list(s.get('lost_messages', []), 'd') if rec else '–',
            str(s['hangs']),
        ]
        out.append('| ' + ' | '.join(cells) + ' |')
    out += ['', 'CPU seconds per wall second of each process (1.00 = one core), from '
            '`/proc/<pid>/stat` over the middle of each run (from 1 s after the start of the '
            'schedule to 2 s before the end); medians over the runs; "graph" = simulator + gait '
            'node + controllers (the recorder apart):', '',
            '| case | sim_node | gait_node | controllers | graph (per run) | recorder |',
            '| --- | --- | --- | --- | --- | --- |']
    for case, s in summary.items():
        cpu = s.get('cpu') or {}
        out.append(f'| `{case}` | {_fmt(cpu.get("sim_node"), ".2f")} | '
                   f'{_fmt(cpu.get("gait_node"), ".2f")} | '
                   f'{_fmt(cpu.get("mfanftsmc_node"), ".2f")} | '
                   f'{_fmt(s.get("cpu_graph"), ".2f")} ({_list(s.get("cpu_graph_all", []), ".2f")})'
                   f' | {_fmt(cpu.get("recorder"), ".2f")} |')
    out += ['', 'Per run (in round order):', '',
            '| case | sim exit codes | late cmds | jitter max (us) | report samples | '
            'report max ankle error (mm) | every-step states used | every-step max ankle '
            'error (mm) | worst joint max abs e (rad) | zero-torque episodes (reference ran '
            'out) | refused states | command age p50 / p99 / max (steps); share <= 1, > 20 | '
            'lockstep: per-step msgs missing from the bag |',
            '| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |']
    for case, s in summary.items():
        rt = ALL_CASES[case][0] == 'realtime'
        rec = ALL_CASES[case][2]
        cells = [f'`{case}`', ', '.join(str(c) for c in s['sim_exit_codes']),
                 _list(s.get('late_commands_all', []), '.0f') if rt else '–',
                 _list(s.get('jitter_max_us_all', []), '.0f') if rt else '–',
                 _list(s.get('report_samples', []), 'd') if rec else '–',
                 _list(s.get('max_ankle_error_mm_all', []), '.2f') if rec else '–',
                 _list(s.get('bag_states_used', []), 'd') if rec else '–',
                 _list(s.get('bag_max_ankle_error_mm_all', []), '.2f') if rec else '–',
                 _fmt(s.get('worst_joint_error_rad'), '.4f') if rec else '–',
                 ', '.join(f'{a} ({b})' for a, b in zip(
                     s['line_counts']['zero_torque'],
                     s['line_counts']['zero_torque_reference_ran_out'])),
                 _list(s['line_counts']['refused_state'], 'd'),
                 '; '.join(f'{a["p50"]} / {a["p99"]} / {a["max"]}; {a["share_le_1"]:.0%}, '
                           f'{a["share_gt_20"]:.1%}' if a else '–'
                           for a in s.get('command_age', [])) or '–',
                 _list(s.get('missing_vs_steps', []), 'd') if not rt and rec else '–']
        out.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(out) + '\n'


# ------------------------------------------------------------------------------ figures

def _hist(ax, hist: Dict[str, int], label: str, edges) -> None:
    """Step line of a histogram re-binned onto ``edges``, as counts per unit (1 us, 1 step)
    so that wider bins (log scale) do not look taller."""
    import numpy as np
    values = np.array([float(k) for k in hist], dtype=float)
    weights = np.array(list(hist.values()), dtype=float)
    if not values.size:
        return
    counts, edges = np.histogram(values, bins=edges, weights=weights)
    density = counts / np.diff(edges)
    density[density <= 0] = np.nan
    ax.stairs(density, edges, label=label, linewidth=1.2)


def write_figures(results: List[dict], out_dir: Path, ns) -> List[str]:
    """One PNG per realtime case: step lateness and command age, one line per run."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    for case in REALTIME_CASES:
        runs = [r for r in results if r['case'] == case and r.get('lateness_us')]
        if not runs:
            continue
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.2))
        top = max(max(float(k) for k in r['lateness_us']) for r in runs)
        edges = np.unique(np.concatenate([np.arange(0.0, 11.0), np.round(
            np.geomspace(10.0, max(top + 1.0, 11.0), 70))]))
        for r in runs:
            c = r.get('counters') or {}
            _hist(ax1, r['lateness_us'], f'round {r["round"]} (p50 {c.get("jitter_p50_us")}, '
                  f'p99 {c.get("jitter_p99_us")} us)', edges)
        ax1.set_xscale('symlog', linthresh=1.0)
        ax1.set_yscale('log')
        ax1.set_xlabel('step-start lateness (us; 0 = on time; bins widen on the log scale)')
        ax1.set_ylabel('steps per 1 us of lateness (log scale)')
        ax1.set_title(f'{case}: step lateness')
        ax1.legend(fontsize=8)
        top_age = max(max(int(k) for k in r['command_age_steps']) for r in runs
                      if r.get('command_age_steps'))
        lin = 25
        age_edges = np.arange(-1.5, min(top_age, lin) + 1.5, 1.0)
        if top_age > lin:
            age_edges = np.unique(np.concatenate([age_edges, np.round(
                np.geomspace(lin + 1.5, top_age + 1.5, 30)) + 0.5]))
        for r in runs:
            if not r.get('command_age_steps'):
                continue
            c = r.get('counters') or {}
            _hist(ax2, r['command_age_steps'], f'round {r["round"]} (fresh '
                  f'{c.get("fresh_command_fraction")})', age_edges)
        ax2.axvline(20.5, color='k', linestyle=':', linewidth=1)
        ax2.text(20.3, 0.03, 'safe torque off\nbeyond 20 steps', ha='right', va='bottom',
                 transform=ax2.get_xaxis_transform(), fontsize=8)
        if top_age > lin:
            ax2.set_xscale('symlog', linthresh=lin + 1, linscale=2.0)
        ax2.set_xlim(-2, max(top_age + 2, lin))
        ax2.set_yscale('log')
        ax2.set_xlabel('age of the applied command (steps of 1 ms; -1 = none yet; log '
                       f'beyond {lin})')
        ax2.set_ylabel('joint-steps per 1 step of age (log scale)')
        ax2.set_title(f'{case}: command age (10 joints)')
        ax2.legend(fontsize=8)
        fig.suptitle(f'bench_realtime.py: {case}, {ns.duration:g} s, switch at '
                     f'{ns.switch_at:g} s', fontsize=10)
        fig.tight_layout()
        path = out_dir / f'bench_realtime_{case}.png'
        fig.savefig(path, dpi=90)
        plt.close(fig)
        written.append(str(path))
    return written


# ------------------------------------------------------------------------------ main

def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='bench_realtime.py', description=__doc__.split('\n')[0])
    p.add_argument('--repeats', type=int, default=3, help='rounds (default 3)')
    p.add_argument('--duration', type=float, default=8.0, help='sim s per run (default 8)')
    p.add_argument('--switch-at', type=float, default=4.0,
                   help='scripted switch, sim s (default 4)')
    p.add_argument('--cases', default=','.join(CASES),
                   help=f'comma-separated subset of {", ".join(ALL_CASES)} (default: '
                        f'{", ".join(CASES)}; the ratios need lockstep_record)')
    p.add_argument('--timeout', type=float, default=240.0,
                   help='wall s after which a run counts as a hang (default 240)')
    p.add_argument('--json', default=None, help='write every run and the summary here')
    p.add_argument('--markdown', default=None, help='also write the table here')
    p.add_argument('--figures', default=str(DEFAULT_FIGURES),
                   help='folder of the histogram PNGs (default benchmarks/figures/; "" = none)')
    p.add_argument('--log-dir', default=None,
                   help="write each run's full output (and gdb stacks of hung runs) here")
    p.add_argument('--replot', default=None, metavar='JSON',
                   help="no runs: redo the tables and figures from an earlier run's --json")
    p.add_argument('--no-probe', dest='probe', action='store_false', default=True,
                   help='do not check that the ROS domain is free before a run')
    return p


def replot(ns) -> int:
    """Tables and figures again from a ``--json`` file (no runs)."""
    doc = json.loads(Path(ns.replot).read_text())
    results = doc['runs']
    for r in results:
        if r.get('command_age_steps'):
            r['command_age'] = age_figures(r['command_age_steps'])
        if r.get('mode') == 'lockstep' and r.get('recorder'):
            r['missing_at_start'] = short_topics(r['recorder'],
                                                 int(round(doc['duration_s'] * 1000)))
    ns.duration, ns.switch_at, ns.repeats = doc['duration_s'], doc['switch_at_s'], doc['repeats']
    uptimes = {'start': doc['machine']['uptime_start'], 'end': doc['machine']['uptime_end']}
    table = markdown_table(summarize(results), ns, uptimes)
    print(table)
    if ns.markdown:
        Path(ns.markdown).write_text(table)
    for path in write_figures(results, Path(ns.figures), ns) if ns.figures else []:
        print(f'figure: {path}')
    return 0


def main(args=None) -> int:
    ns = _parser().parse_args(args)
    if ns.replot:
        return replot(ns)
    cases = [c.strip() for c in ns.cases.split(',') if c.strip()]
    bad = [c for c in cases if c not in ALL_CASES]
    if bad or not cases:
        print(f'bench_realtime.py: error: --cases: unknown {bad or cases}; known: '
              f'{", ".join(ALL_CASES)}', file=sys.stderr)
        return 2
    cases = [c for c in ALL_CASES if c in cases]  # the baseline first in every round
    if not (ns.duration > 0 and ns.repeats >= 1 and ns.timeout > 0
            and math.isfinite(ns.switch_at)):
        print('bench_realtime.py: error: --duration and --timeout must be > 0, --repeats >= 1',
              file=sys.stderr)
        return 2
    error = workspace_error('bench_realtime.py')
    if error:
        print(error, file=sys.stderr)
        return 2
    log_dir = make_log_dir(ns.log_dir)
    uptimes = {'start': uptime_line()}
    start_line = machine_line()
    trees = {'start': tree_state()}
    print(f'start: {start_line}\nuptime: {uptimes["start"]}\ntree: {trees["start"]}',
          flush=True)
    results: List[dict] = []
    n = 0
    try:
        for rep in range(ns.repeats):
            baseline = None
            for case in cases:
                domain = pick_domain(DOMAINS[n % len(DOMAINS)], ns.probe,
                                     lambda *a: print(*a, flush=True))
                n += 1
                label = f'{rep + 1:02d}_{case}'
                r = run_case(case, ns, domain, label, log_dir)
                r['round'] = rep + 1
                if case == BASELINE:
                    baseline = r
                elif ALL_CASES[case][2]:
                    add_ratios(r, baseline)
                results.append(r)
                print(f'[{rep + 1}/{ns.repeats}] {case:<25} domain {domain}, load '
                      f'{r["load_before"][0]:.2f}: {progress_line(r)} (whole run '
                      f'{r.get("wall_total_s", float("nan")):.1f} s)', flush=True)
    except KeyboardInterrupt:
        print('bench_realtime.py: interrupted; summary of the runs so far', file=sys.stderr)
    if not results:
        return 130
    uptimes['end'] = uptime_line()
    trees['end'] = tree_state()
    end_line = machine_line()
    summary = summarize(results)
    table = markdown_table(summary, ns, uptimes)
    print('\n' + table)
    odd = [r for r in results if r.get('hang') or r.get('tracebacks')
           or r.get('sim_exit_code') not in (0, None) or r.get('stats_error')
           or (r.get('tracking') or {}).get('error')]
    if odd:
        print('== runs with hangs, tracebacks, non-zero simulator exits or missing figures ==')
        for r in odd:
            print(f'round {r["round"]} {r["case"]}: exit {r.get("exit_code")}, processes '
                  f'{r.get("process_exit_codes")}, hang {r.get("hang")}, '
                  f'{(r.get("verdict") or {}).get("text", "")}')
            for key in ('stats_error',):
                if r.get(key):
                    print(f'    {key}: {r[key]}')
            if (r.get('tracking') or {}).get('error'):
                print(f'    report: {r["tracking"]["error"]}')
            for line in r.get('stacks', []):
                print(f'  stack: {line}')
            for line in r.get('tail', []):
                print(f'  | {line}')
    figures = write_figures(results, Path(ns.figures), ns) if ns.figures else []
    for path in figures:
        print(f'figure: {path}')
    print(f'\nstart: {start_line}\nend:   {end_line}\nuptime at the start: {uptimes["start"]}'
          f'\nuptime at the end:   {uptimes["end"]}')
    if ns.markdown:
        Path(ns.markdown).write_text(table)
    if ns.json:
        Path(ns.json).write_text(json.dumps(
            {'duration_s': ns.duration, 'switch_at_s': ns.switch_at, 'repeats': ns.repeats,
             'machine': {'start': start_line, 'end': end_line, 'uptime_start': uptimes['start'],
                         'uptime_end': uptimes['end']},
             'tree': trees, 'figures': figures, 'summary': summary, 'runs': results},
            indent=1) + '\n')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
