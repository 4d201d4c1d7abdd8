#!/usr/bin/env python3
"""Wall time of a gain tune (``ros2 run exo_control tune``) against in-run baselines.

Run from the repository root after ``. env.sh``::

    python benchmarks/bench_tune.py [--controller mfc] [--scenario rehab] [--trials 40]
                                    [--workers 2] [--json F]

In one run:

* the tune command itself, ``--trials N --workers W`` (default 40 trials, 2 workers, seed 1,
  start Table 3), timed from the command line (Ray start-up and output writing included);
* the baseline: one trial's in-process experiment of the same law and scenario, run here
  (:func:`exo_control.tune.run_trial` with the tune's trial-0 gains, a full 8 s run).

Reported: the tune's wall time, the trials' own wall times from ``trials.csv`` (median, sum),
the speed-up ``sum of trial walls / tune wall`` (what the W workers gave) and the tune's
wall time in units of the baseline trial. Timing is noisy on a shared 2-core machine: medians
and same-run ratios count, no pass/fail thresholds.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('--controller', default='mfc')
    p.add_argument('--scenario', default='rehab')
    p.add_argument('--trials', type=int, default=40)
    p.add_argument('--workers', type=int, default=2)
    p.add_argument('--json', default=None, help='also write the figures to this file')
    ns = p.parse_args(argv)

    from exo_control import tune
    from exo_control.gains import load_gains
    from exo_description.scenario import table3_gains_path
    start = table3_gains_path()
    spec = {'law': ns.controller, 'scenario': ns.scenario, 'start_gains': str(start),
            'params': tune.start_values(ns.controller, load_gains(start)),
            'duration': 8.0, 'switch_at': 4.0}
    # the baseline trial needs to run the whole 8 s: use the scenario's gains when the law
    # has tuned ones (Table 3 is unstable on rehab and would stop early)
    from exo_description.scenario import ScenarioError, load_scenario
    try:
        good = load_scenario(ns.scenario).gains_path(ns.controller)
        spec['start_gains'] = str(good)
        spec['params'] = tune.start_values(ns.controller, load_gains(good))
    except ScenarioError:
        pass
    t0 = time.perf_counter()
    base = tune.run_trial(spec)
    baseline = time.perf_counter() - t0

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / 'tune'
        cmd = ['ros2', 'run', 'exo_control', 'tune', '--controller', ns.controller,
               '--scenario', ns.scenario, '--trials', str(ns.trials), '--seed', '1',
               '--start', 'table3', '--workers', str(ns.workers), '--out', str(out), '--quiet']
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if proc.returncode not in (0, 1):
            print(proc.stderr, file=sys.stderr)
            return 1
        with open(out / 'trials.csv', newline='') as stream:
            rows = list(csv.DictReader(stream))
    walls = [float(r['wall_s']) for r in rows if r['wall_s']]
    ok = sum(r['status'] == 'ok' for r in rows)
    figures = {
        'controller': ns.controller, 'scenario': ns.scenario, 'trials': len(rows),
        'workers': ns.workers, 'trials_ok': ok, 'tune_wall_s': wall,
        'trial_wall_median_s': statistics.median(walls), 'trial_wall_sum_s': sum(walls),
        'speed_up': sum(walls) / wall, 'baseline_trial_s': baseline,
        'baseline_status': base['status'], 'tune_wall_in_baseline_trials': wall / baseline,
    }
    print(f"tune {ns.controller}@{ns.scenario}: {len(rows)} trials ({ok} ok) on "
          f"{ns.workers} worker(s) in {wall:.1f} s wall; trial wall median "
          f"{figures['trial_wall_median_s']:.2f} s, sum {sum(walls):.1f} s -> speed-up "
          f"{figures['speed_up']:.2f}; one full 8 s trial here: {baseline:.2f} s "
          f"({base['status']}); tune = {figures['tune_wall_in_baseline_trials']:.1f} "
          f"baseline trials")
    if ns.json:
        Path(ns.json).write_text(json.dumps(figures, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
