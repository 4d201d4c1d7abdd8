#!/usr/bin/env python3
"""Every headline benchmark in one command, each figure against its baseline of the same run.

Run from the repository root after ``. env.sh``::

    python benchmarks/run_all.py [--repeats 3] [--sim-seconds 3] [--realtime-repeats 3]
        [--json F] [--markdown F]

It runs, one after the other:

1. ``bench_graph.py --cases composed,composed_record,bare,main_job`` (lockstep, ``--sim-seconds``
   of sim time per run, ``--repeats`` rounds): steps/s of the graph, of the graph recording
   every topic, and of the main job, against the bare rclpy message pattern (and the main job
   against the same launch without it) in the same round;
2. ``bench_realtime.py --cases lockstep_record,realtime,realtime_record`` (8 s of the default
   scenario, the switch at 4 s, ``--realtime-repeats`` rounds): the verdict, fresh commands,
   safe torque off, step lateness, messages lost and the CPU seconds per wall second of every
   process (the CPU budget), with and without the recorder.

Then it prints one table of the ratios and budgets beside their targets, headed by the machine
(CPU model, SIMD level, BLAS kernel, load at the start and the end). Nothing is judged: the
targets are printed, not enforced. Takes about 2 + 1.5 x repeats minutes.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import subprocess
import sys
import tempfile
from typing import List, Optional

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_graph import machine_line, workspace_error  # noqa: E402

#: (ratio in bench_graph's summary, what it measures, target)
LOCKSTEP = (('composed/bare', 'lockstep graph / bare pattern (steps/s)', '>= 1.0'),
            ('composed_record/bare', 'recording every topic / bare pattern', '>= 0.8'),
            ('main_job/composed_record', 'main job / the same launch without it', '>= 0.9'))
#: CPU of the composed graph at 1 kHz (simulator + gait node + controllers), cores.
CPU_TARGET = 1.0
#: CPU of the recorder beside the realtime graph, cores.
RECORDER_CPU_TARGET = 0.2


def _run(argv: List[str], log) -> int:
    log(f'$ {" ".join(argv)}')
    proc = subprocess.run(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          errors='replace')
    for line in proc.stdout.splitlines():
        if line.startswith('[') or line.startswith('start:'):
            log(f'  {line}')
    return proc.returncode


def _fmt(value, spec: str) -> str:
    if not isinstance(value, (int, float)) or value != value:
        return '–'
    return format(value, spec)


def summary_table(graph: dict, rt: dict, machine: dict) -> str:
    """The headline figures as markdown: ratios, realtime verdicts, CPU budget."""
    out = [f'Machine at the start: {machine["start"]}', '',
           f'Machine at the end: {machine["end"]}', '',
           '| figure | median (per round) | target |', '| --- | --- | --- |']
    ratios = (graph.get('summary') or {}).get('ratios', {})
    for key, what, target in LOCKSTEP:
        r = ratios.get(key)
        if r:
            rounds = ', '.join(f'{x:.2f}' for x in r['per_round'])
            out.append(f'| {what} | {r["median_per_round"]:.2f} ({rounds}) | {target} |')
    summary = rt.get('summary') or {}
    for case, label in (('realtime', 'realtime composed'),
                        ('realtime_record', 'realtime composed, recorder on')):
        s = summary.get(case)
        if not s:
            continue
        cpu = s.get('cpu') or {}
        parts = ', '.join(f'{k} {_fmt(v, ".2f")}' for k, v in cpu.items())
        out.append(f'| {label}: runs under control | {s["under_control"]} of {s["runs"]} | '
                   'every run |')
        out.append(f'| {label}: fresh commands, worst joint safe torque off, lateness p99 | '
                   f'{_fmt(s.get("fresh_command_fraction"), ".2%")}, '
                   f'{_fmt(s.get("worst_off_fraction"), ".2%")}, '
                   f'{_fmt(s.get("jitter_p99_us"), ".0f")} us | >= 99 %, <= 1 %, <= 1000 us |')
        shares = ', '.join(_fmt(v, '.2%') for v in s.get('share_le_1_all', []))
        out.append(f'| {label}: commands at most 1 step old, of joint-steps (per run) | '
                   f'{_fmt(s.get("share_le_1"), ".2%")} ({shares}) | >= 99 % |')
        ratios = ', '.join(_fmt(v, '.2f') for v in s.get('sim_ratio_all', []))
        out.append(f"| {label}: max ankle error / lockstep's, the simulator's every-step "
                   f'figure (per run) | {_fmt(s.get("sim_ratio"), ".2f")} ({ratios}) | '
                   '<= 1.25 (the verdict: <= 1.5) |')
        out.append(f'| {label}: graph CPU, cores (per run; per process) | '
                   f'{_fmt(s.get("cpu_graph"), ".2f")} '
                   f'({", ".join(_fmt(v, ".2f") for v in s.get("cpu_graph_all", []))}; '
                   f'{parts}) | <= {CPU_TARGET:g}'
                   + (f' (recorder <= {RECORDER_CPU_TARGET:g})' if case == 'realtime_record'
                      else '') + ' |')
        if case == 'realtime_record':
            runs = [r for r in rt.get('runs', []) if r.get('case') == case]
            step = [_lost(r, per_step=True) for r in runs]
            other = [_lost(r, per_step=False) for r in runs]
            out.append(f'| {label}: messages lost on /joint_states and the commands (per run) | '
                       f'{", ".join(str(v) for v in step)} | 0 |')
            out.append(f'| {label}: on other topics (per run; several publishers on one topic '
                       'are told apart by sequence numbers only, see the recorder) | '
                       f'{", ".join(str(v) for v in other)} | |')
    return '\n'.join(out) + '\n'


def _lost(run: dict, *, per_step: bool) -> object:
    """Messages the recorder counted lost on the 1 kHz state and command topics, or elsewhere."""
    by_topic = (run.get('recorder') or {}).get('lost_by_topic')
    if by_topic is None:
        return '–'

    def hot(topic: str) -> bool:
        return topic == '/joint_states' or topic.endswith('/effort_command')
    return sum(v for k, v in by_topic.items() if isinstance(v, int) and hot(k) == per_step)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='run_all.py', description=__doc__.split('\n')[0])
    p.add_argument('--repeats', type=int, default=3, help='lockstep rounds (default 3)')
    p.add_argument('--sim-seconds', type=float, default=3.0,
                   help='sim s per lockstep run (default 3)')
    p.add_argument('--realtime-repeats', type=int, default=3,
                   help='realtime rounds of 8 s (default 3)')
    p.add_argument('--json', default=None, help='write both benchmarks\' results here')
    p.add_argument('--markdown', default=None, help='also write the table here')
    return p


def main(args: Optional[List[str]] = None) -> int:
    ns = _parser().parse_args(args)
    if ns.repeats < 1 or ns.realtime_repeats < 1 or not ns.sim_seconds > 0:
        print('run_all.py: error: --repeats and --realtime-repeats must be >= 1, '
              '--sim-seconds > 0', file=sys.stderr)
        return 2
    error = workspace_error('run_all.py')
    if error:
        print(error, file=sys.stderr)
        return 2

    def log(text: str) -> None:
        print(text, flush=True)

    machine = {'start': machine_line()}
    log(f'machine: {machine["start"]}')
    with tempfile.TemporaryDirectory(prefix='bench_all_') as tmp:
        graph_json, rt_json = Path(tmp) / 'graph.json', Path(tmp) / 'realtime.json'
        codes = {
            'bench_graph': _run([sys.executable, str(HERE / 'bench_graph.py'), '--cases',
                                 'composed,composed_record,bare,main_job', '--repeats',
                                 str(ns.repeats), '--sim-seconds', f'{ns.sim_seconds:g}',
                                 '--json', str(graph_json)], log),
            'bench_realtime': _run([sys.executable, str(HERE / 'bench_realtime.py'), '--cases',
                                    'lockstep_record,realtime,realtime_record', '--repeats',
                                    str(ns.realtime_repeats), '--figures', '', '--json',
                                    str(rt_json)], log),
        }
        graph = json.loads(graph_json.read_text()) if graph_json.is_file() else {}
        rt = json.loads(rt_json.read_text()) if rt_json.is_file() else {}
    machine['end'] = machine_line()
    table = summary_table(graph, rt, machine)
    print('\n' + table)
    failed = {k: v for k, v in codes.items() if v != 0}
    if failed:
        print(f'run_all.py: {", ".join(f"{k} exited {v}" for k, v in failed.items())}',
              file=sys.stderr)
    if ns.markdown:
        Path(ns.markdown).write_text(table)
    if ns.json:
        Path(ns.json).write_text(json.dumps({'machine': machine, 'graph': graph,
                                             'realtime': rt, 'exit_codes': codes},
                                            indent=1) + '\n')
    return 1 if failed else 0


if __name__ == '__main__':
    raise SystemExit(main())
