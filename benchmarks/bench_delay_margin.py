#!/usr/bin/env python3
"""The delay margin of gains: tracking with extra command delay, in-process experiment.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_delay_margin.py [--laws mfanftsmc,mfc,nftsmc,tde2]
        [--delays 0,1,2,3,4] [--scenario rehab] [--gains FILE] [--duration 8]
        [--switch-at 4] [--json F] [--markdown F]

For every law and extra command delay N (whole 1 ms steps; ``experiment --command-delay N``:
the command computed from the state of step k is applied at step k + N, zero torque before step
N), one run of the in-process experiment (8 s, the switch at 4 s by default) with the law's gains
of the scenario (``--gains FILE``: that file for every law given, e.g. a tune's ``best.yaml``).
Each run is exactly one tuner trial (:func:`exo_control.tune.run_trial`: the same stability
check, the same objective and terms), so the figures are the tuner's own: the maximum ankle
error (``max_ankle_error_m``: both feet, D-H x, y and z), the seconds at the torque limit summed
over the 10 joints, the torque's total variation per second, the largest joint error and the
objective. Reported beside each: its ratio to the law's nominal (delay 0) figure. A run that
leaves the joint limits or turns non-finite is reported as failed, with the
reason (the tuner's failed trial).

Lockstep and deterministic (no wall-clock dependence; with the pinned BLAS kernels the same
digits on every machine of this kind), so no repeats; the machine line is the context of the
wall times only. No pass/fail thresholds.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time
from typing import List, Optional

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from bench_graph import machine_line  # noqa: E402

LAWS = ('mfanftsmc', 'mfc', 'nftsmc', 'tde2')
DELAYS = (0, 1, 2, 3, 4)


def _say(text: str) -> None:
    print(f'bench_delay_margin: {text}', file=sys.stderr, flush=True)


def measure(law: str, scenario: str, gains: Path, delay: int, duration: float,
            switch_at: float) -> dict:
    """One run: the tuner's trial of ``gains`` as they are, with ``delay`` steps of delay."""
    from exo_control.tune import run_trial, TERMS
    spec = {'law': law, 'scenario': scenario, 'start_gains': str(gains), 'params': {},
            'duration': duration, 'switch_at': switch_at, 'delays': (delay,)}
    result = run_trial(spec)
    row = {'law': law, 'delay_steps': delay, 'status': result['status'],
           'reason': result.get('reason') or '', 'wall_s': result.get('wall_s')}
    row.update({k: result.get(k) for k in ('objective',) + TERMS})
    return row


def add_ratios(rows: List[dict]) -> None:
    """Each row's ratio to its law's delay-0 row (None where there is no nominal figure)."""
    nominal = {r['law']: r for r in rows if r['delay_steps'] == 0 and r['status'] == 'ok'}
    for r in rows:
        base = nominal.get(r['law'])
        for key in ('max_ankle_error_m', 'objective'):
            ok = base is not None and r['status'] == 'ok' and base[key]
            r[f'{key}_ratio'] = r[key] / base[key] if ok else None
        r['limit_time_extra_s'] = (r['limit_time_s'] - base['limit_time_s']
                                   if base is not None and r['status'] == 'ok' else None)


def _f(value, fmt: str, none: str = '–') -> str:
    return none if value is None else format(value, fmt)


def markdown(rows: List[dict], machine: str, title: str) -> str:
    """Return the Markdown table: one row per law and delay, headed by the machine line."""
    lines = [title, '', f'Machine: {machine}', '',
             '| law | extra delay (steps) | max ankle error (mm) | x nominal | at the torque '
             'limit (s, all joints) | objective | x nominal | largest joint error (rad) |',
             '|---|---|---|---|---|---|---|---|']
    for r in rows:
        if r['status'] != 'ok':
            lines.append(f"| {r['law']} | {r['delay_steps']} | failed: {r['reason']} | | | | "
                         '| |')
            continue
        lines.append(f"| {r['law']} | {r['delay_steps']} | {1000 * r['max_ankle_error_m']:.2f} | "
                     f"{_f(r['max_ankle_error_m_ratio'], '.2f')} | {r['limit_time_s']:.3f} | "
                     f"{r['objective']:.2f} | {_f(r['objective_ratio'], '.2f')} | "
                     f"{r['max_joint_error_rad']:.4g} |")
    return '\n'.join(lines) + '\n'


