#!/usr/bin/env python3
"""The tracking figures of each scenario, law and gain set, from the in-process experiment.

Run from the repository root after ``. env.sh``::

    python benchmarks/scenario_figures.py [--scenarios rehab,rehab_device,rehab_spastic,paper]
        [--json F] [--markdown F]

For every scenario, law (mfc, nftsmc, mfanftsmc, tde2) and gain set (the scenario's tuned
gains; Table 3 on the scenarios without a device; ``rehab``'s tuned gains on the device
scenarios), one 8 s experiment with the switch at 4 s and the scenario's (printed)
blend; for tde2 also ``--blend smooth``. Reported per run, from the experiment's own
metrics.json: the maximum ankle error over both feet and the D-H x, y and z axes (mm), the time at
the torque limit before the switch (slow mode, summed over the 10 joints) and over the run, the
fraction of samples at the limit (all joints), the largest joint error (rad) with its joint, and
the TDE error (rms over the run, mean over the joints, N m).
These are the bench figures behind the README's "what must hold" table; deterministic (lockstep,
no wall-clock dependence), so no repeats are needed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

LAWS = ('mfc', 'nftsmc', 'mfanftsmc', 'tde2')


def figures_of(metrics: dict) -> dict:
    """The summary figures of one experiment's metrics."""
    from exo_control.tune import objective_terms
    joints = metrics['joints']
    feet = metrics['feet']
    worst = max(joints, key=lambda j: joints[j]['max_abs_e'])
    return {
        # the tuner's own definition (both feet, D-H x, y and z)
        'max_ankle_error_mm': 1000 * objective_terms(metrics)['max_ankle_error_m'],
        'feet_mm': {s: [round(1000 * v, 3) for v in f['max_abs_m']] for s, f in feet.items()},
        'limit_slow_s': sum(j['time_at_limit_before_switch_s'] for j in joints.values()),
        'limit_s': sum(j['time_at_limit_s'] for j in joints.values()),
        'limit_fraction': sum(j['at_limit_fraction'] for j in joints.values()) / len(joints),
        'worst_joint': worst, 'worst_joint_error_rad': joints[worst]['max_abs_e'],
        'tde_error_rms_Nm': (sum(j['tde_error']['rms_Nm'] for j in joints.values()) / len(joints)
                             if all(j.get('tde_error') for j in joints.values()) else float('nan')),
    }


def run(scenario: str, law: str, gains, blend=None) -> dict:
    from exo_control.experiment import Experiment, ExperimentError, compute_metrics
    try:
        exp = Experiment(controller=law, scenario=scenario, gains_path=gains, blend=blend)
    except ExperimentError as exc:
        return {'error': str(exc)}
    with exp:
        records = exp.run()
        metrics = compute_metrics(exp, records)
    return figures_of(metrics)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--scenarios', default='rehab,rehab_device,rehab_spastic,paper')
    p.add_argument('--json', default=None)
    p.add_argument('--markdown', default=None)
    ns = p.parse_args(argv)
    from exo_description.scenario import load_scenario, table3_gains_path, tuned_gains_path
    rows = []
    for scenario in ns.scenarios.split(','):
        device = load_scenario(scenario).device_path is not None
        for gain_set in ('tuned', 'rehab-tuned' if device else 'table3'):
            for law in LAWS:
                gains = {'tuned': lambda: tuned_gains_path(scenario, law),
                         'rehab-tuned': lambda: tuned_gains_path('rehab', law),
                         'table3': table3_gains_path}[gain_set]()
                if not gains.is_file():
                    print(f'{scenario}/{gain_set}/{law}: no gains file {gains}', file=sys.stderr)
                    continue
                blends = (None, 'smooth') if law == 'tde2' else (None,)
                for blend in blends:
                    fig = run(scenario, law, gains, blend)
                    row = {'scenario': scenario, 'gains': gain_set, 'law': law,
                           'blend': blend or 'printed', **fig}
                    rows.append(row)
                    if 'error' in fig:
                        print(f"{scenario:13} {gain_set:11} {law:9} {row['blend']:7} "
                              f"error: {fig['error']}", flush=True)
                        continue
                    print(f"{scenario:13} {gain_set:11} {law:9} {row['blend']:7} "
                          f"ankle {fig['max_ankle_error_mm']:8.2f} mm  limit slow "
                          f"{fig['limit_slow_s']:.3f} s  all {fig['limit_s']:.3f} s "
                          f"({100 * fig['limit_fraction']:.2f} %)  worst joint "
                          f"{fig['worst_joint']} {fig['worst_joint_error_rad']:.3g} rad  TDE "
                          f"error {fig['tde_error_rms_Nm']:.3g} N m",
                          flush=True)
    if ns.json:
        Path(ns.json).write_text(json.dumps(rows, indent=2) + '\n')
    if ns.markdown:
        lines = ['| scenario | gains | law | blend | max ankle error x/y/z (mm) | at limit, slow '
                 'mode (s, all joints) | at limit, whole run (s) | samples at limit | worst joint '
                 'error (rad) | TDE error rms (N m, joint mean) |',
                 '|---|---|---|---|---|---|---|---|---|---|']
        for r in rows:
            if 'error' in r:
                continue
            lines.append(f"| {r['scenario']} | {r['gains']} | {r['law']} | {r['blend']} | "
                         f"{r['max_ankle_error_mm']:.2f} | {r['limit_slow_s']:.3f} | "
                         f"{r['limit_s']:.3f} | {100 * r['limit_fraction']:.2f} % | "
                         f"{r['worst_joint_error_rad']:.3g} ({r['worst_joint']}) | "
                         f"{r['tde_error_rms_Nm']:.3g} |")
        Path(ns.markdown).write_text('\n'.join(lines) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