def _list(text: str, what: str, convert=str) -> list:
    items = [t.strip() for t in text.split(',') if t.strip()]
    if not items:
        raise ValueError(f'--{what}: expected a comma-separated list')
    try:
        return [convert(t) for t in items]
    except ValueError:
        raise ValueError(f'--{what}: bad value in {text!r}') from None


def main(argv: Optional[list] = None) -> int:
    """Run every law at every delay; print progress (stderr) and the table (stdout)."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--laws', default=','.join(LAWS), help='comma-separated laws (default all)')
    p.add_argument('--delays', default=','.join(map(str, DELAYS)),
                   help='extra command delays, whole steps (default 0,1,2,3,4; 0 is the '
                        'nominal figure the ratios refer to)')
    p.add_argument('--scenario', default='rehab', help='scenario (default rehab)')
    p.add_argument('--gains', default=None, metavar='FILE',
                   help="gains file of every law (default: the scenario's gains of each law)")
    p.add_argument('--duration', type=float, default=8.0, help='sim seconds (default 8)')
    p.add_argument('--switch-at', type=float, default=4.0, help='switch time, sim s (default 4)')
    p.add_argument('--json', default=None, metavar='F', help='write the rows as JSON')
    p.add_argument('--markdown', default=None, metavar='F', help='write the table as Markdown')
    ns = p.parse_args(argv)
    from exo_control.laws import controller_names
    from exo_description.scenario import load_scenario, ScenarioError
    try:
        laws = _list(ns.laws, 'laws')
        delays = _list(ns.delays, 'delays', int)
        unknown = [law for law in laws if law not in controller_names()]
        if unknown:
            raise ValueError(f'--laws: unknown law {unknown[0]!r} (known: '
                             f'{", ".join(controller_names())})')
        if any(d < 0 for d in delays):
            raise ValueError(f'--delays: must be >= 0, got {ns.delays!r}')
        try:
            scenario = load_scenario(ns.scenario)
        except ScenarioError as exc:
            raise ValueError(f'--scenario: {exc}') from None
        gains = {law: Path(ns.gains).resolve() if ns.gains else scenario.gains_path(law)
                 for law in laws}
        missing = [str(g) for g in gains.values() if not g.is_file()]
        if missing:
            raise ValueError(f'--gains: {missing[0]} does not exist')
    except (ValueError, ScenarioError) as exc:
        print(f'bench_delay_margin: error: {exc}', file=sys.stderr)
        return 2
    start_line = machine_line()
    print(start_line, flush=True)
    rows = []
    t0 = time.perf_counter()
    total = len(laws) * len(delays)
    for law in laws:
        for delay in delays:
            row = measure(law, scenario.name, gains[law], delay, ns.duration, ns.switch_at)
            row['gains_file'] = str(gains[law])
            rows.append(row)
            what = (f"max ankle error {1000 * row['max_ankle_error_m']:.2f} mm, "
                    f"{row['limit_time_s']:.3f} s at the torque limit, objective "
                    f"{row['objective']:.2f}" if row['status'] == 'ok'
                    else f"failed ({row['reason']})")
            _say(f'{len(rows)}/{total} {law} delay {delay} step(s): {what} '
                 f'({row["wall_s"]:.1f} s)')
    add_ratios(rows)
    end_line = machine_line()
    title = (f'Delay margin, scenario {scenario.name}, '
             + (f'gains {ns.gains}' if ns.gains else "each law's scenario gains")
             + f'; {ns.duration:g} s, switch at {ns.switch_at:g} s')
    table = markdown(rows, start_line, title)
    print(table, end='')
    _say(f'{len(rows)} runs in {time.perf_counter() - t0:.0f} s')
    if ns.markdown:
        Path(ns.markdown).write_text(table)
    if ns.json:
        Path(ns.json).write_text(json.dumps(
            {'machine': {'start': start_line, 'end': end_line}, 'scenario': scenario.name,
             'duration_s': ns.duration, 'switch_at_s': ns.switch_at, 'gains': ns.gains,
             'rows': rows}, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
